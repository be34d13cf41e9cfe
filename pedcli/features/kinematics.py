"""Causal velocity estimates along one track, and time-weighted window means.

The velocity at sample i is the least-squares slope of position against time over the
samples j <= i with t_i - t_j <= ``window_s`` (a trailing window: no future sample, no
centred difference). Actual timestamps are used, so jitter and dropped samples only change
the weights; when the window holds fewer than ``min_samples`` samples (after a dropout) it is
stretched back to the last ``min_samples`` samples, but never beyond ``max_span_s``.
Duplicated timestamps are harmless (they add a point at the same time).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class VelocityParams:
    """Trailing least-squares window (seconds, samples)."""

    window_s: float = 0.25
    min_samples: int = 6
    max_span_s: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def window_starts(t_s: FloatArray, params: VelocityParams) -> npt.NDArray[np.int64]:
    """For each sample i of a sorted time array, the first index of its trailing window."""
    n = len(t_s)
    idx = np.arange(n)
    start = np.searchsorted(t_s, t_s - params.window_s, side="left")
    start = np.minimum(start, np.maximum(idx - params.min_samples + 1, 0))
    limit = np.searchsorted(t_s, t_s - params.max_span_s, side="left")
    return np.maximum(start, limit).astype(np.int64)


def causal_velocity(
    t_s: npt.ArrayLike, x_m: npt.ArrayLike, y_m: npt.ArrayLike,
    params: VelocityParams = VelocityParams(),
) -> tuple[FloatArray, FloatArray]:
    """Velocities (vx, vy) in m/s, shape (n,), of one track sorted by time.

    Where the window holds a single time (the first sample, or after a dropout longer than
    ``max_span_s``) the previous estimate is kept, and 0 before any estimate exists.
    """
    vx, vy, _, _ = causal_fit(t_s, x_m, y_m, params)
    return vx, vy


def causal_fit(
    t_s: npt.ArrayLike, x_m: npt.ArrayLike, y_m: npt.ArrayLike,
    params: VelocityParams = VelocityParams(),
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(vx, vy, xf, yf): the trailing least-squares lines' slopes (m/s) and their values at
    each sample's own time (m): causally smoothed positions, without lag at constant velocity
    (the raw position where the window holds a single time)."""
    t = np.asarray(t_s, dtype=np.float64)
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    n = len(t)
    if n == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0)
    idx = np.arange(n)
    start = window_starts(t, params)
    count = idx - start + 1
    s0 = np.zeros(n)
    s1 = np.zeros(n)
    s2 = np.zeros(n)
    sx = np.zeros(n)
    sy = np.zeros(n)
    stx = np.zeros(n)
    sty = np.zeros(n)
    for k in range(int(count.max())):
        use = count > k
        j = np.where(use, idx - k, idx)
        w = use.astype(np.float64)
        dt = (t[j] - t) * w
        dx = (x[j] - x) * w
        dy = (y[j] - y) * w
        s0 += w
        s1 += dt
        s2 += dt * dt
        sx += dx
        sy += dy
        stx += dt * dx
        sty += dt * dy
    den = s0 * s2 - s1 * s1
    ok = den > 1e-12 * np.maximum(s0 * s0, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.where(ok, (s0 * stx - s1 * sx) / np.where(ok, den, 1.0), np.nan)
        vy = np.where(ok, (s0 * sty - s1 * sy) / np.where(ok, den, 1.0), np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        # line value at dt = 0: mean + slope * (0 - mean dt), in coordinates relative to x_i
        xf = np.where(ok, x + (sx - np.nan_to_num(vx) * s1) / s0, x)
        yf = np.where(ok, y + (sy - np.nan_to_num(vy) * s1) / s0, y)
    return _ffill_zero(vx), _ffill_zero(vy), xf, yf


def _ffill_zero(v: FloatArray) -> FloatArray:
    """Replace NaN by the previous finite value (0 before the first)."""
    good = np.isfinite(v)
    if good.all():
        return v
    last = np.where(good, np.arange(len(v)), -1)
    np.maximum.accumulate(last, out=last)
    return np.where(last >= 0, v[np.maximum(last, 0)], 0.0)


def hold_durations(t_s: FloatArray, max_hold_s: float) -> FloatArray:
    """How long each sample of a sorted time array holds: until the next one, at most
    ``max_hold_s`` (the last sample holds ``max_hold_s``)."""
    t = np.asarray(t_s, dtype=np.float64)
    if len(t) == 0:
        return np.zeros(0)
    nxt = np.append(t[1:], np.inf)
    return np.minimum(nxt - t, max_hold_s)


def window_mean(
    t_s: FloatArray, values: FloatArray, t_end_s: npt.ArrayLike, window_s: float,
    max_hold_s: float,
) -> tuple[FloatArray, FloatArray]:
    """Time-weighted mean of a sample-and-hold signal over ``[t_end - window_s, t_end]``.

    Sample i (sorted ``t_s``) holds its value from t_i until the next sample, at most
    ``max_hold_s``; only the part of each hold inside the window counts, and the window is
    clipped at ``t_end`` — so the result uses samples at or before ``t_end`` only.
    Returns (mean, covered seconds), each of shape ``t_end.shape``; the mean is NaN where
    nothing covers the window. Vectorised over ``t_end`` with cumulative integrals.
    """
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    ends = np.asarray(t_end_s, dtype=np.float64)
    if len(t) == 0:
        nan = np.full(ends.shape, np.nan)
        return nan, np.zeros(ends.shape)
    hold = hold_durations(t, max_hold_s)
    stop = t + hold
    # integral of (value, coverage) over [a, b] = F(b) - F(a) with F piecewise linear
    cum_v = np.concatenate([[0.0], np.cumsum(v * hold)])
    cum_c = np.concatenate([[0.0], np.cumsum(hold)])

    def integral(at: FloatArray) -> tuple[FloatArray, FloatArray]:
        # samples fully held before `at`, plus the partial hold of the last one starting <= at
        k = np.searchsorted(t, at, side="right")  # samples with t_i <= at
        last = np.maximum(k - 1, 0)
        partial = np.where(k > 0, np.clip(np.minimum(at, stop[last]) - t[last], 0.0, None), 0.0)
        full_v = cum_v[np.maximum(k - 1, 0)] * (k > 0)
        full_c = cum_c[np.maximum(k - 1, 0)] * (k > 0)
        return full_v + partial * v[last] * (k > 0), full_c + partial * (k > 0)

    bv, bc = integral(ends)
    av, ac = integral(ends - window_s)
    cover = bc - ac
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(cover > 1e-9, (bv - av) / np.where(cover > 1e-9, cover, 1.0), np.nan)
    return mean, cover
