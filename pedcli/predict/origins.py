"""Prediction origins: the tracked state and the Table II context at each origin, causally.

Origins lie on an absolute time grid (multiples of ``stride_s``) so that cutting a track
never moves them. A grid time is an origin of a pedestrian when the tracker has at least
``history_s`` of continuous track before it and its last accepted sample is at most
``max_age_s`` old. Everything in an :class:`OriginBatch` except ``truth_xy_m`` uses samples
at or before the origin; ``truth_xy_m`` (the measured position at origin + horizon,
linearly interpolated, NaN beyond the track end or across a measurement gap longer than
``max_gap_s``) is for evaluation only and never feeds a prediction.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

from pedcli.features.actions import label_track
from pedcli.features.gaps import Gaze, Vehicles, evaluated_mask, gap_features, passing_events
from pedcli.features.guards import APPROACH, CROSS, WAIT, WALKAWAY
from pedcli.features.kinematics import window_mean
from pedcli.features.params import FeatureParams
from pedcli.features.track import PedTrack, wait_starts
from pedcli.predict.tracking import Track, TrackingParams, TrackReport, state_at, track_many
from pedcli.predict.vehicles import vehicles_at_origins
from pedcli.tables import GAP_FEATURES

FEATURE_PARAMS = FeatureParams()
DEFAULT_SIDEWALK_SPEED_MPS = 1.48  # the paper's real-world sidewalk speed (section V-C)


@dataclass(frozen=True)
class OriginParams:
    """Where origins are and the horizon grid (seconds)."""

    horizon_s: float = 10.0
    dt_s: float = 0.1
    stride_s: float = 1.0
    history_s: float = 1.0
    max_age_s: float = 0.5
    max_vehicles: int = 6
    feature_window_s: float = 1.0  # ped speed and gaze ratio: mean over the previous 1 s

    @property
    def n_steps(self) -> int:
        return round(self.horizon_s / self.dt_s)


@dataclass
class OriginBatch:
    """Per-origin inputs of the predictors; every array has the origins on axis 0.

    ``state0`` (n, 4) filtered (x, y, vx, vy) at the origin (m, m/s); ``q0`` (n,) state code;
    ``wait_time_s``, ``ped_speed_mps`` (mean speed over the previous second),
    ``gaze_ratio`` (NaN without gaze), ``sidewalk_speed_mps`` (mean sidewalk speed so far),
    ``sidewalk_offset_m`` (mean distance from the kerb while walking on the sidewalk so far,
    clipped to 0..2 m; where a crossing ends),
    ``side`` (+1/-1: the side of the road the pedestrian was last on a sidewalk),
    ``walk_dir`` (+1/-1: x direction of walking away after a crossing),
    ``leave_across`` (bool: beyond the far kerb the pedestrian keeps the crossing heading
    instead of turning along the sidewalk - on the sidewalks so far they walked more across
    the road than along it, sum |vy| > sum |vx| over the approach and walk-away samples, or
    they have not been seen on a sidewalk, so no walk-away direction is known), ``half_road_m``,
    ``zone_m``; ``veh_x_m``, ``veh_vx_mps``, ``veh_y_m`` (n, V) vehicles at the origin (NaN
    padded; ``veh_y_m`` NaN also where the lateral position is unknown);
    ``key`` (n,) uint64 random-stream key of the origin; ``truth_xy_m`` (n, N, 2).
    ``gap_features`` (n, 7) Table II features (``GAP_FEATURES`` order) of the *current* gap
    - the last gap start at or before the origin, if it was evaluated (wait, or approach in
    the decision zone), computed by the features stage's own functions from the filtered
    track, and the pedestrian has not crossed since - else NaN; ``gap_elapsed_s`` (n,) time
    from that gap start to the origin (NaN without one).
    """

    session_id: np.ndarray
    pedestrian_id: np.ndarray
    origin_s: np.ndarray
    state0: np.ndarray
    q0: np.ndarray
    wait_time_s: np.ndarray
    ped_speed_mps: np.ndarray
    gaze_ratio: np.ndarray
    sidewalk_speed_mps: np.ndarray
    sidewalk_offset_m: np.ndarray
    side: np.ndarray
    walk_dir: np.ndarray
    leave_across: np.ndarray
    half_road_m: np.ndarray
    zone_m: np.ndarray
    veh_x_m: np.ndarray
    veh_vx_mps: np.ndarray
    veh_y_m: np.ndarray
    key: np.ndarray
    truth_xy_m: np.ndarray
    gap_features: np.ndarray
    gap_elapsed_s: np.ndarray

    def __len__(self) -> int:
        return len(self.origin_s)

    def take(self, idx: np.ndarray | slice) -> OriginBatch:
        return OriginBatch(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})


def concat_batches(batches: list[OriginBatch], n_steps: int, max_vehicles: int) -> OriginBatch:
    """Concatenate batches along the origins."""
    if not batches:
        return empty_batch(n_steps, max_vehicles)
    V = max(b.veh_x_m.shape[1] for b in batches)

    def pad(a: np.ndarray) -> np.ndarray:
        return np.pad(a, ((0, 0), (0, V - a.shape[1])), constant_values=np.nan)

    batches = [OriginBatch(**{**{f.name: getattr(b, f.name) for f in fields(b)},
                              "veh_x_m": pad(b.veh_x_m), "veh_vx_mps": pad(b.veh_vx_mps),
                              "veh_y_m": pad(b.veh_y_m)})
               for b in batches]
    return OriginBatch(**{f.name: np.concatenate([getattr(b, f.name) for b in batches])
                          for f in fields(OriginBatch)})


def empty_batch(n_steps: int, max_vehicles: int) -> OriginBatch:
    z = np.zeros(0)
    return OriginBatch(
        session_id=np.zeros(0, dtype=object), pedestrian_id=np.zeros(0, dtype=object),
        origin_s=z, state0=np.zeros((0, 4)), q0=np.zeros(0, dtype=np.int8), wait_time_s=z,
        ped_speed_mps=z, gaze_ratio=z, sidewalk_speed_mps=z, sidewalk_offset_m=z, side=z,
        walk_dir=z, leave_across=np.zeros(0, dtype=bool),
        half_road_m=z, zone_m=z, veh_x_m=np.zeros((0, max_vehicles)),
        veh_vx_mps=np.zeros((0, max_vehicles)), veh_y_m=np.zeros((0, max_vehicles)),
        key=np.zeros(0, dtype=np.uint64),
        truth_xy_m=np.zeros((0, n_steps, 2)),
        gap_features=np.zeros((0, len(GAP_FEATURES))), gap_elapsed_s=z)


def origin_key(seed: int, session_id: str, pedestrian_id: str, origin_s: np.ndarray) -> np.ndarray:
    """A 64-bit random-stream key per origin from (seed, session, pedestrian, origin time).

    Depends on nothing else, so an origin's sampled futures do not change with batching,
    workers, or data after the origin.
    """
    h = hashlib.sha256(f"{seed}\x1f{session_id}\x1f{pedestrian_id}".encode()).digest()
    base = np.uint64(int.from_bytes(h[:8], "little"))
    ms = np.round(np.asarray(origin_s) * 1000.0).astype(np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        return base ^ (ms * np.uint64(0x9E3779B97F4A7C15))


def truth_positions(track: Track, origin_s: np.ndarray, n_steps: int, dt_s: float,
                    max_gap_s: float) -> np.ndarray:
    """Measured position at origin + k*dt (k = 1..N), interpolated; (n, N, 2), NaN if unknown."""
    t = track.raw_t_s
    tau = origin_s[:, None] + dt_s * np.arange(1, n_steps + 1)[None, :]
    out = np.full((*tau.shape, 2), np.nan)
    if len(t) < 2:
        return out
    flat = tau.ravel()
    out[..., 0] = np.interp(flat, t, track.raw_xy_m[:, 0]).reshape(tau.shape)
    out[..., 1] = np.interp(flat, t, track.raw_xy_m[:, 1]).reshape(tau.shape)
    j = np.searchsorted(t, flat, side="left")
    inside = (j > 0) & (j < len(t))
    jj = np.clip(j, 1, len(t) - 1)
    gap = t[jj] - t[jj - 1]
    exact = (j < len(t)) & (t[np.minimum(j, len(t) - 1)] == flat)
    ok = (inside & (gap <= max_gap_s)) | exact
    out[~ok.reshape(tau.shape)] = np.nan
    return out


@dataclass(frozen=True)
class SessionInput:
    """One session's rows of the ingest tables and its SESSIONS row."""

    peds: pd.DataFrame
    vehicles: pd.DataFrame
    gaze: pd.DataFrame
    session: pd.Series


def sessions_origins(inputs: list[SessionInput], params: OriginParams,
                     tracking: TrackingParams, seed: int, context: bool = True,
                     ) -> list[tuple[OriginBatch, TrackReport]]:
    """Track every pedestrian of several sessions and build each session's origins.

    The Kalman filter runs once over all pedestrians of all ``inputs`` (vectorised across
    them, :func:`~pedcli.predict.tracking.track_many`); each origin still uses its own
    pedestrian's samples up to the origin only. ``context=False`` skips what only the
    hybrid model reads (the current gap's features and the vehicles at the origin; NaN).
    Returns one ``(batch, report)`` per input, in order.
    """
    keys: list[tuple[int, str]] = []
    raw = []
    for k, s in enumerate(inputs):
        for pid, p in s.peds.groupby("pedestrian_id", sort=True):
            keys.append((k, str(pid)))
            raw.append((p["t_s"].to_numpy(), p["x_m"].to_numpy(), p["y_m"].to_numpy()))
    tracks = track_many(raw, tracking)
    per: list[list[tuple[str, Track]]] = [[] for _ in inputs]
    for (k, pid), tr in zip(keys, tracks, strict=True):
        per[k].append((pid, tr))
    results = []
    for s, peds_tracks in zip(inputs, per, strict=True):
        sid = str(s.session["session_id"])
        half_road = float(s.session["lanes"]) * float(s.session["lane_width_m"]) / 2.0
        zone = float(s.session["decision_zone_m"])
        report = TrackReport()
        gz = Gaze.from_frame(s.gaze, FEATURE_PARAMS.gaps.gaze_min_confidence) \
            if not s.gaze.empty else Gaze(np.zeros(0), np.zeros(0), np.zeros(0))
        batches = []
        for pid, tr in peds_tracks:
            report.add(tr.report)
            if len(tr.t_s) == 0:
                continue
            ped = _Pedestrian(sid, pid, tr, s.vehicles, gz, half_road, zone)
            batches.append(_pedestrian_origins(ped, params, tracking, seed, context))
        results.append((concat_batches(batches, params.n_steps, params.max_vehicles), report))
    return results


def session_origins(peds: pd.DataFrame, vehicles: pd.DataFrame, gaze: pd.DataFrame,
                    session: pd.Series, params: OriginParams, tracking: TrackingParams,
                    seed: int) -> tuple[OriginBatch, TrackReport]:
    """Track every pedestrian of one session and build its prediction origins."""
    return sessions_origins([SessionInput(peds, vehicles, gaze, session)], params, tracking,
                            seed)[0]


@dataclass(frozen=True)
class _Pedestrian:
    """One tracked pedestrian in its session's scene (road half-width and decision zone, m)."""

    sid: str
    pid: str
    track: Track
    vehicles: pd.DataFrame
    gaze: Gaze
    half_road: float
    zone: float


@dataclass(frozen=True)
class _Labels:
    """The features stage's causal labels of a track: state code, onset flags and wait
    start time per sample."""

    q: np.ndarray
    onset: np.ndarray
    w_start: np.ndarray


def _origin_grid(tr: Track, params: OriginParams) -> tuple[np.ndarray, np.ndarray]:
    """The origins of one track on the stride grid (s) and the filtered state there (n, 4)."""
    stride = params.stride_s
    k0 = np.ceil((tr.t_s[0] + params.history_s) / stride - 1e-9)
    k1 = np.floor((tr.t_s[-1] + params.max_age_s) / stride + 1e-9)  # until the track is lost
    grid = np.arange(k0, k1 + 1) * stride if k1 >= k0 else np.zeros(0)
    grid = np.round(grid, 9)
    st, age, seg_start = state_at(tr, grid)
    ok = (age <= params.max_age_s) & (grid - seg_start >= params.history_s - 1e-9)
    return grid[ok], st[ok]


def _sidewalk_context(tr: Track, q_samples: np.ndarray, half_road: float, grid: np.ndarray,
                      st: np.ndarray) -> dict[str, np.ndarray]:
    """What the automaton reads of the pedestrian's sidewalk walking so far, per origin."""
    t = tr.t_s
    _, ys, vxs, vys = tr.state.T
    speed = np.hypot(vxs, vys)
    # mean sidewalk speed so far (approach / walkaway samples)
    sw = (q_samples == APPROACH) | (q_samples == WALKAWAY)
    c_sp = np.concatenate([[0.0], np.cumsum(np.where(sw, speed, 0.0))])
    c_n = np.concatenate([[0], np.cumsum(sw)])
    hi = np.searchsorted(t, grid, side="right")
    sw_speed = np.where(c_n[hi] > 0, c_sp[hi] / np.maximum(c_n[hi], 1), DEFAULT_SIDEWALK_SPEED_MPS)
    c_off = np.concatenate([[0.0], np.cumsum(np.where(sw, np.abs(ys) - half_road, 0.0))])
    sw_off = np.clip(np.where(c_n[hi] > 0, c_off[hi] / np.maximum(c_n[hi], 1), 0.0), 0.0, 2.0)
    # side of the road the pedestrian was last on a sidewalk (crossing goes to the other side)
    on_sidewalk = np.abs(ys) > half_road
    last_sw = np.searchsorted(t, grid, side="right") - 1
    sw_idx = np.where(on_sidewalk, np.arange(len(t)), -1)
    sw_run = np.maximum.accumulate(sw_idx) if len(sw_idx) else sw_idx
    js = sw_run[np.maximum(last_sw, 0)]
    side = np.where(js >= 0, np.sign(ys[np.maximum(js, 0)]), np.sign(st[:, 1]))
    side = np.where(side == 0, -1.0, side)
    # walk-away direction: continue the direction of the last approach along the sidewalk
    app_idx = np.where(q_samples == APPROACH, np.arange(len(t)), -1)
    app_run = np.maximum.accumulate(app_idx) if len(app_idx) else app_idx
    ja = app_run[np.maximum(last_sw, 0)]
    walk_dir = np.where(ja >= 0, np.sign(vxs[np.maximum(ja, 0)]), 1.0)
    walk_dir = np.where(walk_dir == 0, 1.0, walk_dir)
    # sidewalk heading so far: mostly across the road (towards / away from it) or along it;
    # never on a sidewalk: no walk-away direction known
    c_ax = np.concatenate([[0.0], np.cumsum(np.where(sw, np.abs(vxs), 0.0))])
    c_ay = np.concatenate([[0.0], np.cumsum(np.where(sw, np.abs(vys), 0.0))])
    sw_across = (c_ay[hi] > c_ax[hi]) | (c_n[hi] == 0)
    return {"sidewalk_speed_mps": sw_speed, "sidewalk_offset_m": sw_off, "side": side,
            "walk_dir": walk_dir, "leave_across": sw_across}


def _pedestrian_origins(ped: _Pedestrian, params: OriginParams, tracking: TrackingParams,
                        seed: int, context: bool = True) -> OriginBatch:
    tr, half_road = ped.track, ped.half_road
    grid, st = _origin_grid(tr, params)
    n = len(grid)
    # causal per-sample quantities
    t = tr.t_s
    xs, ys, vxs, vys = tr.state.T
    # the features stage's causal labels (guards g1..g4, hysteresis, minimum duration) applied
    # to the filtered states, so that predictor and features agree on the discrete state
    fp = FEATURE_PARAMS
    speed = np.hypot(vxs, vys)
    q_samples, onset = label_track(t, xs, ys, vxs, vys, half_road, fp.guards, fp.labels,
                                   fp.velocity)
    labels = _Labels(q_samples, onset, wait_starts(q_samples, onset, fp.gaps.wait_merge_s))
    j = np.maximum(np.searchsorted(t, grid, side="right") - 1, 0)
    q0 = q_samples[j].astype(np.int8)
    wait_time = np.where(q0 == WAIT, grid - labels.w_start[j], 0.0)
    ped_speed, _ = window_mean(t, speed, grid, fp.gaps.speed_window_s,
                               fp.gaps.speed_max_hold_s)
    ped_speed = np.where(np.isnan(ped_speed), np.hypot(st[:, 2], st[:, 3]), ped_speed)
    gaze_ratio = ped.gaze.ratio(grid, fp.gaps)  # NaN without (enough) gaze
    if context:
        cur_f, cur_el = _current_gaps(ped, labels, grid, q0)
        vx_m, vv, vy_m = vehicles_at_origins(ped.vehicles, grid, st[:, 0],
                                             params.max_vehicles, params.max_age_s)
    else:  # constant velocity reads neither
        cur_f = np.full((n, len(GAP_FEATURES)), np.nan)
        cur_el = np.full(n, np.nan)
        vx_m = np.full((n, params.max_vehicles), np.nan)
        vv = np.full((n, params.max_vehicles), np.nan)
        vy_m = np.full((n, params.max_vehicles), np.nan)
    truth = truth_positions(tr, grid, params.n_steps, params.dt_s, tracking.max_gap_s)
    sid, pid = ped.sid, ped.pid
    return OriginBatch(
        session_id=np.full(n, sid, dtype=object), pedestrian_id=np.full(n, pid, dtype=object),
        origin_s=grid, state0=st, q0=q0, wait_time_s=wait_time, ped_speed_mps=ped_speed,
        gaze_ratio=gaze_ratio, **_sidewalk_context(tr, q_samples, half_road, grid, st),
        half_road_m=np.full(n, half_road), zone_m=np.full(n, ped.zone), veh_x_m=vx_m,
        veh_vx_mps=vv, veh_y_m=vy_m, key=origin_key(seed, sid, pid, grid), truth_xy_m=truth,
        gap_features=cur_f, gap_elapsed_s=cur_el)


def _current_gaps(ped: _Pedestrian, labels: _Labels, grid: np.ndarray,
                  q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Features of the current gap at each origin and the time since it started (causal)."""
    n = len(grid)
    feats = np.full((n, len(GAP_FEATURES)), np.nan)
    elapsed = np.full(n, np.nan)
    if ped.vehicles.empty or n == 0:
        return feats, elapsed
    tr, label = ped.track, labels.q
    xs, ys, vxs, vys = tr.state.T
    track = PedTrack(pedestrian_id=ped.pid, t=tr.t_s, x=xs, y=ys, xf=xs, yf=ys, vx=vxs, vy=vys,
                     speed=np.hypot(vxs, vys), label=label, onset=labels.onset,
                     wait_start=labels.w_start)
    veh = Vehicles.from_frame(ped.vehicles)
    gp = FEATURE_PARAMS.gaps
    times, vids, instants = passing_events(track, veh, gp.max_stale_s)
    if len(times) == 0:
        return feats, elapsed
    g = np.searchsorted(times, grid, side="right") - 1
    has = g >= 0
    gi = np.maximum(g, 0)
    f = gap_features(track, veh, ped.gaze, instants, ped.half_road, gp, vids)
    evaluated = evaluated_mask(f["_code"], f["ped_x_m"], ped.zone)
    # no crossing between the gap start and the origin
    cross_idx = np.where(label == CROSS, np.arange(len(label)), -1)
    last_cross = np.maximum.accumulate(cross_idx) if len(cross_idx) else cross_idx
    j = np.searchsorted(tr.t_s, grid, side="right") - 1
    lc = last_cross[np.maximum(j, 0)]
    crossed_since = (lc >= 0) & (tr.t_s[np.maximum(lc, 0)] >= times[gi])
    ok = has & evaluated[gi] & ((q0 == WAIT) | (q0 == APPROACH)) & ~crossed_since
    vals = np.column_stack([f[c] for c in GAP_FEATURES]).astype(np.float64)
    feats[ok] = vals[gi[ok]]
    elapsed[ok] = grid[ok] - times[gi[ok]]
    return feats, elapsed
