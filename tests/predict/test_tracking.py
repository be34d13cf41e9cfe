"""The causal CV Kalman filter: accuracy, repairs, causality, noise tuning."""

from __future__ import annotations

import numpy as np

from pedcli.predict.tracking import (
    TrackingParams,
    cv_error_1s,
    state_at,
    track_closed_form,
    track_many,
    track_pedestrian,
    tune_noise,
)


def _line(n=300, rate=60.0, v=(1.4, -0.3), noise=0.02, seed=0, jitter=0.003, drop=0.0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate + rng.normal(0, jitter, n)
    t = np.sort(t)
    keep = rng.random(n) >= drop
    t = t[keep]
    x = -10 + v[0] * t + rng.normal(0, noise, len(t))
    y = -4 + v[1] * t + rng.normal(0, noise, len(t))
    return t, x, y


def test_velocity_recovered_with_jitter_and_drops():
    t, x, y = _line(drop=0.2, jitter=0.004)
    tr = track_pedestrian(t, x, y)
    vx, vy = tr.state[-60:, 2].mean(), tr.state[-60:, 3].mean()
    assert abs(vx - 1.4) < 0.08 and abs(vy + 0.3) < 0.08
    assert tr.report.rejected == 0 and tr.report.restarts == 0


def test_repairs_are_counted():
    t, x, y = _line(n=200, jitter=0.0)
    t = np.concatenate([t, t[:3]])  # duplicates
    x = np.concatenate([x, x[:3]])
    y = np.concatenate([y, y[:3]])
    x[50] = np.nan
    x[120] += 5.0  # an outlier
    perm = np.arange(len(t))
    perm[[10, 11]] = perm[[11, 10]]  # out of order
    tr = track_pedestrian(t[perm], x[perm], y[perm])
    r = tr.report
    assert r.samples == 203 and r.duplicates == 3 and r.missing == 1
    assert r.out_of_order >= 1 and r.rejected == 1
    assert len(tr.t_s) == 203 - 3 - 1 - 1
    # the outlier did not drag the state
    i = np.searchsorted(tr.t_s, t[121])
    assert abs(tr.state[i, 0] - (-10 + 1.4 * tr.t_s[i])) < 0.1


def test_long_gap_restarts_the_filter():
    t, x, y = _line(n=200, jitter=0.0)
    t[100:] += 3.0
    tr = track_pedestrian(t, x, y, TrackingParams(max_gap_s=1.0))
    assert tr.report.restarts == 1
    assert tr.segment[-1] == 1 and tr.segment_start_s[-1] == t[100]


def test_filter_is_causal():
    t, x, y = _line(n=300)
    full = track_pedestrian(t, x, y)
    cut = track_pedestrian(t[:150], x[:150], y[:150])
    np.testing.assert_allclose(cut.state, full.state[:150], rtol=0, atol=1e-12)
    st, age, _ = state_at(full, np.array([t[149] + 0.01]))
    st2, _, _ = state_at(cut, np.array([t[149] + 0.01]))
    np.testing.assert_allclose(st, st2)
    assert abs(age[0] - 0.01) < 1e-12


def test_tuning_picks_a_better_point_than_the_extremes():
    tracks = []
    for s in range(3):
        t, x, y = _line(n=600, seed=s, noise=0.05)
        # a stop halfway: the pedestrian waits, so the filter must follow a change
        x = np.where(t > 5, x - 1.4 * (t - 5), x)
        y = np.where(t > 5, y + 0.3 * (t - 5), y)
        tracks.append((t, x, y))
    best, scores = tune_noise(tracks, accel_psd_grid=(0.01, 0.5, 50.0),
                              meas_sd_grid=(0.001, 0.05, 1.0))
    assert scores[(best.accel_psd_m2ps3, best.meas_sd_m)] < min(
        scores[(0.01, 1.0)], scores[(50.0, 0.001)])
    assert cv_error_1s(tracks, best) == scores[(best.accel_psd_m2ps3, best.meas_sd_m)]


def _messy_tracks(n_tracks=30, seed=0):
    """Tracks with jitter, drops, outliers, NaNs, repeated times and long gaps."""
    rng = np.random.default_rng(seed)
    tracks = []
    for _ in range(n_tracks):
        n = int(rng.integers(1, 700))
        t = np.cumsum(rng.exponential(1 / 60, n))
        t[n // 2:] += rng.choice([0.0, 0.0, 2.5])  # sometimes a gap longer than max_gap_s
        x = -10 + 1.3 * t + rng.normal(0, 0.03, n)
        y = -4 - 0.2 * t + rng.normal(0, 0.03, n)
        bad = rng.random(n) < 0.03
        x[bad] += rng.normal(0, 3.0, int(bad.sum()))  # outliers, some gated
        x[rng.random(n) < 0.01] = np.nan
        if n > 10:
            t[3] = t[2]
        tracks.append((t, x, y))
    return tracks


def test_closed_form_filter_equals_the_filterpy_reference():
    tracks = _messy_tracks()
    ref = [track_pedestrian(t, x, y) for t, x, y in tracks]
    vec = [track_closed_form(t, x, y) for t, x, y in tracks]
    assert sum(r.report.rejected for r in ref) > 20
    assert sum(r.report.restarts for r in ref) > 3
    for a, b in zip(ref, vec, strict=True):
        np.testing.assert_array_equal(a.t_s, b.t_s)
        np.testing.assert_allclose(b.state, a.state, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(a.segment, b.segment)
        np.testing.assert_array_equal(a.segment_start_s, b.segment_start_s)
        assert vars(a.report) == vars(b.report)


def test_track_many_dispatches_to_either_implementation():
    tracks = _messy_tracks(seed=1)[:8]
    a = track_many(tracks)
    b = track_many(tracks, TrackingParams(implementation="filterpy"))
    assert [len(u.t_s) for u in a] == [len(v.t_s) for v in b]
    for u, v in zip(a, b, strict=True):
        np.testing.assert_allclose(u.state, v.state, rtol=0, atol=1e-9)
    import pytest

    with pytest.raises(ValueError, match="unknown tracking implementation"):
        track_many(tracks, TrackingParams(implementation="kalmanish"))
