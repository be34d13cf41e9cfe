"""`pedcli convert dut`: DUT clips -> CSV sessions (synthetic clips and one shared clip)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.convert.dut import FPS, SITE_FILE, convert_dut, find_clips, read_track_csv
from pedcli.errors import InputError, SchemaError
from pedcli.frames import world_to_crosswalk
from pedcli.scene import load_scene_json
from tests.convert import synthetic as syn


def test_synthetic_clip_converts(tmp_path: Path) -> None:
    src = tmp_path / "dut"
    paths = syn.write_clip(src, "07")
    res = convert_dut(src, tmp_path / "logs")
    sess = tmp_path / "logs" / "dut-07"
    assert sorted(p.name for p in sess.iterdir()) == ["pedestrian.csv", "scene.json",
                                                      "vehicles.csv"]  # no gaze
    scene = load_scene_json(sess / "scene.json")
    assert scene.session_id == "dut-07" and scene.one_way is False and scene.lanes == 2
    assert scene.origin_x_m == pytest.approx(480 / syn.PX_PER_M, abs=0.1)
    assert scene.road_heading_rad == pytest.approx(math.pi / 2, abs=0.01)
    peds = pd.read_csv(sess / "pedestrian.csv")
    src_peds = pd.read_csv(paths["ped"])
    assert list(peds.columns) == ["t_s", "pedestrian_id", "x", "y"]
    assert len(peds) == len(src_peds)
    assert sorted(peds["pedestrian_id"].unique()) == ["ped-0", "ped-1"]
    assert peds["t_s"].min() == pytest.approx(1 / FPS)
    assert peds["t_s"].max() == pytest.approx(240 / FPS)
    assert peds["t_s"].is_monotonic_increasing
    one = peds[peds["pedestrian_id"] == "ped-1"].iloc[10]
    raw = src_peds[(src_peds["id"] == 1) & (src_peds["frame"] == 11)].iloc[0]
    assert (one["x"], one["y"]) == (raw["x_est"], raw["y_est"])
    veh = pd.read_csv(sess / "vehicles.csv")
    assert list(veh.columns) == ["t_s", "vehicle_id", "x", "y", "speed_mps"]
    assert veh["vehicle_id"].unique().tolist() == ["veh-0"]  # the parked car is left out
    assert (veh["speed_mps"] == 2.0).all()
    rep = json.loads((tmp_path / "logs" / "convert_report.json").read_text())
    clip = rep["clips"][0]
    assert clip["parked_vehicles"][0]["vehicle_id"] == "veh-1"
    assert [v["vehicle_id"] for v in clip["cross_street_vehicles"]] == ["veh-2"]
    assert clip["crosswalk_vehicles"] == ["veh-0"]
    assert clip["pedestrians"] == 2 and clip["pedestrian_samples"] == 480
    # both pedestrians cross the centre line inside the band; the car drives with the heading
    assert clip["geometry_check"]["crossing_points"]["n"] == 2
    assert clip["geometry_check"]["crossing_points"]["share_in_band"] == 1.0
    assert clip["geometry_check"]["vehicles_at_crosswalk"]["direction_at_crosswalk"] == {
        "veh-0": 1}
    assert res.clips[0]["session_id"] == "dut-07"


def test_northbound_traffic_turns_the_crosswalk_frame(tmp_path: Path) -> None:
    src = tmp_path / "dut"
    syn.write_clip(src, "04", northbound=True)
    convert_dut(src, tmp_path / "logs")
    scene = load_scene_json(tmp_path / "logs" / "dut-04" / "scene.json")
    assert scene.road_heading_rad == pytest.approx(-math.pi / 2, abs=0.01)
    assert scene.one_way is False
    veh = pd.read_csv(tmp_path / "logs" / "dut-04" / "vehicles.csv")
    x, _ = world_to_crosswalk(veh["x"], veh["y"], scene.origin_xy_m, scene.road_heading_rad)
    assert np.all(np.diff(x) > 0)  # the car drives in +x: approaching means x_v < x_p
    rep = json.loads((tmp_path / "logs" / "convert_report.json").read_text())
    va = rep["clips"][0]["geometry_check"]["vehicles_at_crosswalk"]
    assert va["direction_at_crosswalk"] == {"veh-0": 1} and va["against_heading"] == []


def test_keep_options_keep_parked_and_cross_street_cars(tmp_path: Path) -> None:
    src = tmp_path / "dut"
    syn.write_clip(src)
    convert_dut(src, tmp_path / "logs", keep_parked=True)
    veh = pd.read_csv(tmp_path / "logs" / "dut-01" / "vehicles.csv")
    assert sorted(veh["vehicle_id"].unique()) == ["veh-0", "veh-1"]
    convert_dut(src, tmp_path / "logs2", keep_cross_street=True)
    veh2 = pd.read_csv(tmp_path / "logs2" / "dut-01" / "vehicles.csv")
    assert sorted(veh2["vehicle_id"].unique()) == ["veh-0", "veh-2"]
    parked = veh[veh["vehicle_id"] == "veh-1"]
    assert (parked["speed_mps"] == 0.0).all()  # -0.004 from the smoother, clipped
    rep = json.loads((tmp_path / "logs" / "convert_report.json").read_text())
    assert rep["clips"][0]["negative_speeds_set_to_zero"] == 240


def test_conversion_is_deterministic(tmp_path: Path) -> None:
    src = tmp_path / "dut"
    syn.write_clip(src)
    convert_dut(src, tmp_path / "a")
    convert_dut(src, tmp_path / "b")
    for name in ("scene.json", "pedestrian.csv", "vehicles.csv"):
        assert (tmp_path / "a" / "dut-01" / name).read_bytes() == \
            (tmp_path / "b" / "dut-01" / name).read_bytes()


def test_missing_and_incomplete_input_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such folder"):
        find_clips(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no DUT clips"):
        find_clips(tmp_path / "empty")
    paths = syn.write_clip(tmp_path / "dut", "03")
    paths["ratio"].unlink()
    with pytest.raises(InputError, match=r"intersection_03_ratio_pixel2meter\.txt.*missing"):
        find_clips(tmp_path / "dut")


@pytest.mark.parametrize(("text", "match"), [
    ("", "empty file"),
    ("id,frame,x_est\n0,1,2.0\n", "missing column"),
    ("id,frame,label,x_est,y_est\n0,1,ped,2.0,3.0\n0,2,ped,abc,3.0\n",
     r"line 3, column x_est: expected a finite number, found 'abc'"),
    ("id,frame,label,x_est,y_est\n0,1,ped,2.0,nan\n", "line 2, column y_est"),
    ("id,frame,label,x_est,y_est\n0,1.5,ped,2.0,3.0\n", "expected an integer"),
    ("id,frame,label,x_est,y_est\n0,1,ped,2.0,3.0\n0,1,ped,2.1,3.0\n", "appears twice"),
    # a position no crosswalk scene holds: blamed on the trajectory file, not the ratio
    ("id,frame,label,x_est,y_est\n0,1,ped,2.0,3.0\n0,2,ped,1e300,3.0\n",
     r"line 3, column x_est: 1e\+300 m is beyond what a crosswalk scene holds"),
])
def test_malformed_csv_is_an_error_naming_file_and_line(tmp_path: Path, text: str,
                                                        match: str) -> None:
    p = tmp_path / "intersection_01_traj_ped_filtered.csv"
    p.write_text(text)
    with pytest.raises(SchemaError, match=match) as exc:
        read_track_csv(p, ("id", "frame", "x_est", "y_est"))
    assert exc.value.path == str(p)


def test_failed_conversion_leaves_previous_outputs(tmp_path: Path) -> None:
    src = tmp_path / "dut"
    syn.write_clip(src, "01")
    out = tmp_path / "logs"
    convert_dut(src, out)
    before = (out / "dut-01" / "pedestrian.csv").read_bytes()
    paths = syn.write_clip(src, "02")
    paths["veh"].write_text("id,frame,label,x_est,y_est,psi_est,vel_est\n0,1,veh,1,2,0,fast\n")
    with pytest.raises(SchemaError, match=r"intersection_02_traj_veh_filtered\.csv"):
        convert_dut(src, out)
    assert (out / "dut-01" / "pedestrian.csv").read_bytes() == before
    assert not (out / "dut-02").exists()


def test_cli_bad_input_is_one_line_exit_2(tmp_path: Path, cli) -> None:
    res = cli("convert", "dut", tmp_path / "nope", "--out", tmp_path / "o")
    assert res.code == 2
    err = res.err
    assert err.strip().count("\n") == 0 and "nope: no such folder" in err
    assert "Traceback" not in err


# --- one real clip ------------------------------------------------------------------------

def _one_clip(shared_data: Path, tmp_path: Path, nn: str = "02") -> Path:
    """A folder with the four files of one shared clip (linked, not copied into the repo)."""
    src = tmp_path / "dut"
    src.mkdir()
    for p in (shared_data / "dut").glob(f"intersection_{nn}_*"):
        (src / p.name).symlink_to(p)
    return src


def test_shared_clip_converts_with_the_site_geometry(shared_data: Path, tmp_path: Path,
                                                     cli) -> None:
    src = _one_clip(shared_data, tmp_path)
    out = tmp_path / "logs"
    res = cli("convert", "dut", src, "--out", out, "--overlays")
    assert res.code == 0, res.err
    assert "dut-02" in res.out
    scene = load_scene_json(out / "dut-02" / "scene.json")
    site = json.loads(SITE_FILE.read_text())["clips"]["dut-02"]["geometry"]
    assert [scene.origin_x_m, scene.origin_y_m] == pytest.approx(site["origin_xy_m"], abs=1e-3)
    assert scene.crosswalk_width_m == pytest.approx(site["crosswalk_width_m"], abs=1e-3)
    raw = pd.read_csv(shared_data / "dut" / "intersection_02_traj_ped_filtered.csv")
    peds = pd.read_csv(out / "dut-02" / "pedestrian.csv")
    assert len(peds) == len(raw) and peds["pedestrian_id"].nunique() == raw["id"].nunique()
    veh = pd.read_csv(out / "dut-02" / "vehicles.csv")
    assert veh["vehicle_id"].unique().tolist() == ["veh-2"]  # veh-0, veh-1 are parked
    assert 1.5 < veh["speed_mps"].median() < 3.0  # a slow car
    # the moving car passes the crosswalk between the kerbs, with the heading (southbound)
    x, y = world_to_crosswalk(veh["x"], veh["y"], scene.origin_xy_m, scene.road_heading_rad)
    at = np.abs(x) < scene.crosswalk_width_m / 2
    assert at.sum() > 20 and np.all(np.abs(y[at]) < scene.road_half_width_m)
    assert np.all(np.diff(x[at]) > 0)
    assert (out / "overlays" / "dut-02.png").stat().st_size > 10_000
    assert not (out / "dut-02" / "gaze.csv").exists()


def test_unknown_files_do_not_disturb(shared_data: Path, tmp_path: Path) -> None:
    src = _one_clip(shared_data, tmp_path)
    shutil.copy(SITE_FILE, src / "notes.json")
    assert [c.clip for c in find_clips(src)] == ["intersection_02"]


def test_cars_against_the_heading_are_warned(tmp_path: Path) -> None:
    from pedcli.errors import PedcliWarning

    src = tmp_path / "dut"
    paths = syn.write_clip(src, "07")
    veh = pd.read_csv(paths["veh"])
    frames = np.arange(1, 121)
    wrong_way = pd.DataFrame({"id": 3, "frame": frames, "label": "veh", "x_est": 11.0,
                              "y_est": 22.0 - 2.0 * frames / 23.98, "psi_est": -np.pi / 2,
                              "vel_est": 2.0})
    pd.concat([veh, wrong_way]).to_csv(paths["veh"], index=False)
    with pytest.warns(PedcliWarning, match=r"intersection_07_traj_veh_filtered.csv: 1 car\(s\) "
                      r"pass the crosswalk against .*\(veh-3\)"):
        convert_dut(src, tmp_path / "logs")
    rep = json.loads((tmp_path / "logs" / "convert_report.json").read_text())
    assert rep["clips"][0]["geometry_check"]["vehicles_at_crosswalk"]["against_heading"] == [
        "veh-3"]
