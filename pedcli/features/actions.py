"""Action labels along measured tracks: guards g1..g4 + hysteresis + a minimum duration.

Per pedestrian track (sorted by time), causally:

1. velocities from :func:`pedcli.features.kinematics.causal_velocity` (trailing window);
2. standing / moving with a Schmitt trigger on the speed *at the sample's time*
   (:func:`speed_now`): standing once it is below ``wait_speed_mps``, moving again once it is
   above ``move_speed_mps`` (the guard's hysteresis, :mod:`pedcli.features.guards`). The
   straight line of step 1 gives its window's mean velocity, i.e. the velocity about half a
   window (0.125 s) *before* the sample while the pedestrian speeds up or slows down; a
   quadratic over the same samples gives the velocity at the sample itself (exactly, under a
   constant acceleration), where its curvature is significant against the window's noise
   (else the line's speed) and bounded by twice the line's speed. A
   set-off from standing is then seen when its speed passes ``move_speed_mps``, not half a
   window later (a slow set-off, 0.9 m/s^2, reaches 0.35 m/s 0.39 s after it starts; the
   line's speed did 0.52 s after). Direction (approach, walk away, cross) stays with the
   straight line's velocity;
3. the guard rules of :func:`pedcli.features.guards.classify`; inside the crosswalk deadband
   approach / walk away follows the last state outside it (cross counting as walk away);
   standing beyond ``wait_zone_m`` keeps the previous state;
4. a minimum duration: the label switches to a new state only after the guards have given
   that state for ``min_duration_s`` (so tracker noise cannot make it flicker). This delays
   every switch by ``min_duration_s`` and never uses a later sample.

Besides the causal labels, :func:`label_track` returns for every sample the *onset* time of
its label's run: the time the guards first gave that state (``min_duration_s`` before the
switch). Onsets are known at the switch, so features may use them; crossings use them as
start and end times.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import special

from pedcli.features.guards import (
    APPROACH,
    CROSS,
    WAIT,
    WALKAWAY,
    GuardThresholds,
    classify,
)
from pedcli.features.kinematics import VelocityParams, window_starts

FloatArray = npt.NDArray[np.float64]
CodeArray = npt.NDArray[np.int8]


@dataclass(frozen=True)
class LabelParams:
    """Minimum duration of a state before the label switches (s)."""

    min_duration_s: float = 0.05

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def schmitt_stationary(speed_mps: FloatArray, low: float, high: float) -> npt.NDArray[np.bool_]:
    """Standing flag with hysteresis: True below ``low``, False above ``high``, else held."""
    s = np.asarray(speed_mps, dtype=np.float64)
    state = pd.Series(np.where(s < low, 1.0, np.where(s > high, 0.0, np.nan)))
    first = 1.0 if len(s) and s[0] < (low + high) / 2 else 0.0
    return state.ffill().fillna(first).to_numpy() > 0.5


#: A trailing window's quadratic is fitted only when its times span at least this share of
#: the window (s / s): over a shorter span (the first samples of a track, just after a
#: dropout) the curvature is not determined and the straight line's speed is used.
MIN_QUADRATIC_SPAN = 0.5
#: The speed at the sample is taken as at most this multiple of the straight line's speed
#: (the window's mean speed). Under a constant acceleration from rest it is at most twice the
#: window's mean speed once the window lies within the motion (t / (t - W/2) <= 2 for t >= W),
#: so the bound leaves a set-off's speed as it is; it keeps the quadratic's larger noise (its
#: slope at the window's end has 16 times the straight line's variance under white position
#: noise) from lifting a standing pedestrian's speed by more than the straight line's own.
MAX_LINE_MULTIPLE = 2.0
#: The quadratic's speed is used only where its curvature is significant at this level (an F
#: test of the quadratic term against the window's residual noise, both axes): on a noisy
#: track of a standing pedestrian the quadratic's slope is mostly noise, and the straight
#: line's speed is kept, so tracker noise that the straight line tolerates cannot make a
#: standing pedestrian read as moving. A conventional 1 %, not fitted to any data.
CURVATURE_LEVEL = 0.01


def speed_now(
    t_s: FloatArray, x_m: FloatArray, y_m: FloatArray, line_speed_mps: FloatArray,
    params: VelocityParams = VelocityParams(),
) -> FloatArray:
    """Speed (m/s) at each sample's own time, causally: the slope at t_i of the least-squares
    quadratic of position against time over sample i's trailing velocity window
    (:func:`pedcli.features.kinematics.window_starts`: the samples the straight-line velocity
    uses), at most :data:`MAX_LINE_MULTIPLE` times ``line_speed_mps`` (the straight line's
    speed over that window). Under a constant acceleration over the window it is the
    instantaneous speed, where the straight line's slope is the velocity at the window's
    mean time. ``line_speed_mps`` itself where the window holds fewer than four samples,
    spans less than :data:`MIN_QUADRATIC_SPAN` of ``window_s``, or its quadratic term is not
    significant against the window's noise (:data:`CURVATURE_LEVEL`)."""
    t = np.asarray(t_s, dtype=np.float64)
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    line = np.asarray(line_speed_mps, dtype=np.float64)
    n = len(t)
    if n == 0:
        return np.zeros(0)
    idx = np.arange(n)
    start = window_starts(t, params)
    count = idx - start + 1
    scale = params.window_s
    m = np.zeros((n, 5))  # sums of u^k, u = (t_j - t_i) / window, k = 0..4
    rx = np.zeros((n, 3))  # sums of u^k (x_j - x_i), k = 0..2
    ry = np.zeros((n, 3))
    ss = np.zeros(n)  # sums of (x_j - x_i)^2 + (y_j - y_i)^2, for the residuals
    for k in range(int(count.max())):
        use = count > k
        j = np.where(use, idx - k, idx)
        w = use.astype(np.float64)
        u = (t[j] - t) / scale
        dx = x[j] - x
        dy = y[j] - y
        ss += w * (dx * dx + dy * dy)
        pw = w.copy()
        for p in range(5):
            m[:, p] += pw
            if p < 3:
                rx[:, p] += pw * dx
                ry[:, p] += pw * dy
            pw = pw * u
    span = (t - t[start]) / scale
    a = np.stack([m[:, 0:3], m[:, 1:4], m[:, 2:5]], axis=1)
    det = np.linalg.det(a)
    ok = (count >= 4) & (span >= MIN_QUADRATIC_SPAN) & (np.abs(det) > 1e-12 * m[:, 0] ** 3)
    out = line.copy()
    if ok.any():
        ok[ok] = _curved(a[ok], rx[ok], ry[ok], ss[ok], count[ok])
    if ok.any():
        sol_x = np.linalg.solve(a[ok], rx[ok][:, :, None])[:, 1, 0]
        sol_y = np.linalg.solve(a[ok], ry[ok][:, :, None])[:, 1, 0]
        out[ok] = np.hypot(sol_x, sol_y) / scale
    return np.minimum(out, MAX_LINE_MULTIPLE * line)


def _curved(a: FloatArray, rx: FloatArray, ry: FloatArray, ss: FloatArray,
            count: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """Whether each window's quadratic term is significant (F test at
    :data:`CURVATURE_LEVEL`, both axes, the noise estimated from the quadratic's residuals):
    where it is not, the curvature is the position noise's and the straight line is kept.
    Shapes: ``a`` (n, 3, 3) normal matrices, ``rx``/``ry`` (n, 3), ``ss``/``count`` (n,)."""
    bx = np.linalg.solve(a, rx[:, :, None])[:, :, 0]
    by = np.linalg.solve(a, ry[:, :, None])[:, :, 0]
    rss = np.maximum(ss - np.einsum("ij,ij->i", bx, rx) - np.einsum("ij,ij->i", by, ry), 0.0)
    dof = 2.0 * (count - 3)
    inv22 = np.linalg.inv(a)[:, 2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        f_stat = (bx[:, 2] ** 2 + by[:, 2] ** 2) / (2.0 * inv22) / (rss / dof)
    crit = special.fdtri(2.0, dof, 1.0 - CURVATURE_LEVEL)  # stats.f.ppf, without scipy.stats
    return np.nan_to_num(f_stat, nan=0.0) > crit


def raw_labels(
    x_m: FloatArray, y_m: FloatArray, vx_mps: FloatArray, vy_mps: FloatArray,
    road_half_width_m: float, thresholds: GuardThresholds,
    speed_mps: FloatArray | None = None,
) -> CodeArray:
    """Guard codes per sample (steps 2-3 above), before the minimum duration; ``speed_mps``
    is the speed the standing / moving trigger reads (:func:`speed_now`; default |v|)."""
    speed = np.hypot(vx_mps, vy_mps) if speed_mps is None else np.asarray(speed_mps)
    still = schmitt_stationary(speed, thresholds.wait_speed_mps, thresholds.move_speed_mps)
    plain = classify(x_m, y_m, vx_mps, vy_mps, still, road_half_width_m, thresholds)
    # direction inside the deadband: the last moving state outside it (cross -> walk away)
    in_band = np.abs(np.asarray(x_m)) < thresholds.crosswalk_deadband_m
    known = (plain == CROSS) | ((~in_band) & ((plain == APPROACH) | (plain == WALKAWAY)))
    last = pd.Series(np.where(known, plain, np.nan)).ffill().to_numpy()
    hint = np.where(np.isnan(last), plain == WALKAWAY, (last == CROSS) | (last == WALKAWAY))
    out = classify(x_m, y_m, vx_mps, vy_mps, still, road_half_width_m, thresholds,
                   away_hint=hint)
    # standing far from the crosswalk keeps the previous state (wait before any other)
    far = still & (np.abs(np.asarray(x_m)) >= thresholds.wait_zone_m)
    held = pd.Series(np.where(far, np.nan, out)).ffill().fillna(WAIT).to_numpy()
    return held.astype(np.int8)


def min_duration_filter(
    t_s: FloatArray, raw: CodeArray, min_duration_s: float,
) -> tuple[CodeArray, FloatArray]:
    """Apply the minimum duration to raw codes of one track (causal).

    Returns (labels, onset_s): the label of each sample, and the time its label's run began
    in the raw codes (for the first run, the first sample's time).
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = len(raw)
    labels = np.empty(n, dtype=np.int8)
    onset = np.empty(n, dtype=np.float64)
    if n == 0:
        return labels, onset
    change = np.flatnonzero(np.diff(raw) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [n]])
    cur = int(raw[0])
    cur_onset = float(t[0])
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        code = int(raw[a])
        if code == cur:
            labels[a:b] = cur
            onset[a:b] = cur_onset
            continue
        ta = t[a]
        confirmed = np.flatnonzero(t[a:b] - ta >= min_duration_s)
        if len(confirmed) == 0:  # too short: keep the current state
            labels[a:b] = cur
            onset[a:b] = cur_onset
            continue
        c = a + int(confirmed[0])
        labels[a:c] = cur
        onset[a:c] = cur_onset
        cur, cur_onset = code, float(ta)
        labels[c:b] = cur
        onset[c:b] = cur_onset
    return labels, onset


def label_track(
    t_s: FloatArray, x_m: FloatArray, y_m: FloatArray, vx_mps: FloatArray, vy_mps: FloatArray,
    road_half_width_m: float, thresholds: GuardThresholds, params: LabelParams,
    velocity: VelocityParams = VelocityParams(),
) -> tuple[CodeArray, FloatArray]:
    """Causal action codes and run onsets (s) for one track sorted by time; ``velocity``: the
    trailing window of the velocities given (for :func:`speed_now`)."""
    vx, vy = np.asarray(vx_mps), np.asarray(vy_mps)
    speed = speed_now(np.asarray(t_s), np.asarray(x_m), np.asarray(y_m), np.hypot(vx, vy),
                      velocity)
    raw = raw_labels(np.asarray(x_m), np.asarray(y_m), vx, vy, road_half_width_m, thresholds,
                     speed_mps=speed)
    return min_duration_filter(np.asarray(t_s), raw, params.min_duration_s)

