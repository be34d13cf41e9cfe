"""Closed-form behaviour fits: they recover known values, and the packaged values are theirs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.simulate.decision import load_params
from pedcli.simulate.fit_behaviour import fit_behaviour, fit_spawn_probs, fit_wait_x
from pedcli.simulate.fit_decision import load_gaps


def _get(params: dict, path: str):  # type: ignore[no-untyped-def]
    for key in path.split("."):
        params = params[key]
    return params


def test_wait_x_recovers_a_lognormal():
    rng = np.random.default_rng(0)
    n = 4000
    x = 0.3 * np.exp(0.8 * rng.normal(size=n))
    curb = rng.uniform(0.2, 1.2, n)
    df = pd.DataFrame({"session_id": "s", "participant_id": "p01",
                       "crossing_id": np.arange(n) // 4,
                       "gap_start_s": np.arange(n, dtype=float) * 4.0,
                       "wait_time_s": 5.0 + np.arange(n) % 4 * 4.0,  # causal wait > 0
                       "actual_gap_s": 4.0, "accepted": False,
                       "cw_distance_m": np.hypot(x, curb), "curb_distance_m": curb})
    median, sigma = fit_wait_x(df)
    assert median == pytest.approx(0.3, rel=0.05) and sigma == pytest.approx(0.8, rel=0.05)


@pytest.mark.shared_data
def test_packaged_behaviour_values_are_the_fits_of_p01_p07(shared_data):
    gaps = load_gaps(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    params = load_params()
    held = params["decision"]["fit"]["held_out_participants"]
    task = params["task"]
    fitted = fit_behaviour(gaps[~gaps["participant_id"].isin(held)], task["spawn_gaps_s"],
                           task["full_speed_mps"][0])
    assert len(fitted) >= 9 and "task.spawn_gap_probs" in fitted
    for path, value in fitted.items():
        assert _get(params, path) == pytest.approx(value, rel=1e-6), path
    # the fit moves with the data: the held-out participants give other values
    other = fit_behaviour(gaps[gaps["participant_id"].isin(held)])
    assert other["pedestrian.wait_x_lognormal_m"] != fitted["pedestrian.wait_x_lognormal_m"]


def test_spawn_probs_count_the_first_gaps_at_each_spawn_spacing():
    # first gaps of 7 crossings: 3 at the 3 s spacing, 2 at 5 s, 2 elsewhere (not counted);
    # later gaps of a crossing are never counted
    first = [47.0, 45.0, 49.5, 78.0, 60.0, 20.0, 46.0, 46.0]
    rows = [{"session_id": "s", "crossing_id": i, "gap_start_s": 10.0 * i, "av_distance_m": d}
            for i, d in enumerate(first[:6])]
    rows += [{"session_id": "s", "crossing_id": 0, "gap_start_s": 3.0, "av_distance_m": 78.0},
             {"session_id": "t", "crossing_id": 0, "gap_start_s": 1.0, "av_distance_m": 79.0}]
    probs = fit_spawn_probs(pd.DataFrame(rows), [3.0, 5.0], 15.6)
    assert probs == pytest.approx([3 / 5, 2 / 5])


def test_approach_drift_recovers_a_known_stretch():
    """Approach rows whose kerb distance falls linearly over the last 5 m before the wait
    point (from the ball box's 1.8 m to the waiting 0.6 m): the fit finds 5 m."""
    from pedcli.simulate.fit_behaviour import fit_approach_drift

    rng = np.random.default_rng(1)
    rows = []
    for c in range(1, 41):  # crossing 1 is the session's first: left out of the fit
        t = 100.0 * c
        rows.append({"crossing_id": c, "gap_start_s": t, "wait_time_s": 0.0,
                     "ped_speed_mps": 0.1, "cw_distance_m": np.hypot(10.3, 1.8),
                     "curb_distance_m": 1.8})
        for k, a in enumerate(rng.uniform(0.1, 10.0, 3)):
            curb = 0.6 + 1.2 * min(a / 5.0, 1.0) + rng.normal(0, 0.05)
            rows.append({"crossing_id": c, "gap_start_s": t + 3.0 * (k + 1), "wait_time_s": 0.0,
                         "ped_speed_mps": 1.5, "cw_distance_m": np.hypot(a, curb),
                         "curb_distance_m": curb})
        rows.append({"crossing_id": c, "gap_start_s": t + 12.0, "wait_time_s": 8.0,
                     "ped_speed_mps": 0.0, "cw_distance_m": np.hypot(0.2, 0.6),
                     "curb_distance_m": 0.6})
    df = pd.DataFrame(rows).assign(session_id="s", participant_id="p01", actual_gap_s=3.0,
                                   accepted=False)
    assert fit_approach_drift(df) == pytest.approx(5.0, abs=0.16)
    # the session's first crossing, elsewhere, would not move it
    first = (df["crossing_id"] == 1) & (df["wait_time_s"] == 0)
    df.loc[first, "curb_distance_m"] = 5.2
    assert fit_approach_drift(df) == pytest.approx(5.0, abs=0.16)


def test_approach_profile_recovers_a_known_profile():
    """Approach rows on min(sqrt(2 a (box - x)), v_c, max(v_k, sqrt(2 b (x - x_w)))) (plus
    noise): the fit finds a, b and v_k; waiting rows and the session's first crossing are
    left out."""
    from pedcli.simulate.fit_behaviour import approach_profile_speed, fit_approach_profile

    rng = np.random.default_rng(4)
    rows = []
    for c in range(1, 401):
        x = float(rng.uniform(0.0, 10.4))
        v = float(approach_profile_speed(np.array([x]), 0.8, 1.2, 0.6, 1.9, 10.4, 0.2)[0])
        rows.append({"session_id": "s", "participant_id": "p01", "crossing_id": c,
                     "gap_start_s": 100.0 * c, "wait_time_s": 0.0, "actual_gap_s": 3.0,
                     "accepted": False, "ped_speed_mps": v + rng.normal(0, 0.05),
                     "curb_distance_m": 0.8, "cw_distance_m": float(np.hypot(x, 0.8))})
    rows.append({"session_id": "s", "participant_id": "p01", "crossing_id": 0,
                 "gap_start_s": 0.0, "wait_time_s": 0.0, "actual_gap_s": 3.0,
                 "accepted": False, "ped_speed_mps": 9.0, "curb_distance_m": 0.8,
                 "cw_distance_m": 1.0})  # the session's first crossing: left out
    fit = fit_approach_profile(pd.DataFrame(rows), 10.4, 0.2)
    assert fit["approach_accel_mps2"] == pytest.approx(0.8, rel=0.05)
    assert fit["approach_decel_mps2"] == pytest.approx(1.2, rel=0.08)
    assert fit["approach_kerb_speed_mps"] == pytest.approx(0.6, abs=0.05)
    assert fit["cruise_mps"] == pytest.approx(1.9, abs=0.05)
    assert fit["n"] == 400
