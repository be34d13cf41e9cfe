"""Against simulator truth: `pedcli simulate` -> `pedcli ingest` -> features.

Acceptance (issue 4): labels agree with /truth/action on >= 95 % of samples, gap starts match
/truth/gap (same count, times within 0.1 s), `accepted` matches on every gap. Also: the
Table II features agree with the simulator's latent decision inputs, and cutting a simulated
session at a gap start leaves that gap's features unchanged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.cli.app import app
from pedcli.features.stage import extract
from pedcli.features.truth import match_gaps
from pedcli.io.parquet import read_table
from pedcli.tables import GAZE, PEDESTRIANS, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS, VEHICLES
from tests.helpers import run_process

# The hand-fixture tolerances of issue 4, except two speeds: the simulator's truth av_speed is
# the vehicle's speed at the end of its 50 ms step (braking at up to 8 m/s^2 moves it by up to
# 0.4 m/s), and its ped_speed is the true leg speed, where ours is the causal trailing-window
# estimate, which lags while the pedestrian accelerates.
FEATURE_TOL = {"av_distance_m": 1.0, "av_speed_mps": 0.5, "wait_time_s": 0.5,
               "curb_distance_m": 0.1, "cw_distance_m": 0.1, "ped_speed_mps": 0.3}


def _has_simulate() -> bool:
    from pedcli.cli import register_commands

    register_commands([])

    return any(c.name == "simulate" for c in app.registered_commands)


pytestmark = pytest.mark.skipif(not _has_simulate(),
                                reason="`pedcli simulate` is not available yet")


def _pedcli(*args: str) -> None:
    out = run_process(*args)  # a module-scoped fixture: no capsys for the in-process runner
    assert out.returncode == 0, out.stderr.decode()


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    root = tmp_path_factory.mktemp("sim")
    _pedcli("simulate", "--participants", "1", "--seed", "5", "--out", str(root / "logs"),
            "--format", "csv")
    _pedcli("ingest", str(root / "logs"), "--out", str(root / "tracks"), "--quiet")
    return {spec.name: read_table(Path(root / "tracks" / f"{spec.name}.parquet"), spec)
            for spec in (PEDESTRIANS, VEHICLES, GAZE, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS)}


@pytest.fixture(scope="module")
def extracted(simulated: dict[str, pd.DataFrame]) -> tuple[dict[str, pd.DataFrame], dict]:
    return extract(simulated)


def test_labels_agree_with_truth(extracted: tuple[dict[str, pd.DataFrame], dict]) -> None:
    _, rep = extracted
    labels = rep["truth_check"]["labels"]
    assert labels["samples"] > 10_000
    assert labels["agreement"] >= 0.95, labels


def test_gap_starts_and_acceptance_match_truth(
        simulated: dict[str, pd.DataFrame],
        extracted: tuple[dict[str, pd.DataFrame], dict]) -> None:
    out, rep = extracted
    truth = simulated["truth_gaps"]
    gaps = out["gaps"]
    assert len(truth) > 10
    # the simulator's truth holds the gaps evaluated at their start; a gap running when the
    # pedestrian enters the decision zone is evaluated there too (evaluated_at = zone_entry)
    starts = gaps[gaps["evaluated_at"] == "gap_start"]
    assert len(starts) == len(truth)
    pairs = match_gaps(starts, truth, tolerance_s=0.1)
    assert len(pairs) == len(truth)
    assert (pairs["accepted"] == pairs["truth_accepted"]).all()
    assert rep["truth_check"]["gaps"]["accepted_agree"] == len(truth)
    # every crossing of the study is found (6 per session)
    assert len(out["crossings"]) == 6 * len(simulated["sessions"])


def test_features_agree_with_latent_inputs(
        simulated: dict[str, pd.DataFrame],
        extracted: tuple[dict[str, pd.DataFrame], dict]) -> None:
    gaps = extracted[0]["gaps"].sort_values("gap_start_s")
    gaps = gaps[gaps["evaluated_at"] == "gap_start"]
    truth = simulated["truth_gaps"].sort_values("gap_start_s")
    m = pd.merge_asof(gaps, truth, on="gap_start_s", by=["session_id", "pedestrian_id"],
                      direction="nearest", tolerance=0.1, suffixes=("", "_truth"))
    assert m["av_speed_mps_truth"].notna().all()
    for col, tol in FEATURE_TOL.items():
        err = (m[col] - m[f"{col}_truth"]).abs()
        assert err.max() <= tol, (col, err.max())
    gaze_err = (m["gaze_ratio"] - m["gaze_ratio_truth"]).abs()
    assert gaze_err.median() <= 0.07 and gaze_err.max() <= 0.25
    assert (m["next_vehicle_id"] == m["vehicle_id"]).all()


def test_no_future_data_on_a_simulated_session(
        simulated: dict[str, pd.DataFrame],
        extracted: tuple[dict[str, pd.DataFrame], dict]) -> None:
    gaps = extracted[0]["gaps"]
    sid = gaps["session_id"].value_counts().index[0]
    session = {k: v[v["session_id"] == sid] for k, v in simulated.items()
               if k in ("pedestrians", "vehicles", "gaze", "sessions")}
    cols = ["av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
            "cw_distance_m", "ped_speed_mps", "action_at_start", "next_vehicle_id"]
    mine = gaps[gaps["session_id"] == sid]
    for _, gap in mine.head(4).iterrows():
        t0 = gap["gap_start_s"]
        cut = {k: (v[v["t_s"] <= t0] if "t_s" in v.columns else v) for k, v in session.items()}
        again = extract(cut)[0]["gaps"]
        row = again[np.isclose(again["gap_start_s"], t0)]
        assert len(row) == 1
        for col in cols:
            a, b = row[col].iloc[0], gap[col]
            assert a == b or (pd.isna(a) and pd.isna(b)), (t0, col, a, b)
