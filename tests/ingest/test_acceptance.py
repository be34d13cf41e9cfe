"""Issue 2 acceptance: a rotated+offset MCAP session and a mirrored CSV session ingest with
every sample kept and crosswalk positions within 1 mm of the hand-computed values."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.io.parquet import read_table
from pedcli.tables import GAZE, PEDESTRIANS, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS, VEHICLES
from tests.conftest import REPO
from tests.ingest import scripted

FIXTURES = REPO / "tests" / "fixtures" / "ingest"


@pytest.fixture(scope="module")
def ingested(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from pedcli.ingest import ingest

    out = tmp_path_factory.mktemp("ingest") / "tracks"
    ingest([FIXTURES / "rotated.mcap", FIXTURES / "mirrored_csv"], out)
    return out


def test_fixtures_are_what_the_script_writes(tmp_path: Path) -> None:
    mcap, csv = scripted.write_fixtures(tmp_path)
    assert mcap.read_bytes() == (FIXTURES / "rotated.mcap").read_bytes()
    for f in sorted(csv.iterdir()):
        assert f.read_bytes() == (FIXTURES / "mirrored_csv" / f.name).read_bytes()


@pytest.mark.parametrize(("session_id", "mirrored"),
                         [("p01-rotated", False), ("p01-mirrored", True)])
def test_pedestrian_positions_within_1mm(ingested: Path, session_id: str, mirrored: bool) -> None:
    ped = read_table(ingested / "pedestrians.parquet", PEDESTRIANS)
    got = ped[ped["session_id"] == session_id]
    want = np.array(scripted.expected_pedestrian(mirrored))
    assert len(got) == len(want)  # every sample kept
    assert np.allclose(got["t_s"], want[:, 0], atol=1e-9, rtol=0)
    assert np.abs(got["x_m"].to_numpy() - want[:, 1]).max() < 1e-3
    assert np.abs(got["y_m"].to_numpy() - want[:, 2]).max() < 1e-3
    # the mirrored pedestrian starts on the other side of the road
    assert np.sign(got["y_m"].iloc[0]) == (1 if mirrored else -1)


@pytest.mark.parametrize("session_id", ["p01-rotated", "p01-mirrored"])
def test_vehicles_gaze_and_truth(ingested: Path, session_id: str) -> None:
    veh = read_table(ingested / "vehicles.parquet", VEHICLES)
    veh = veh[veh["session_id"] == session_id]
    assert len(veh) == len(scripted.VEH_CW)
    want = pd.DataFrame(scripted.VEH_CW, columns=["t_s", "vehicle_id", "x", "y", "s", "lane"])
    want = want.sort_values(["t_s", "vehicle_id"]).reset_index(drop=True)
    assert list(veh["vehicle_id"]) == list(want["vehicle_id"])
    assert np.abs(veh["x_m"].to_numpy() - want["x"].to_numpy()).max() < 1e-3
    assert np.abs(veh["y_m"].to_numpy() - want["y"].to_numpy()).max() < 1e-3
    assert list(veh["lane"]) == list(want["lane"])
    assert list(veh["speed_mps"]) == list(want["s"])
    gaze = read_table(ingested / "gaze.parquet", GAZE)
    gaze = gaze[gaze["session_id"] == session_id]
    assert list(gaze["target_kind"]) == [g[1] for g in scripted.GAZE]
    assert [None if pd.isna(v) else v for v in gaze["target_id"]] == [g[2] for g in scripted.GAZE]
    acts = read_table(ingested / "truth_actions.parquet", TRUTH_ACTIONS)
    assert list(acts[acts["session_id"] == session_id]["action"]) == ["approach", "wait", "cross"]
    gaps = read_table(ingested / "truth_gaps.parquet", TRUTH_GAPS)
    gaps = gaps[gaps["session_id"] == session_id]
    assert list(gaps["accepted"]) == [False, True]
    assert list(gaps["gap_start_s"]) == [2.2, 3.4]


def test_sessions_table_and_report(ingested: Path) -> None:
    sessions = read_table(ingested / "sessions.parquet", SESSIONS)
    assert list(sessions["session_id"]) == ["p01-rotated", "p01-mirrored"]
    assert list(sessions["source_format"]) == ["mcap", "csv"]
    assert sessions["road_heading_rad"].iloc[0] == pytest.approx(np.arctan2(3, 4))
    assert sessions["origin_x_m"].iloc[1] == 112.4 and sessions["lanes"].iloc[1] == 2
    report = json.loads((ingested / "ingest_report.json").read_text())
    assert report["session_count"] == 2 and report["warnings"] == []
    s0 = report["sessions"][0]
    assert s0["reader"]["mode"] == "indexed"
    assert s0["reader"]["messages_recovered"] == s0["reader"]["messages_expected"] == (
        1 + len(scripted.PED_CW) + len(scripted.VEH_CW) + len(scripted.GAZE) + 3 + 2)
    for s in report["sessions"]:
        assert s["streams"]["pedestrians"]["read"] == s["streams"]["pedestrians"]["kept"] == 13
        assert s["repaired_records"] == 0 and s["rejected_records"] == 0
    assert not any(p.name.startswith(".") for p in ingested.parent.iterdir())


def test_cli_ingest_prints_table(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ans = run_cli("ingest", FIXTURES / "rotated.mcap", "--out", tmp_path / "t")
    assert ans.code == 0, ans.err
    assert "mcap" in ans.out and "13" in ans.out
    assert (tmp_path / "t" / "pedestrians.parquet").exists()
