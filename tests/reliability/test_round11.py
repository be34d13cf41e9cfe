"""Round 11: real-world data from other datasets through ``pedcli convert tracks`` and
recorder-written MCAP logs (docs/reliability.md, round 11). The dataset shapes are built
from DUT clip 02 of ../shared/data (no other dataset is fetched): one file holding every
agent with a class label (the layout of drone datasets such as inD or SDD), per-scene files
that each number their agents from 0 (ETH/UCY-like), a tracker whose class flickers, and an
``exclude_ids`` list that matches nothing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from tests.helpers import CliResult
from tests.reliability.conftest import call

SCENE_02 = {"crosswalk_centre_m": [16.0467, 9.3846], "road_heading_rad": 1.6041,
            "crosswalk_width_m": 6.0672, "lanes": 2, "lane_width_m": 6.3268, "one_way": False}
LABELS = {"pedestrian": ["ped"], "vehicle": ["veh"]}


def _clip02(shared: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    dut = shared / "dut"
    return (pd.read_csv(dut / "intersection_02_traj_ped_filtered.csv"),
            pd.read_csv(dut / "intersection_02_traj_veh_filtered.csv"))


def _one_file(ped: pd.DataFrame, veh: pd.DataFrame) -> pd.DataFrame:
    """Both kinds in one file, by label, vehicles numbered from 1000 (inD / SDD layout)."""
    cols = ["id", "frame", "label", "x_est", "y_est"]
    return (pd.concat([ped[cols], veh[cols].assign(id=veh["id"] + 1000)])
            .sort_values(["frame", "id"], kind="stable"))


def _spec(root: Path, files: dict[str, pd.DataFrame], sources: list[dict]) -> Path:
    for name, df in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(root / name, index=False)
    spec = {"columns": {"id": "id", "frame": "frame", "x": "x_est", "y": "y_est",
                        "label": "label"},
            "fps": 23.98, "condition": "hdv",
            "sessions": [{"id": "s1", "scene": SCENE_02, "sources": sources}]}
    path = root / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _refused(done: CliResult, out: Path) -> str:
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err
    assert lines[0].startswith("pedcli: error: ") and "Traceback" not in done.err
    assert not out.exists()
    return lines[0]


@pytest.mark.parametrize("other", ["veh", "bike"])
def test_an_id_whose_label_flickers_between_kinds_is_refused(
        other: str, shared_data: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A tracker labelling pedestrian 3 ``veh`` (or an ignored ``bike``) on every seventh
    frame. On main 7cca1ee exit 0: ``veh`` made a vehicle 3 of two samples beside
    pedestrian 3, ``bike`` left those two samples out, neither with a word."""
    ped, veh = _clip02(shared_data)
    rows = _one_file(ped, veh)
    flicker = (rows["id"] == 3) & (rows["frame"] % 7 == 0)
    assert flicker.sum() == 2
    rows.loc[flicker, "label"] = other
    spec = _spec(tmp_path, {"all.csv": rows}, [{"files": "all.csv", "agent": {
        **LABELS, "ignore": ["bike"]}}])
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(spec), "--out", str(out)], capsys), out)
    assert "all.csv: line " in line and "column label: id 3 is labelled" in line
    assert f"{other!r}" in line and "'ped' (pedestrian)" in line
    # the same file with the labels made constant converts every row
    rows.loc[flicker, "label"] = "ped"
    spec = _spec(tmp_path, {"all.csv": rows}, [{"files": "all.csv", "agent": LABELS}])
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    assert len(pd.read_csv(out / "s1" / "pedestrian.csv")) == len(ped)
    assert len(pd.read_csv(out / "s1" / "vehicles.csv")) == len(veh)


@pytest.mark.parametrize("ids", [[77, 78], [0, 1]])
def test_exclude_ids_that_match_no_agent_are_refused(
        ids: list[int], shared_data: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """``exclude_ids`` meant to leave parked cars out: a typo (77, 78), or ids the file
    writes otherwise (``0.0``, ``1.0``, as a pandas export of float ids does). On main
    7cca1ee exit 0 with the cars kept and no word."""
    ped, veh = _clip02(shared_data)
    if ids == [0, 1]:
        veh = veh.assign(id=veh["id"].astype(float))
    spec = _spec(tmp_path, {"p.csv": ped, "veh.csv": veh}, [
        {"files": "p.csv", "agent": "pedestrian"},
        {"files": "veh.csv", "agent": "vehicle", "exclude_ids": ids}])
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(spec), "--out", str(out)], capsys), out)
    assert "spec.yaml: sessions[0].sources[1].exclude_ids: " in line
    assert f"{ids[0]}, {ids[1]} match no id of its files (veh.csv; ids there: " in line


def test_ids_numbered_apart_in_several_files_are_warned(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two scene files that each number their pedestrians from 0 (ETH/UCY-like), globbed
    into one source: each id is read as one pedestrian jumping from one file's track to the
    other's. On main 7cca1ee exit 0 without a word; now a warning naming the ids and files
    (right for one recording split in parts, so not an error), and every row written."""
    ped, veh = _clip02(shared_data)
    later = ped.assign(frame=ped["frame"] + 400)
    spec = _spec(tmp_path, {"scenes/a.csv": ped, "scenes/b.csv": later, "veh.csv": veh}, [
        {"files": "scenes/*.csv", "agent": "pedestrian"},
        {"files": "veh.csv", "agent": "vehicle"}])
    out = tmp_path / "logs"
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1, done.err
    assert "pedestrian id(s) 0, 1, 2, 3 appear in more than one file (a.csv, b.csv)" in warned[0]
    assert len(pd.read_csv(out / "s1" / "pedestrian.csv")) == 2 * len(ped)
    # one source per file with its own prefix: four pedestrians a file, no warning
    spec = _spec(tmp_path, {}, [
        {"files": "scenes/a.csv", "agent": "pedestrian", "id_prefix": "a-"},
        {"files": "scenes/b.csv", "agent": "pedestrian", "id_prefix": "b-"},
        {"files": "veh.csv", "agent": "vehicle"}])
    done = call(["convert", "tracks", str(spec), "--out", str(tmp_path / "logs2")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err
    assert pd.read_csv(tmp_path / "logs2" / "s1" / "pedestrian.csv")["pedestrian_id"].nunique() == 8
