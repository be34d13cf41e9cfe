"""The labeller's standing / moving decision reads the speed at the sample's own time
(``actions.speed_now``): a set-off from standing is seen as soon as the speed there passes
the guard's threshold, whatever the acceleration, and standing still stays standing."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.features.actions import LabelParams, label_track, speed_now
from pedcli.features.guards import APPROACH, WAIT, WALKAWAY, GuardThresholds
from pedcli.features.kinematics import VelocityParams, causal_velocity

HALF = 3.5
TH = GuardThresholds()


def _quantised(v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Tracker positions: 0.3 mm noise, logged at 1 cm (the simulator's tracker)."""
    return np.round((v + rng.normal(0.0, 0.0003, v.size)) / 0.01) * 0.01


def test_speed_now_is_the_speed_at_the_sample_under_constant_acceleration() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(np.arange(0.0, 3.0, 1 / 56) + rng.uniform(-0.004, 0.004, 168))
    a = 0.9
    x = 0.5 * a * np.maximum(t - 1.0, 0.0) ** 2
    y = 0.3 * t  # and a constant lateral drift
    vx, vy = causal_velocity(t, x, y)
    line = np.hypot(vx, vy)
    now = speed_now(t, x, y, line)
    true = np.hypot(a * np.maximum(t - 1.0, 0.0), 0.3)
    steady = t > 1.0 + VelocityParams().window_s + 0.02  # the window inside the acceleration
    assert np.allclose(now[steady], true[steady], atol=1e-9)
    # the straight line is the speed about half a window earlier: 0.9 * 0.125 = 0.11 m/s lower
    assert np.all(a * (t[steady] - 1.0) - vx[steady] > 0.09)
    # before a window spans half its length (the track's first samples) the line's speed
    assert np.array_equal(now[:3], line[:3])
    # causal: a prefix gives the same values
    assert np.array_equal(speed_now(t[:100], x[:100], y[:100], line[:100]), now[:100])


@pytest.mark.parametrize("accel", [0.9, 1.8])
def test_a_slow_set_off_far_out_is_seen_when_its_speed_passes_the_threshold(accel: float
                                                                           ) -> None:
    """Walk away to a ball box 10.36 m out, stand 2 s, set off back towards the crosswalk at
    ``accel`` from rest (56 Hz, 1 cm positions): walk away while standing (held), then
    approach. A slow set-off (0.9 m/s^2) reaches ``move_speed_mps`` after the window's
    length: seen then (plus the minimum duration and a few samples), where the straight
    line's speed passes the threshold about half a window (0.125 s) later; a brisk one
    (1.8 m/s^2) passes it within the first window, where the bound of twice the line's speed
    holds it back a little, still before the line's."""
    rng = np.random.default_rng(1)
    rate = 56.0
    t = np.arange(0.0, 6.0, 1 / rate)
    stop, go = 1.0, 3.0
    # decelerating from 1.2 m/s to rest at -10.36 m by t = 1, standing, then setting off
    # walking away along -x (x decreasing to -10.36), standing, then back along +x
    x_true = np.where(t < stop, -10.36 + 0.6 * (stop - t) ** 2,
                      np.where(t < go, -10.36, -10.36 + 0.5 * accel * (t - go) ** 2))
    x = _quantised(x_true, rng)
    y = _quantised(np.full(t.size, -5.0), rng)
    vx, vy = causal_velocity(t, x, y)
    labels, _ = label_track(t, x, y, vx, vy, HALF, TH, LabelParams())
    standing = (t > stop + 0.3) & (t < go)
    assert (labels[standing] == WALKAWAY).all()
    first = float(t[np.flatnonzero((labels == APPROACH) & (t > go))[0]])
    expect = go + TH.move_speed_mps / accel + LabelParams().min_duration_s
    assert first >= expect - 0.02
    assert (labels[t >= first] == APPROACH).all()
    line = np.hypot(vx, vy)
    late = float(t[np.flatnonzero((line > TH.move_speed_mps) & (t > go))[0]])
    if accel < 1.0:
        assert first <= expect + 4 / rate
        assert late - (first - LabelParams().min_duration_s) > 0.09
    else:
        assert late - (first - LabelParams().min_duration_s) > 0.03


def test_standing_still_with_tracker_noise_stays_wait() -> None:
    """A pedestrian standing at the kerb for 20 s (30 Hz, 1 cm positions, a position exactly
    on a rounding edge so that it toggles) is wait on every sample."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 20.0, 1 / 30)
    x = _quantised(np.full(t.size, -0.505), rng)
    y = _quantised(np.full(t.size, -4.305), rng)
    vx, vy = causal_velocity(t, x, y)
    labels, _ = label_track(t, x, y, vx, vy, HALF, TH, LabelParams())
    assert (labels == WAIT).all()
    now = speed_now(t, x, y, np.hypot(vx, vy))
    assert now[10:].max() < TH.wait_speed_mps


@pytest.mark.parametrize("noise_m", [0.02, 0.03])
def test_centimetre_noise_on_a_standing_pedestrian_does_not_read_as_moving(noise_m: float
                                                                           ) -> None:
    """A pedestrian standing 60 s at the kerb under white position noise of 2-3 cm per axis at
    30 Hz (a coarse real-world tracker): the quadratic's slope is mostly noise there, so the
    speed at the sample must fall back to the straight line's, and the labels flicker no more
    than the straight line's speed alone makes them (without the curvature test the 2 cm track
    switched ~30 times a minute, the straight line ~1.5)."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 60.0, 1 / 30)
    x = -0.6 + rng.normal(0.0, noise_m, t.size)
    y = -4.3 + rng.normal(0.0, noise_m, t.size)
    vx, vy = causal_velocity(t, x, y)
    line = np.hypot(vx, vy)
    now = speed_now(t, x, y, line)
    moving_line = float(np.mean(line > TH.move_speed_mps))
    assert np.mean(now > TH.move_speed_mps) <= 1.5 * moving_line + 0.002
    labels, _ = label_track(t, x, y, vx, vy, HALF, TH, LabelParams())
    switches = int(np.sum(labels[1:] != labels[:-1]))
    assert switches <= (6 if noise_m < 0.025 else 30)
