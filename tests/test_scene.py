import json

import pytest

from pedcli.errors import SceneError
from pedcli.scene import load_scene_json, parse_scene

GOOD = {"session_id": "p07-aggressive", "participant_id": "p07", "condition": "aggressive",
        "crosswalk": {"origin_xy": [112.4, -30.0], "road_heading_rad": 0.5236, "width_m": 3.0},
        "road": {"lanes": 2, "lane_width_m": 3.5, "one_way": True}, "decision_zone_m": 3.0}


def test_parse_good_scene_and_round_trip():
    scene = parse_scene(GOOD)
    assert scene.road_half_width_m == 3.5
    assert parse_scene(scene.to_dict()) == scene


@pytest.mark.parametrize("mutate, fragment", [
    (lambda d: d["road"].update(lanes=0), "road.lanes must be at least 1"),
    (lambda d: d["road"].update(lane_width_m=-3.5), "lane_width_m must be positive"),
    (lambda d: d["crosswalk"].update(width_m=0), "width_m must be positive"),
    (lambda d: d.pop("road"), "missing road"),
    (lambda d: d["crosswalk"].update(origin_xy=[1.0]), "origin_xy"),
    (lambda d: d.update(session_id=""), "session_id"),
])
def test_impossible_geometry_is_refused(mutate, fragment):
    bad = json.loads(json.dumps(GOOD))
    mutate(bad)
    with pytest.raises(SceneError, match=fragment):
        parse_scene(bad, "x/scene.json")


def test_scene_json_not_json(tmp_path):
    p = tmp_path / "scene.json"
    p.write_text("{not json")
    with pytest.raises(SceneError, match="not valid JSON") as info:
        load_scene_json(p)
    assert str(p) in str(info.value)
