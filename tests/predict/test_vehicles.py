"""Vehicles at the prediction origins: along-road velocity from the trailing second."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.predict.vehicles import vehicles_at_origins


def _car(vid: str, t: np.ndarray, x: np.ndarray, y: np.ndarray, speed: float) -> pd.DataFrame:
    return pd.DataFrame({"session_id": "s", "vehicle_id": vid, "t_s": t, "x_m": x, "y_m": y,
                         "speed_mps": speed, "lane": pd.NA})


def test_direction_and_along_road_speed_from_the_trailing_second():
    t = np.arange(0.0, 3.0, 1 / 24)
    rng = np.random.default_rng(0)
    # creeping +x at 0.5 m/s with 1 cm noise: single frames go backwards now and then
    creep = _car("a", t, -8.0 + 0.5 * t + rng.normal(0, 0.01, len(t)), np.full(len(t), 2.0),
                 0.5)
    assert (np.diff(creep["x_m"]) < 0).any()
    # travelling -x at 10 m/s; turning: x stops changing, y grows at 2 m/s
    back = _car("b", t, 40.0 - 10.0 * t, np.full(len(t), -2.0), 10.0)
    turn = _car("c", t, np.where(t < 1.5, 3.0 + 2.0 * t, 6.0), np.where(t < 1.5, 1.0,
                                                                        1.0 + 2.0 * (t - 1.5)),
                2.0)
    origins = np.array([2.9])
    for df, v_expected in ((creep, 0.5), (back, -10.0), (turn, 0.0)):
        _, V, _ = vehicles_at_origins(df, origins, np.array([0.0 if df is not turn else 10.0]))
        assert V[0, 0] == pytest.approx(v_expected, abs=1e-9)
        assert np.isnan(V[0, 1:]).all()
