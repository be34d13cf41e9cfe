"""`pedcli convert tracks`: constructed datasets, the DUT reproduction, bad specs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pedcli.convert.tracks import convert_tracks, load_spec
from pedcli.errors import InputError, PedcliError


def _write(path: Path, obj: dict) -> Path:
    path.write_text(yaml.safe_dump(obj, sort_keys=False))
    return path


def _scene(**kw):
    return {"crosswalk_centre_m": [0.0, 0.0], "road_heading_rad": 0.0, "lanes": 2,
            "lane_width_m": 3.5, "crosswalk_width_m": 3.0, **kw}


def _read(out: Path, sid: str):
    return (pd.read_csv(out / sid / "pedestrian.csv"), pd.read_csv(out / sid / "vehicles.csv"),
            json.loads((out / sid / "scene.json").read_text()))


def test_frames_with_fps_and_labels_in_one_file_per_clip(tmp_path):
    # one file per clip, both kinds by a label column, positions in centimetres (a person
    # walking at 1.3 m/s: 5 cm and 2 cm a frame)
    frames = np.arange(0, 50)
    rows = [{"f": f, "oid": 7, "kind": "person", "px": 5.0 * f, "py": -500.0 + 2 * f}
            for f in frames]
    rows += [{"f": f, "oid": 3, "kind": "car", "px": -4000.0 + 250 * f, "py": 175.0}
             for f in frames]
    rows += [{"f": f, "oid": 9, "kind": "tree", "px": 0.0, "py": 0.0} for f in frames[:3]]
    pd.DataFrame(rows).to_csv(tmp_path / "clip1.csv", index=False)
    spec = _write(tmp_path / "spec.yaml", {
        "columns": {"frame": "f", "id": "oid", "x": "px", "y": "py", "label": "kind"},
        "fps": 25, "unit_scale": 0.01, "condition": "hdv", "scene": _scene(),
        "sessions": [{"id": "c1", "sources": [{"files": "clip1.csv", "agent": {
            "pedestrian": ["person"], "vehicle": ["car"], "ignore": ["tree"]}}]}]})
    rep = convert_tracks(spec, tmp_path / "out")
    ped, veh, scene = _read(tmp_path / "out", "c1")
    assert ped["pedestrian_id"].unique().tolist() == [7]
    np.testing.assert_allclose(ped["t_s"], frames / 25)
    np.testing.assert_allclose(ped["x"], frames * 0.05)
    np.testing.assert_allclose(ped["y"], -5.0 + 0.02 * frames)
    # no speed column: from positions, 2.5 m per frame at 25 fps
    np.testing.assert_allclose(veh["speed_mps"], 62.5)
    assert scene["condition"] == "hdv" and scene["road"]["lanes"] == 2
    assert rep["sessions"][0]["vehicles"] == 1


def test_time_in_seconds_one_file_per_agent_vehicles_by_file(tmp_path):
    t = np.round(np.arange(0, 4, 0.1), 6)
    for name, x0 in (("alice", -1.0), ("bob", 1.0)):
        pd.DataFrame({"t": t, "X": x0, "Y": -5 + 1.2 * t}).to_csv(tmp_path / f"ped_{name}.csv",
                                                                  index=False)
    pd.DataFrame({"t": t, "X": -20 + 3 * t, "Y": 1.0, "v": 3.0, "psi": 0.0}).to_csv(
        tmp_path / "cart.csv", index=False)
    spec = _write(tmp_path / "spec.yaml", {
        "columns": {"time": "t", "x": "X", "y": "Y"},
        "scene": _scene(),
        "sessions": [{"id": "exp-1", "sources": [
            {"files": "ped_*.csv", "agent": "pedestrian", "id_from": "file"},
            {"files": ["cart.csv"], "agent": "vehicle", "id_from": "file",
             "columns": {"speed": "v", "heading": "psi"}}]}]})
    convert_tracks(spec, tmp_path / "out")
    ped, veh, _ = _read(tmp_path / "out", "exp-1")
    assert sorted(ped["pedestrian_id"].unique()) == ["ped_alice", "ped_bob"]
    assert len(ped) == 2 * len(t)
    assert (ped["t_s"].diff().dropna() >= 0).all()  # sorted by time
    assert veh["vehicle_id"].unique().tolist() == ["cart"]
    np.testing.assert_allclose(veh["speed_mps"], 3.0)


def test_scene_without_kerbs_road_from_the_vehicles_path(tmp_path):
    # a cart drives along a line at 30 degrees; two pedestrians cross it 4 m from its start
    h = math.radians(30)
    t = np.arange(0, 10, 0.1)
    d = np.cos(h), np.sin(h)
    s = -10 + 2 * t
    cart = pd.DataFrame({"t": t, "id": "cart", "x": 5 + s * d[0], "y": 2 + s * d[1]})
    rows = []
    for k, off in ((1, 3.5), (2, 4.5)):
        c = np.array([5 + off * d[0], 2 + off * d[1]])
        n = np.array([-d[1], d[0]])
        for ti in t:
            p = c + n * (-5 + 1.0 * ti)
            rows.append({"t": ti, "id": f"p{k}", "x": p[0], "y": p[1]})
    pd.concat([cart, pd.DataFrame(rows)]).assign(
        type=lambda df: np.where(df["id"] == "cart", "veh", "ped")).to_csv(
        tmp_path / "lot.csv", index=False)
    spec = _write(tmp_path / "spec.yaml", {
        "columns": {"time": "t", "id": "id", "x": "x", "y": "y", "label": "type"},
        "scene": {"road_from_vehicles": {"width_m": 4.0}, "crosswalk_width_m": 2.0,
                  "one_way": True},
        "sessions": [{"id": "lot", "sources": [{"files": "lot.csv", "agent": {
            "pedestrian": ["ped"], "vehicle": ["veh"]}}]}]})
    rep = convert_tracks(spec, tmp_path / "out")
    scene = rep["sessions"][0]["scene"]
    assert scene["crosswalk"]["road_heading_rad"] == pytest.approx(h, abs=1e-9)
    ox, oy = scene["crosswalk"]["origin_xy"]
    assert (ox, oy) == (pytest.approx(5 + 4 * d[0], abs=0.01), pytest.approx(2 + 4 * d[1],
                                                                             abs=0.01))
    assert scene["road"] == {"lanes": 1, "lane_width_m": 4.0, "one_way": True}
    assert "vehicles' path" in rep["sessions"][0]["scene_source"]


@pytest.mark.parametrize(("change", "key"), [
    (lambda s: s.pop("sessions"), "'sessions' is a required property"),
    (lambda s: s["sessions"][0].update(sources=[]), "sessions[0].sources"),
    (lambda s: s.update(fps=-2), "fps"),
    (lambda s: s["columns"].pop("x"), "sessions[0].sources[0].columns.x"),
    (lambda s: s["columns"].pop("time"), "sessions[0].sources[0].columns"),
    (lambda s: s["scene"].pop("lanes"), "sessions[0].scene.lanes"),
    (lambda s: s["scene"].update(lanes=1.5), "scene.lanes"),
    (lambda s: s["sessions"][0]["sources"][0].update(agent="bicycle"),
     "sessions[0].sources[0].agent"),
    (lambda s: s.update(colums={}), "unknown key(s) 'colums'"),
    (lambda s: s["sessions"][0]["sources"][0].update(files="nothing*.csv"),
     "sessions[0].sources[0].files"),
    # found by fuzzing: 10**21 lanes was an internal TypeError, a NaN lane width and a
    # unit_scale of 1e300 (positions of 1e300 m) were written as sessions (exit 0)
    (lambda s: s["scene"].update(lanes=10**21), "sessions[0].scene: scene: road.lanes"),
    (lambda s: s["scene"].update(lane_width_m=math.nan),
     "sessions[0].scene: scene: road.lane_width_m must be a finite number"),
    (lambda s: s.update(unit_scale=1e300), "sessions[0]: 1 pedestrian sample(s) lie more"),
    (lambda s: s.update(unit_scale=math.inf), "unit_scale must be a finite number"),
])
def test_bad_spec_is_one_line_naming_the_key(tmp_path, change, key):
    pd.DataFrame({"t": [0.0, 0.1], "id": [1, 1], "x": [0.0, 0.1], "y": [0.0, 0.0]}).to_csv(
        tmp_path / "a.csv", index=False)
    spec = {"columns": {"time": "t", "id": "id", "x": "x", "y": "y"}, "scene": _scene(),
            "sessions": [{"id": "s", "sources": [{"files": "a.csv", "agent": "pedestrian"}]}]}
    change(spec)
    p = _write(tmp_path / "spec.yaml", spec)
    with pytest.raises(InputError) as exc:
        convert_tracks(p, tmp_path / "out")
    msg = str(exc.value)
    assert key in msg and "\n" not in msg and str(p) in msg
    assert not (tmp_path / "out").exists()


def test_bad_cells_and_unknown_labels_name_file_line_and_column(tmp_path):
    pd.DataFrame({"t": ["0", "x"], "id": [1, 1], "x": [0.0, 0.1], "y": [0.0, 0.0],
                  "k": ["p", "p"]}).to_csv(tmp_path / "a.csv", index=False)
    spec = _write(tmp_path / "spec.yaml", {
        "columns": {"time": "t", "id": "id", "x": "x", "y": "y", "label": "k"},
        "scene": _scene(),
        "sessions": [{"id": "s", "sources": [{"files": "a.csv", "agent": "pedestrian"}]}]})
    with pytest.raises(PedcliError, match=r"a\.csv: line 3, column t: expected a finite"):
        convert_tracks(spec, tmp_path / "out")
    pd.DataFrame({"t": [0, 1], "id": [1, 1], "x": [0.0, 0.1], "y": [0.0, 0.0],
                  "k": ["p", "dog"]}).to_csv(tmp_path / "a.csv", index=False)
    s = load_spec(spec)
    s["sessions"][0]["sources"][0]["agent"] = {"pedestrian": ["p"], "vehicle": ["car"]}
    _write(spec, s)
    with pytest.raises(PedcliError, match=r"line 3, column k: label 'dog'"):
        convert_tracks(spec, tmp_path / "out")
    spec.write_text("sessions: [\n")
    with pytest.raises(InputError, match=r"spec\.yaml: line \d+: not a readable YAML"):
        convert_tracks(spec, tmp_path / "out")


def test_spec_reproduces_convert_dut_on_a_dut_clip(shared_data, tmp_path):
    # the spec of docs/convert-tracks.md, with the clip's geometry as convert dut found it
    from pedcli.convert.dut import convert_dut, find_clips

    src = shared_data / "dut"
    files = [c for c in find_clips(src) if c.clip == "intersection_04"]
    if not files:
        pytest.skip("DUT clip 04 not in shared data")
    clip_dir = tmp_path / "src"
    clip_dir.mkdir()
    for p in (files[0].ped_csv, files[0].veh_csv, files[0].ratio_txt, files[0].background_png):
        (clip_dir / p.name).symlink_to(p)
    convert_dut(clip_dir, tmp_path / "dut")
    rep = json.loads((tmp_path / "dut" / "convert_report.json").read_text())["clips"][0]
    scene = json.loads((tmp_path / "dut" / "dut-04" / "scene.json").read_text())
    left_out = [v["vehicle_id"].removeprefix("veh-") for v in
                rep["parked_vehicles"] + rep["cross_street_vehicles"]]
    spec = _write(tmp_path / "dut04.yaml", {
        "root": str(clip_dir),
        "columns": {"id": "id", "frame": "frame", "x": "x_est", "y": "y_est"},
        "fps": 23.98, "condition": "hdv",
        "sessions": [{"id": "dut-04", "scene": {
            "crosswalk_centre_m": scene["crosswalk"]["origin_xy"],
            "road_heading_rad": scene["crosswalk"]["road_heading_rad"],
            "crosswalk_width_m": scene["crosswalk"]["width_m"],
            "lanes": scene["road"]["lanes"], "lane_width_m": scene["road"]["lane_width_m"],
            "one_way": False, "decision_zone_m": scene["decision_zone_m"]},
            "sources": [
                {"files": "intersection_04_traj_ped_filtered.csv", "agent": "pedestrian",
                 "id_prefix": "ped-"},
                {"files": "intersection_04_traj_veh_filtered.csv", "agent": "vehicle",
                 "id_prefix": "veh-", "columns": {"speed": "vel_est"},
                 "exclude_ids": left_out}]}]})
    convert_tracks(spec, tmp_path / "tracks")
    for name in ("pedestrian.csv", "vehicles.csv", "scene.json"):
        assert (tmp_path / "tracks" / "dut-04" / name).read_bytes() == \
            (tmp_path / "dut" / "dut-04" / name).read_bytes(), name
