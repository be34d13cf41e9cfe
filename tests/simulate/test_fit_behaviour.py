"""Closed-form behaviour fits: they recover known values, and the packaged values are theirs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.simulate.decision import load_params
from pedcli.simulate.fit_behaviour import fit_behaviour, fit_wait_x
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
    fitted = fit_behaviour(gaps[~gaps["participant_id"].isin(held)])
    assert len(fitted) >= 8
    for path, value in fitted.items():
        assert _get(params, path) == pytest.approx(value, rel=1e-6), path
    # the fit moves with the data: the held-out participants give other values
    other = fit_behaviour(gaps[gaps["participant_id"].isin(held)])
    assert other["pedestrian.wait_x_lognormal_m"] != fitted["pedestrian.wait_x_lognormal_m"]
