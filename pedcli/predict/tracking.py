"""Causal constant-velocity Kalman tracking of one pedestrian (filterpy), robust to bad samples.

State ``(x, vx, y, vy)`` in the crosswalk frame (m, m/s); measurements ``(x, y)`` (m).
The filter runs over the raw samples in time order, one ``predict`` to each sample's time
(so irregular sampling, jitter and dropped samples are handled by the time step itself)
and one ``update`` with it. Process noise is continuous white-noise acceleration with
spectral density ``accel_psd_m2ps3`` (m²/s³) per axis::

    Q(dt) = q * [[dt³/3, dt²/2], [dt²/2, dt]]   (per axis)

and measurement noise is isotropic with sd ``meas_sd_m``.

Repairs (counted in :class:`TrackReport`, never silent):

- samples are sorted by time (``out_of_order``); samples with a repeated time stamp keep
  the first (``duplicates``); samples with a NaN coordinate are skipped (``missing``);
- a measurement whose innovation has squared Mahalanobis distance above ``gate_chi2`` is
  rejected (``rejected``); after ``max_rejects`` consecutive rejections, or a time gap
  longer than ``max_gap_s``, the filter restarts at the next sample (``restarts``).

Noise defaults were tuned on simulated data; see :func:`tune_noise` and
``benchmarks/tune_tracking.py`` (grid search minimising the 1 s-ahead constant-velocity
prediction error of the filtered state).

Two implementations of the same filter:

- :func:`track_pedestrian`: filterpy's ``KalmanFilter``, one sample at a time (the
  reference; ``TrackingParams(implementation="filterpy")``, ``--tracker filterpy``);
- :func:`track_closed_form`: the same equations in closed form (the default,
  ``implementation="closed-form"``). F, Q, H, R and the initial P are block-diagonal per
  axis with identical blocks, so both axes share one 2x2 covariance ``(p00, p01, p11)``:
  predict ``p00 += dt (2 p01 + dt p11) + q dt^3/3``, ``p01 += dt p11 + q dt^2/2``,
  ``p11 += q dt``; with ``S = p00 + r`` the gain is ``(p00, p01) / S`` and filterpy's
  Joseph-form update reduces to ``p00 r/S, p01 r/S, p11 - p01^2/S``. Plain float
  arithmetic: 0.9 us per sample against filterpy's 34 us (a NumPy version vectorised across
  pedestrians took 3.5 us: its cost is per time step, whatever the number of pedestrians).
  Tests check it against filterpy to 1e-9 m on tracks with jitter, drops, outliers and
  restarts (tests/predict/test_tracking.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter

# Tuned by benchmarks/tune_tracking.py : the 1 s-ahead CV error.
DEFAULT_ACCEL_PSD_M2PS3 = 0.3
DEFAULT_MEAS_SD_M = 0.03


@dataclass(frozen=True)
class TrackingParams:
    """Kalman filter and repair parameters (units in the names)."""

    accel_psd_m2ps3: float = DEFAULT_ACCEL_PSD_M2PS3
    meas_sd_m: float = DEFAULT_MEAS_SD_M
    init_speed_sd_mps: float = 1.5
    gate_chi2: float = 25.0  # 2-dof chi-square; 25 is far beyond 99.9 %
    max_rejects: int = 5
    max_gap_s: float = 1.0
    implementation: str = "closed-form"  # or "filterpy" (the reference, ~35x slower)


@dataclass
class TrackReport:
    """Counts of what the tracker repaired or rejected."""

    samples: int = 0
    out_of_order: int = 0
    duplicates: int = 0
    missing: int = 0
    rejected: int = 0
    restarts: int = 0

    def add(self, other: TrackReport) -> None:
        for k in vars(self):
            setattr(self, k, getattr(self, k) + getattr(other, k))


@dataclass
class Track:
    """Filtered states at the accepted sample times of one pedestrian.

    ``t_s`` (n,), ``state`` (n, 4) as ``(x, y, vx, vy)``, ``segment`` (n,) the index of the
    continuous tracking segment (a restart begins a new one), ``segment_start_s`` (n,) the
    time the sample's segment began; ``raw_t_s``, ``raw_xy_m`` the cleaned measurements
    (sorted, de-duplicated, finite) for ground truth.
    """

    t_s: np.ndarray
    state: np.ndarray
    segment: np.ndarray
    segment_start_s: np.ndarray
    raw_t_s: np.ndarray
    raw_xy_m: np.ndarray
    report: TrackReport = field(default_factory=TrackReport)


def clean_samples(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                  report: TrackReport) -> tuple[np.ndarray, np.ndarray]:
    """Sort by time, drop repeated times and NaN positions; returns ``(t (n,), xy (n, 2))``."""
    t = np.asarray(t, dtype=np.float64)
    xy = np.column_stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
    report.samples += len(t)
    if len(t) > 1:
        report.out_of_order += int(np.sum(np.diff(t) < 0))
    order = np.argsort(t, kind="stable")
    t, xy = t[order], xy[order]
    finite = np.isfinite(t) & np.isfinite(xy).all(axis=1)
    report.missing += int(np.sum(~finite))
    t, xy = t[finite], xy[finite]
    if len(t) > 1:
        keep = np.concatenate([[True], np.diff(t) > 1e-9])
        report.duplicates += int(np.sum(~keep))
        t, xy = t[keep], xy[keep]
    return t, xy


def _make_filter(z: np.ndarray, p: TrackingParams) -> KalmanFilter:
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([z[0], 0.0, z[1], 0.0])
    kf.H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    kf.R = np.eye(2) * p.meas_sd_m ** 2
    kf.P = np.diag([p.meas_sd_m ** 2, p.init_speed_sd_mps ** 2,
                    p.meas_sd_m ** 2, p.init_speed_sd_mps ** 2])
    kf.inv = _inv2  # the innovation covariance is 2x2: closed-form inverse
    return kf


def _inv2(S: np.ndarray) -> np.ndarray:
    """Inverse of a 2x2 matrix."""
    a, b, c, d = S[0, 0], S[0, 1], S[1, 0], S[1, 1]
    return np.array([[d, -b], [-c, a]]) / (a * d - b * c)


def transition(dt: float) -> np.ndarray:
    """Constant-velocity transition matrix for state (x, vx, y, vy) over ``dt`` seconds."""
    F = np.eye(4)
    F[0, 1] = F[2, 3] = dt
    return F


def track_pedestrian(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                     params: TrackingParams | None = None) -> Track:
    """Run the causal CV Kalman filter over one pedestrian's raw samples.

    The state at sample ``i`` uses samples ``0..i`` only.
    """
    p = params or TrackingParams()
    report = TrackReport()
    ts, xy = clean_samples(t, x, y, report)
    n = len(ts)
    out = np.full((n, 4), np.nan)
    seg = np.zeros(n, dtype=np.int64)
    seg_start = np.zeros(n)
    kept = np.zeros(n, dtype=bool)
    kf: KalmanFilter | None = None
    t_last = -np.inf
    n_seg = -1
    rejects = 0
    start = 0.0
    r2 = p.meas_sd_m ** 2
    q = p.accel_psd_m2ps3
    F = np.eye(4)
    Q = np.zeros((4, 4))
    for i in range(n):
        z = xy[i]
        if kf is None or ts[i] - t_last > p.max_gap_s or rejects >= p.max_rejects:
            if kf is not None:
                report.restarts += 1
            kf = _make_filter(z, p)
            n_seg += 1
            start = ts[i]
            rejects = 0
        else:
            dt = float(ts[i] - t_last)
            F[0, 1] = F[2, 3] = dt
            q3, q2, q1 = q * dt ** 3 / 3.0, q * dt ** 2 / 2.0, q * dt
            Q[0, 0] = Q[2, 2] = q3
            Q[0, 1] = Q[1, 0] = Q[2, 3] = Q[3, 2] = q2
            Q[1, 1] = Q[3, 3] = q1
            kf.predict(F=F, Q=Q)
            # innovation gate (2x2 in closed form)
            P = kf.P
            a, b, d = P[0, 0] + r2, P[0, 2], P[2, 2] + r2
            ex, ey = z[0] - kf.x[0], z[1] - kf.x[2]
            d2 = (d * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / (a * d - b * b)
            if d2 > p.gate_chi2:
                report.rejected += 1
                rejects += 1
                # the prediction stands in for the state at this time; not a kept sample
                t_last = ts[i]
                continue
            rejects = 0
            kf.update(z)
        t_last = ts[i]
        out[i] = kf.x[[0, 2, 1, 3]]
        seg[i] = n_seg
        seg_start[i] = start
        kept[i] = True
    return Track(t_s=ts[kept], state=out[kept], segment=seg[kept],
                 segment_start_s=seg_start[kept], raw_t_s=ts, raw_xy_m=xy, report=report)


IMPLEMENTATIONS = ("closed-form", "filterpy")


def track_many(tracks: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
               params: TrackingParams | None = None) -> list[Track]:
    """Track each ``(t, x, y)`` with the implementation named in ``params``; same order."""
    p = params or TrackingParams()
    if p.implementation == "filterpy":
        return [track_pedestrian(t, x, y, p) for t, x, y in tracks]
    if p.implementation != "closed-form":
        raise ValueError(f"unknown tracking implementation {p.implementation!r}; "
                         f"expected one of {', '.join(IMPLEMENTATIONS)}")
    return [track_closed_form(t, x, y, p) for t, x, y in tracks]


def track_closed_form(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                      params: TrackingParams | None = None) -> Track:
    """:func:`track_pedestrian` with the filter equations in closed form (same result)."""
    p = params or TrackingParams()
    report = TrackReport()
    ts, xy = clean_samples(t, x, y, report)
    r2 = p.meas_sd_m ** 2
    s2 = p.init_speed_sd_mps ** 2
    q, gate, max_gap, max_rejects = p.accel_psd_m2ps3, p.gate_chi2, p.max_gap_s, p.max_rejects
    xs = vxs = ys = vys = p00 = p01 = p11 = 0.0
    alive = False
    t_last = -math.inf
    rejects = 0
    n_seg = -1
    start = 0.0
    rows: list[tuple[int, float, float, float, float, int, float]] = []
    for i, (ti, zx, zy) in enumerate(zip(ts.tolist(), xy[:, 0].tolist(), xy[:, 1].tolist(),
                                         strict=True)):
        dt = ti - t_last
        if not alive or dt > max_gap or rejects >= max_rejects:
            if alive:
                report.restarts += 1
            xs, ys, vxs, vys = zx, zy, 0.0, 0.0
            p00, p01, p11 = r2, 0.0, s2
            n_seg += 1
            start = ti
            rejects = 0
            alive = True
            t_last = ti
            rows.append((i, xs, ys, vxs, vys, n_seg, start))
            continue
        # predict to the sample's time
        xp = xs + vxs * dt
        yp = ys + vys * dt
        a00 = p00 + dt * (2.0 * p01 + dt * p11) + q * dt ** 3 / 3.0
        a01 = p01 + dt * p11 + q * dt ** 2 / 2.0
        a11 = p11 + q * dt
        S = a00 + r2
        ex = zx - xp
        ey = zy - yp
        t_last = ti
        if (ex * ex + ey * ey) / S > gate:  # innovation gate: the prediction stands
            report.rejected += 1
            rejects += 1
            xs, ys, p00, p01, p11 = xp, yp, a00, a01, a11
            continue
        rejects = 0
        k0 = a00 / S
        k1 = a01 / S
        xs = xp + k0 * ex
        ys = yp + k0 * ey
        vxs = vxs + k1 * ex
        vys = vys + k1 * ey
        p00, p01, p11 = a00 * r2 / S, a01 * r2 / S, a11 - a01 * k1
        rows.append((i, xs, ys, vxs, vys, n_seg, start))
    if rows:
        arr = np.array(rows, dtype=np.float64)
        idx = arr[:, 0].astype(np.int64)
        state = arr[:, 1:5].copy()
        seg = arr[:, 5].astype(np.int64)
        seg_start = arr[:, 6].copy()
    else:
        idx = np.zeros(0, dtype=np.int64)
        state, seg, seg_start = np.zeros((0, 4)), np.zeros(0, dtype=np.int64), np.zeros(0)
    return Track(t_s=ts[idx], state=state, segment=seg, segment_start_s=seg_start,
                 raw_t_s=ts, raw_xy_m=xy, report=report)


def state_at(track: Track, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filter state at each time from the last accepted sample at or before it.

    Returns ``(state (m, 4) as (x, y, vx, vy) predicted forward at constant velocity to the
    time, age_s (m,) time since that sample, segment_start_s (m,))``; rows before the first
    sample are NaN with infinite age.
    """
    times = np.asarray(times_s, dtype=np.float64)
    idx = np.searchsorted(track.t_s, times, side="right") - 1
    ok = idx >= 0
    j = np.where(ok, idx, 0)
    st = track.state[j].copy() if len(track.t_s) else np.full((len(times), 4), np.nan)
    age = np.where(ok, times - (track.t_s[j] if len(track.t_s) else 0.0), np.inf)
    st[:, 0] += st[:, 2] * np.where(ok, age, 0.0)
    st[:, 1] += st[:, 3] * np.where(ok, age, 0.0)
    st[~ok] = np.nan
    start = np.where(ok, track.segment_start_s[j] if len(track.t_s) else np.nan, np.nan)
    return st, age, start


def cv_error_1s(tracks: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
                params: TrackingParams, lead_s: float = 1.0) -> float:
    """Mean displacement (m) of a ``lead_s``-ahead CV extrapolation of the filtered state.

    The criterion :func:`tune_noise` minimises: for every accepted sample, the filtered
    position plus ``lead_s`` times the filtered velocity against the measured position
    ``lead_s`` later (interpolated), over the given ``(t, x, y)`` tracks.
    """
    errs = []
    for t, x, y in tracks:
        tr = track_pedestrian(t, x, y, params)
        if len(tr.t_s) < 2:
            continue
        target = tr.t_s + lead_s
        ok = target <= tr.raw_t_s[-1]
        tx = np.interp(target[ok], tr.raw_t_s, tr.raw_xy_m[:, 0])
        ty = np.interp(target[ok], tr.raw_t_s, tr.raw_xy_m[:, 1])
        st = tr.state[ok]
        px = st[:, 0] + lead_s * st[:, 2]
        py = st[:, 1] + lead_s * st[:, 3]
        errs.append(np.hypot(px - tx, py - ty))
    if not errs:
        return float("nan")
    return float(np.mean(np.concatenate(errs)))


def tune_noise(tracks: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
               accel_psd_grid: tuple[float, ...] = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0),
               meas_sd_grid: tuple[float, ...] = (0.01, 0.02, 0.05, 0.1, 0.2),
               lead_s: float = 1.0) -> tuple[TrackingParams, dict[tuple[float, float], float]]:
    """Grid-search process and measurement noise minimising :func:`cv_error_1s`.

    Returns the best parameters and the criterion (m) at every grid point.
    """
    scores: dict[tuple[float, float], float] = {}
    for q in accel_psd_grid:
        for r in meas_sd_grid:
            scores[(q, r)] = cv_error_1s(
                tracks, TrackingParams(accel_psd_m2ps3=q, meas_sd_m=r), lead_s)
    best = min(scores, key=lambda k: (np.inf if np.isnan(scores[k]) else scores[k]))
    return TrackingParams(accel_psd_m2ps3=best[0], meas_sd_m=best[1]), scores
