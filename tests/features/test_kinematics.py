"""Causal velocities, window means and the minimum-duration labeller."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pedcli.features.actions import min_duration_filter, schmitt_stationary
from pedcli.features.guards import APPROACH, CROSS, WAIT
from pedcli.features.kinematics import VelocityParams, causal_fit, causal_velocity, window_mean


def _jittered(rng: np.random.Generator, n: int, rate: float) -> np.ndarray:
    t = np.arange(n) / rate + rng.uniform(-0.3, 0.3, n) / rate
    t = np.sort(t)
    return t[rng.random(n) > 0.1]  # 10 % dropped


def test_constant_velocity_is_exact_despite_jitter_and_drops() -> None:
    rng = np.random.default_rng(0)
    t = _jittered(rng, 600, 60.0)
    vx, vy = causal_velocity(t, 2.0 + 1.3 * t, -0.7 * t)
    assert np.allclose(vx[3:], 1.3) and np.allclose(vy[3:], -0.7)
    _, _, xf, yf = causal_fit(t, 2.0 + 1.3 * t, -0.7 * t)
    assert np.allclose(xf, 2.0 + 1.3 * t) and np.allclose(yf, -0.7 * t)


def test_velocity_uses_no_future_sample() -> None:
    rng = np.random.default_rng(1)
    t = _jittered(rng, 400, 30.0)
    x = np.cumsum(rng.normal(0, 0.05, len(t)))
    y = np.sin(t)
    vx, vy = causal_velocity(t, x, y)
    for cut in (50, 123, 300):
        cvx, cvy = causal_velocity(t[:cut], x[:cut], y[:cut])
        assert np.array_equal(cvx, vx[:cut]) and np.array_equal(cvy, vy[:cut])
    # changing the future never changes the past
    x2 = x.copy()
    x2[200:] += 5.0
    vx2, _ = causal_velocity(t, x2, y)
    assert np.array_equal(vx2[:200], vx[:200]) and not np.allclose(vx2[200:], vx[200:])


def test_window_stretches_after_a_dropout_and_noise_is_small() -> None:
    rng = np.random.default_rng(2)
    t = np.concatenate([np.arange(0, 5, 1 / 30), np.arange(5.6, 10, 1 / 30)])  # 0.6 s gap
    x = 1.5 * t + rng.normal(0, 0.01, len(t))
    vx, _ = causal_velocity(t, x, np.zeros_like(t), VelocityParams(window_s=0.25))
    after = np.searchsorted(t, 5.6)
    assert abs(vx[after] - 1.5) < 0.1  # the stretched window reaches back over the gap
    assert np.std(vx[10:] - 1.5) < 0.08


def test_window_mean_is_time_weighted_and_causal() -> None:
    t = np.array([0.0, 0.1, 0.5, 0.6, 1.0])
    v = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    # over [0, 1]: 1 on [0, .1) and [.5, .6), 0 elsewhere (holds capped at 0.3 s): 0.2 / 0.8
    mean, cover = window_mean(t, v, np.array([1.0]), 1.0, max_hold_s=0.3)
    assert np.isclose(cover[0], 0.1 + 0.3 + 0.1 + 0.3) and np.isclose(mean[0], 0.2 / 0.8)
    # a window ending between samples only uses the hold up to its end
    mean, cover = window_mean(t, v, np.array([0.55]), 0.5, max_hold_s=0.3)
    assert np.isclose(cover[0], 0.05 + 0.3 + 0.05) and np.isclose(mean[0], (0.05 + 0.05) / 0.4)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 20.0), min_size=2, max_size=60, unique=True),
       st.floats(0.5, 20.0))
def test_window_mean_ignores_later_samples(times: list[float], t_end: float) -> None:
    t = np.sort(np.array(times))
    v = np.sin(t * 7.0)
    full, _ = window_mean(t, v, np.array([t_end]), 1.0, 0.25)
    keep = t <= t_end
    if keep.sum() == 0:
        return
    cut, _ = window_mean(t[keep], v[keep], np.array([t_end]), 1.0, 0.25)
    assert np.allclose(full, cut, equal_nan=True)


def test_schmitt_trigger_holds_between_thresholds() -> None:
    s = np.array([0.1, 0.32, 0.34, 0.5, 0.32, 0.2, 0.32])
    assert schmitt_stationary(s, 0.3, 0.35).tolist() == [True, True, True, False, False, True,
                                                         True]


def test_minimum_duration_suppresses_flicker_and_reports_onsets() -> None:
    t = np.arange(0, 2.0, 0.02)
    raw = np.full(len(t), APPROACH, dtype=np.int8)
    raw[30:32] = WAIT  # a 0.04 s blip
    raw[50:] = CROSS   # a real change at t = 1.0
    labels, onset = min_duration_filter(t, raw, 0.05)
    assert (labels[:50] == APPROACH).all()
    first = int(np.flatnonzero(labels == CROSS)[0])
    assert np.isclose(t[first], 1.06)  # switched once the state had lasted 0.05 s
    assert np.isclose(onset[first], 1.0) and np.isclose(onset[10], 0.0)
    # causal: labels of a prefix do not depend on what follows
    lab2, _ = min_duration_filter(t[:52], raw[:52], 0.05)
    assert np.array_equal(lab2, labels[:52])
