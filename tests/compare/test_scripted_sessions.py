"""Acceptance: walking speeds and gaps from scripted sessions through `features` to `compare`.

The features helper's base scene (tests/features/scripted.py: sidewalk 1.4 m/s, crossing
1.6 m/s, the accepted gap from stepping onto the road to the next vehicle passing) is replayed
slower or faster per participant by scaling time by k: every speed becomes speed / k and every
duration duration * k, so each participant's true speeds and gap are known.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pedcli.compare import run_compare
from pedcli.compare.track_speeds import track_speed
from pedcli.features.stage import run_features
from pedcli.io.parquet import write_table
from pedcli.tables import GAZE, PEDESTRIANS, SESSIONS, VEHICLES
from tests.features import scripted

SCALES = (0.9, 1.0, 1.1, 1.25)  # time scale per participant
SPECS = {"pedestrians": PEDESTRIANS, "vehicles": VEHICLES, "gaze": GAZE, "sessions": SESSIONS}


def scaled_scene(k: float, i: int) -> dict[str, pd.DataFrame]:
    s = scripted.base_scene(seed=i, session_id=f"s{i}", mirror_y=bool(i % 2))
    peds = s.pedestrians.assign(t_s=s.pedestrians["t_s"] * k)
    veh = s.vehicles.assign(t_s=s.vehicles["t_s"] * k, speed_mps=s.vehicles["speed_mps"] / k)
    gaze = s.gaze.assign(t_s=s.gaze["t_s"] * k)
    sess = s.sessions.assign(participant_id=f"p{i:02d}")
    return {"pedestrians": peds, "vehicles": veh, "gaze": gaze, "sessions": sess}


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    root = tmp_path_factory.mktemp("scripted")
    scenes = [scaled_scene(k, i) for i, k in enumerate(SCALES)]
    for name, spec in SPECS.items():
        write_table(pd.concat([sc[name] for sc in scenes], ignore_index=True), spec,
                    root / "tracks" / f"{name}.parquet")
    run_features(root / "tracks", root / "features")
    run_compare(root / "features", root / "comparison", bootstrap=50, seed=1)
    return json.loads((root / "comparison" / "comparison.json").read_text())


def true_crossing_speed(k: float) -> float:
    """The authors' measure (track_speeds) of the noise-free scripted path over the true
    crossing, start of motion to the far road edge: below CROSS_V / k, since the centred
    windows ramp the speed up from standing (tests/compare/test_track_speeds.py)."""
    t = np.arange(0.0, scripted.T_END, 0.01)
    x, y = scripted.ped_position(t)
    grid, speed = track_speed(t * k, x, y)
    t_exit = scripted.T_CROSS + (scripted.KERB_Y + scripted.HALF) / scripted.CROSS_V
    inside = (grid >= scripted.T_CROSS * k) & (grid <= t_exit * k)
    return float(speed[inside].mean())


def test_walking_speeds_within_005(comparison):
    ks = np.array(SCALES)
    ws = comparison["walking_speed_mps"]
    assert ws["n_crossings"] == len(SCALES) and ws["n_participants"] == len(SCALES)
    assert ws["sidewalk"] == pytest.approx(np.mean(scripted.WALK / ks), abs=0.05)
    truth = np.array([true_crossing_speed(k) for k in SCALES])
    assert np.all(truth < scripted.CROSS_V / ks)
    assert ws["crossing"] == pytest.approx(np.mean(truth), abs=0.05)
    assert ws["crossing_sd"] == pytest.approx(np.std(truth, ddof=1), abs=0.05)
    t = comparison["walking_speed_test"]
    assert t["n_participants"] == len(SCALES)
    assert t["mean_difference_mps"] == pytest.approx(
        np.mean((scripted.CROSS_V - scripted.WALK) / ks), abs=0.05)


def test_accepted_gaps_are_the_scripted_ones(comparison):
    entry = scripted.T_CROSS + (scripted.KERB_Y - scripted.HALF) / scripted.CROSS_V
    expected = (28.0 - entry) * np.array(SCALES)  # the last vehicle passes at t = 28 (k = 1)
    gs = comparison["gap_sample"]
    assert gs["n_used"] == len(SCALES) and gs["excluded_vehicle_stopped"] == 0
    assert gs["mean_s"] == pytest.approx(expected.mean(), abs=0.1)
    assert gs["median_s"] == pytest.approx(np.median(expected), abs=0.1)
