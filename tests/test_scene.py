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


@pytest.mark.parametrize(("text", "fragment"), [
    ('{"lane_width_m": 3.5, "lane_width_m": 4.0}', "more than once"),
    ('{"lane_width_m": NaN}', "NaN is not JSON"),
])
def test_scene_json_with_a_key_twice_or_nan_is_refused(tmp_path, text, fragment):
    p = tmp_path / "scene.json"
    p.write_text(text)
    with pytest.raises(SceneError, match=fragment) as info:
        load_scene_json(p)
    assert str(p) in str(info.value)


def test_a_complete_scene_has_no_notes():
    assert parse_scene(GOOD).notes == ()


@pytest.mark.parametrize("mutate, notes", [
    (lambda d: d.update(colour="red"), ["scene: unknown key colour ignored (the scene's "
                                        "top-level keys are session_id, participant_id, "
                                        "condition, crosswalk, road, decision_zone_m)"]),
    (lambda d: d.update(decision_zone=3.0) or d.pop("decision_zone_m"),
     ["scene: unknown key decision_zone ignored (the scene's top-level keys are session_id, "
      "participant_id, condition, crosswalk, road, decision_zone_m); did you mean "
      "decision_zone_m?", "scene: no decision_zone_m; the default 3 m is used"]),
    (lambda d: d["road"].pop("one_way"),
     ["scene: no road.one_way; the default true (a one-way road) is used"]),
    (lambda d: d["crosswalk"].update(widht_m=4.0),
     ["scene: unknown key crosswalk.widht_m ignored (the scene's crosswalk keys are "
      "origin_xy, road_heading_rad, width_m); did you mean crosswalk.width_m?"]),
])
def test_unknown_and_defaulted_keys_are_noted(mutate, notes):
    obj = json.loads(json.dumps(GOOD))
    mutate(obj)
    scene = parse_scene(obj)
    assert list(scene.notes) == notes
    assert scene == parse_scene(GOOD)  # read as before: GOOD holds the defaults
    assert not any("key colour" in n for n in parse_scene(obj, extra_keys=("colour",)).notes)


def test_ingest_warns_of_scene_keys_it_does_not_read(tmp_path):
    """One warning line per key, naming scene.json; --strict refuses it by the same name."""
    import shutil

    from pedcli.cli import main
    from tests.conftest import REPO

    session = tmp_path / "s1"
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", session)
    scene = json.loads((session / "scene.json").read_text())
    scene["road"]["colour"] = "red"
    del scene["decision_zone_m"]
    (session / "scene.json").write_text(json.dumps(scene))

    def run(*extra):
        import contextlib
        import io
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                main(["ingest", str(session), *extra])
                code = 0
            except SystemExit as exc:
                code = exc.code
        return code, [ln for ln in err.getvalue().splitlines() if not ln.startswith("ingest:")]

    code, lines = run("--out", str(tmp_path / "t"))
    assert code == 0
    assert lines == [f"warning: {session}/scene.json: scene: unknown key road.colour ignored "
                     "(the scene's road keys are lanes, lane_width_m, one_way)",
                     f"warning: {session}/scene.json: scene: no decision_zone_m; the default "
                     "3 m is used"]
    report = json.loads((tmp_path / "t" / "ingest_report.json").read_text())
    assert len(report["sessions"][0]["warnings"]) == 2
    code, lines = run("--out", str(tmp_path / "strict"), "--strict")
    assert code == 2 and len(lines) == 1 and not (tmp_path / "strict").exists()
    assert lines[0].startswith(f"pedcli: error: {session}/scene.json: scene: unknown key road.")


def test_mcap_scene_message_with_unknown_keys_is_warned(tmp_path, monkeypatch):
    from pedcli.ingest.session import ingest_mcap
    from pedcli.io.log_writer import write_mcap_session
    from pedcli.scene import Scene
    from tests.io.sessions import small_log

    full = Scene.to_dict
    monkeypatch.setattr(Scene, "to_dict", lambda s: {**full(s), "weather": "rain"})
    path = tmp_path / "s.mcap"
    write_mcap_session(small_log(), path)
    result = ingest_mcap(0, path, "s.mcap", tmp_path / "part")
    assert result.warnings[0].startswith("s.mcap: /scene message: scene: unknown key weather "
                                         "ignored")
