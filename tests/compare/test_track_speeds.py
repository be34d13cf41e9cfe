"""Walking speeds measured as the authors did, on tracks with known speeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.compare import track_speeds as ts
from tests.compare.scripted import scripted_actions, scripted_crossings


def test_constant_speed_is_exact_on_an_irregular_track():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.01, 0.04, 600))  # jittered ~40 Hz, about 15 s
    grid, speed = ts.track_speed(t, 1.3 * t, -0.5 * t)
    assert speed == pytest.approx(np.hypot(1.3, 0.5), abs=1e-9)
    # full windows only: the first and last (11 - 1) / 2 + (5 - 1) / 2 samples have no speed
    assert grid[0] == pytest.approx(t[0] + 0.7) and grid[-1] <= t[-1] - 0.7 + 1e-9


def test_a_start_from_standing_is_smoothed_symmetrically():
    # standing until t = 5 s, then 1.5 m/s: the smoothed speed is half way at the step
    t = np.arange(0.0, 10.0, 0.01)
    x = np.where(t < 5.0, 0.0, 1.5 * (t - 5.0))
    grid, speed = ts.track_speed(t, x, np.zeros_like(t))
    assert np.interp(5.0, grid, speed) == pytest.approx(0.75, abs=0.01)
    # the ramp lasts the two windows: 0 before 5 - 0.8 s, 1.5 m/s after 5 + 0.8 s
    assert speed[grid < 4.15].max() < 1e-9
    assert speed[grid > 5.85] == pytest.approx(1.5, abs=1e-9)


def test_crossing_and_sidewalk_speeds_per_crossing():
    c = scripted_crossings(n_participants=2, per_participant=2, sidewalk_mps=1.3,
                           crossing_mps=1.7, speed_step_mps=0.2)
    actions, c = scripted_actions(c)
    out = ts.crossing_speeds(actions, c)
    # straight legs at the scripted speeds, joined by right-angle turns at the kerbs. An
    # average of velocities is never faster than the fastest of them, and a turn changes the
    # smoothed speed only within the 0.8 s half-width of the two windows: over a crossing of
    # T s the mean lies in [v (1 - 0.8 / T), v]
    v = np.array([1.7, 1.7, 1.9, 1.9])
    dur = (5.0 + 3.5) / v  # kerb at |y| = 5 m, far road edge at 3.5 m
    cross = out["crossing_speed_mps"].to_numpy()
    assert np.all(cross <= v + 1e-9) and np.all(cross >= v * (1 - 0.8 / dur))
    for col in ("sidewalk_speed_before_mps", "sidewalk_speed_after_mps"):
        side = out[col].to_numpy()  # 6 s legs; near the turn the crossing speed blends in
        assert np.all(side >= np.array([1.3, 1.3, 1.5, 1.5]) * (1 - 0.8 / 6.0))
        assert np.all(side <= v + 1e-9)
    assert list(out.columns) == list(c.columns)


def test_standing_samples_and_missing_tracks_give_no_sidewalk_speed():
    c = scripted_crossings(n_participants=1, per_participant=2)
    actions, c = scripted_actions(c)
    still = actions["pedestrian_id"] == "ped0"
    actions.loc[still, ["x_m", "y_m"]] = [0.0, 5.0]  # a track that never moves
    actions = actions[actions["pedestrian_id"] != "ped1"]  # no track for crossing 1
    out = ts.crossing_speeds(actions, c)
    assert out.loc[0, list(ts.SPEED_COLUMNS[:2])].isna().all()  # never above 0.10 m/s
    assert out.loc[0, "crossing_speed_mps"] == 0.0  # every cross sample counts
    assert out.loc[1, list(ts.SPEED_COLUMNS)].isna().all()
    assert isinstance(out, pd.DataFrame)
