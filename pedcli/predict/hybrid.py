"""The hybrid automaton's prediction step (Algorithm 1, PREDICT), vectorised.

All origins of a batch and all their futures (sample 0: the most likely future; samples
1..K: sampled futures) advance together as flat arrays of size n_origins * (K + 1), one
time step ``dt`` at a time for ``N`` steps. Continuous dynamics: constant velocity within
each discrete state. Per step, in this order:

1. **move**: ``(x, y) += (vx, vy) * dt``; vehicles move at their origin velocity.
2. **approach -> wait, or -> cross through an instantaneous wait** (kerb reached): an
   approaching pedestrian whose x crosses the crosswalk line (x = 0), or who reaches the road
   edge (``|y| <= half_road`` while moving towards the road), stops there (reset: velocity
   zero) *if a vehicle is in conflict* (:func:`vehicle_in_conflict`): a vehicle, propagated
   at its origin velocity in either direction along x, that has not yet passed the
   pedestrian's x, would be at the pedestrian's crossing line while the pedestrian, walking
   straight across, is in its path (the vehicle's lateral band, from its measured y and
   footprint), before the pedestrian can be clear of the road (:func:`clearance_time_s`:
   mean ``t_cross`` + road width / mean ``v_start``), and cannot stop before it any more
   (its stopping distance ``v * 0.75 s + v^2 / (2 * 3 m/s^2)``: an expecting driver's
   reaction time, Table I's defensive braking; ``HybridParams`` says how they were
   chosen). With no vehicle in conflict the pedestrian walks on: the paper's instantaneous
   wait, straight across the road at the own speed (``vx = 0``, ``vy = direction * speed``,
   at least ``min_v_start_mps``). ``kerb_conflict=False`` restores the unconditional stop; an
   accepted gap whose delay is over crosses from the wait at ``v_start`` (step 5).
3. **cross -> walkaway** (far kerb reached): a crossing pedestrian whose y passes the far
   road edge plus the pedestrian's observed sidewalk offset
   (``direction * y >= half_road + sidewalk_offset``). Reset: velocity along the sidewalk,
   ``vx = walk_dir * sidewalk_speed``, ``vy = 0``, where ``walk_dir`` is ``sign(x)`` when the
   pedestrian is more than 0.5 m from the crosswalk line and otherwise continues the
   direction of the pedestrian's last observed approach; ``sidewalk_speed`` is the mean
   sidewalk speed observed so far in the track (1.48 m/s before any is observed). No reset
   (the crossing velocity is kept) for a pedestrian who came across the sidewalk rather than
   along it, or was never seen on a sidewalk (``leave_across`` of the origin, with
   ``keep_heading``): there is no along-sidewalk leg that the walk-away would mirror.
4. **gap start**: a vehicle passes the predicted pedestrian's x between the previous step
   and this one. If the pedestrian is then in the decision zone (``|x| < zone``) and in wait
   (or approach), with no gap accepted yet, the Table II features are computed from the
   predicted states (:func:`gap_features`) and the gap model gives P(accept). Most likely
   future: accepted by the model's own rule (``model.accepts``: P at least the Platt
   probability of the SVM's decision threshold, the rule Table III scores). Sampled futures:
   accepted with probability P (a Bernoulli draw). On acceptance the crossing is scheduled
   ``t_cross`` later; later gap starts are not evaluated (the decision holds). The gap
   current at the origin (started before it, evaluated - the pedestrian was waiting, or
   approaching in the zone - and not crossed since) is evaluated at step 0 with its Table II
   features computed by the features stage's functions from the track up to its start. Not
   having crossed ``elapsed`` seconds after it is evidence against acceptance, so P(accept)
   becomes the posterior :func:`current_gap_posterior`; if accepted, the crossing is
   scheduled after the remaining delay ``max(loc - elapsed, 0) + Exp(rate)`` (memoryless).

5. **wait -> cross**: when the scheduled time is reached while waiting (an approaching
   pedestrian who accepted a gap crosses as soon as it reaches the kerb: an instantaneous
   wait). Reset: ``vx = 0``, ``vy = direction * v_start`` towards the far side
   (``direction = -side``).

Batched classifier calls: a rejected gap changes nothing in a future, and the futures of an
origin differ only after their first accepted gap. So one future per origin is first run
with all gaps rejected, recording each evaluated gap start and its features (pass 1); the
gap model is called once for all of them; each future's decisions are drawn and its first
accepted gap found; and only the futures that accept a gap are run again with that
acceptance (pass 2, no classifier calls). This gives exactly the futures of a step-by-step
run.

``t_cross = loc + Exp(rate)`` and ``v_start ~ N(mean, sd)`` (truncated at
``min_v_start_mps``) come from the gap-model bundle; the most likely future uses their
means. Random draws come from a counter-based hash of the origin key, the sample and the
draw index, so a future does not depend on the batch it is computed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.special import ndtri

from pedcli.errors import ModelError
from pedcli.predict.origins import OriginBatch
from pedcli.predict.states import APPROACH, CROSS, WAIT, WALKAWAY
from pedcli.tables import GAP_FEATURES

DEFAULT_V_START_MPS = 1.68  # the study's mean crossing speed (shared/data README)


class GapModel(Protocol):
    """What the predictor needs from a gap-model bundle."""

    feature_names: list[str]
    t_cross_rate_per_s: float | None
    t_cross_loc_s: float | None
    v_start_mean_mps: float | None
    v_start_sd_mps: float | None

    def predict_accept_proba(self, X: np.ndarray) -> np.ndarray: ...

    def accepts(self, proba: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class HybridParams:
    """Parameters of the automaton beyond the gap model (units in the names)."""

    dt_s: float = 0.1
    n_steps: int = 100
    n_samples: int = 5
    min_v_start_mps: float = 0.3
    default_v_start_mps: float = DEFAULT_V_START_MPS
    walk_dir_min_offset_m: float = 0.5
    # kerb arrival (step 2): stop only for a vehicle in conflict; a vehicle that can still
    # stop before the crossing line yields: stopping distance v * reaction + v^2 / (2 decel)
    # with the perception-reaction time of a driver expecting the event (0.75 s, Green 2000;
    # an AV reacts faster) and the paper's gentlest braking (Table I, defensive: 3 m/s^2).
    # Chosen among the standard reaction times 0.75 / 1 / 1.5 / 2 / 2.5 s (AASHTO's design
    # value) on DUT clips 01-05, reported on the held-out clips 06-10 (docs/dut.md); the
    # simulated study does not tell them apart (ADE at 10 s within 0.01 m). None/None: every
    # vehicle that arrives before the pedestrian is clear of the road is in conflict.
    kerb_conflict: bool = True
    yield_reaction_s: float | None = 0.75
    yield_decel_mps2: float | None = 3.0
    # far kerb (step 3): a pedestrian who walked across the sidewalk keeps the heading
    keep_heading: bool = True
    # a pedestrian in wait at the origin keeps the filter's velocity until a transition (the
    # label's hysteresis calls a pedestrian slower than 0.5 m/s "waiting"; the filter knows
    # better whether it stands). True: the paper's zero velocity. DUT clips 01-05, ADE
    # hybrid/CV at 5 s 0.9996 -> 0.9961 (docs/dut.md).
    wait_zero_velocity: bool = False
    # conflict at the kerb: the vehicle's footprint (AASHTO's passenger-car design vehicle P,
    # 2.1 x 5.8 m) and the pedestrian's body ellipse (HCM: 0.5 x 0.6 m, radius 0.3 m)
    vehicle_width_m: float = 2.1
    vehicle_length_m: float = 5.8
    ped_body_radius_m: float = 0.3


def clearance_time_s(model: GapModel, half_road_m: np.ndarray,
                     params: HybridParams) -> np.ndarray:
    """Time (s) a pedestrian at the kerb needs to be clear of the road, per future.

    The most likely crossing: mean delay ``t_cross`` (``loc + 1/rate`` of the bundle, 0
    without a fit) plus the road width ``2 * half_road_m`` at the mean start speed
    ``v_start`` (the bundle's, else ``default_v_start_mps``). A vehicle that needs longer
    than this to reach the pedestrian's crossing line is not in conflict.
    """
    rate = model.t_cross_rate_per_s
    loc = model.t_cross_loc_s or 0.0
    t_cross = loc + (1.0 / rate if rate is not None and rate > 0 else 0.0)
    v = model.v_start_mean_mps or params.default_v_start_mps
    return t_cross + 2.0 * np.asarray(half_road_m, dtype=np.float64) / max(v, 1e-6)


@dataclass(frozen=True)
class KerbArrival:
    """Pedestrians arriving at the kerb, (m,) each: where, and how they would cross.

    ``x_m``, ``y_m`` position; ``speed_mps`` the speed they would cross at; ``direction``
    (+1/-1) the sign of their y velocity across the road; ``clear_s`` the time they need to
    be clear of the road (:func:`clearance_time_s`).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    speed_mps: np.ndarray
    direction: np.ndarray
    clear_s: np.ndarray


def vehicle_in_conflict(ped: KerbArrival, veh_x_m: np.ndarray, veh_vx_mps: np.ndarray,
                        veh_y_m: np.ndarray, params: HybridParams) -> np.ndarray:
    """Whether a vehicle would meet the crossing pedestrian, (m,) bool.

    ``veh_x_m``, ``veh_vx_mps``, ``veh_y_m`` (m, V) vehicles at that instant (x NaN: no
    vehicle; y NaN: lateral position unknown), travelling in either direction along x (the
    sign of ``veh_vx``). Standing vehicles (vx = 0) and vehicles that have passed the
    pedestrian's x in their direction of travel are never in conflict. For the others:

    - *when the vehicle is at the crossing line*: from its front reaching the pedestrian's x
      until its rear has passed it, ``(ahead -/+ vehicle_length_m / 2 -/+ body) / |vx|``;
    - *when the pedestrian is in the vehicle's path*: walking straight across at
      ``speed_mps``, the time it enters and leaves the band ``|y - y_veh| <= vehicle_width_m
      / 2 + body`` (``body`` = ``ped_body_radius_m``); a vehicle with unknown y occupies the
      whole road: from now until ``clear_s``;
    - in conflict when the two intervals overlap, the vehicle arrives before ``clear_s``,
      and it cannot stop before the crossing line any more (with ``yield_reaction_s`` and
      ``yield_decel_mps2`` set: a vehicle farther away than its stopping distance
      ``v * t_r + v^2 / (2 a)`` yields).
    """
    spd = np.abs(veh_vx_mps)
    ahead = (ped.x_m[:, None] - veh_x_m) * np.where(veh_vx_mps < 0, -1.0, 1.0)
    body = params.ped_body_radius_m
    moving = (ahead > 0) & (spd > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_front = np.where(moving, (ahead - params.vehicle_length_m / 2 - body) / spd, np.inf)
        t_rear = np.where(moving, (ahead + params.vehicle_length_m / 2 + body) / spd, np.inf)
        lateral = (veh_y_m - ped.y_m[:, None]) * ped.direction[:, None]
        half_w = params.vehicle_width_m / 2 + body
        v = np.maximum(ped.speed_mps, 1e-6)[:, None]
        t_in = np.where(np.isfinite(lateral), np.maximum(lateral - half_w, 0.0) / v, 0.0)
        t_out = np.where(np.isfinite(lateral), (lateral + half_w) / v, ped.clear_s[:, None])
    conflict = ((ahead / np.where(spd > 0, spd, np.nan) < ped.clear_s[:, None])
                & (t_front < t_out) & (t_rear > t_in) & (t_out > 0))
    if params.yield_reaction_s is not None and params.yield_decel_mps2 is not None:
        stop = spd * params.yield_reaction_s + spd ** 2 / (2.0 * params.yield_decel_mps2)
        conflict &= ~(ahead > stop)
    return np.asarray(conflict.any(axis=1))


@dataclass
class HybridResult:
    """Predicted futures: ``xy_m`` (n, K+1, N, 2), ``state`` (n, K+1, N) codes."""

    xy_m: np.ndarray
    state: np.ndarray
    n_gap_evaluations: int = 0
    n_accepted: int = 0


_C1 = np.uint64(0xD1B54A32D192ED03)
_C2 = np.uint64(0xABC98388FB8FAC03)


def hash_uniform(key: np.ndarray, sample: np.ndarray, draw: int) -> np.ndarray:
    """Uniform (0, 1) numbers from (key, sample, draw) by a splitmix64 hash, elementwise."""
    with np.errstate(over="ignore"):
        z = (key.astype(np.uint64) + sample.astype(np.uint64) * _C1
             + np.uint64(draw) * _C2)
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return ((z >> np.uint64(11)).astype(np.float64) + 0.5) / float(2 ** 53)


def crossing_draws(model: GapModel, key: np.ndarray, sample: np.ndarray,
                   params: HybridParams) -> tuple[np.ndarray, np.ndarray]:
    """``t_cross`` (s) and ``v_start`` (m/s) per future: means for sample 0, draws otherwise."""
    rate = model.t_cross_rate_per_s
    loc = model.t_cross_loc_s or 0.0
    mean_v = model.v_start_mean_mps or params.default_v_start_mps
    sd_v = model.v_start_sd_mps or 0.0
    u1 = hash_uniform(key, sample, 0)
    u2 = hash_uniform(key, sample, 1)
    drawn = sample > 0
    if rate is None or rate <= 0:
        t_cross = np.full(len(key), loc)
    else:
        t_cross = np.where(drawn, loc - np.log1p(-u1) / rate, loc + 1.0 / rate)
    v_start = np.where(drawn, mean_v + sd_v * ndtri(u2), mean_v)
    return t_cross, np.maximum(v_start, params.min_v_start_mps)


def current_gap_posterior(p: np.ndarray, elapsed_s: np.ndarray, model: GapModel) -> np.ndarray:
    """P(accepted | not crossing ``elapsed_s`` after the gap start), by Bayes' rule.

    With survival S(e) = P(t_cross > e) of the shifted exponential (1 before the shift):
    ``p S / (p S + 1 - p)``.
    """
    rate = model.t_cross_rate_per_s
    loc = model.t_cross_loc_s or 0.0
    if rate is None or rate <= 0:
        surv = np.where(elapsed_s < loc, 1.0, 0.0)
    else:
        surv = np.exp(-rate * np.maximum(elapsed_s - loc, 0.0))
    num = p * surv
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(num + (1 - p) > 0, num / (num + (1 - p)), 0.0)


@dataclass(frozen=True)
class PedestrianAtGap:
    """Predicted pedestrians at gap starts, (m,) each: position ``x_m``, ``y_m``; the wait so
    far ``wait_time_s`` (0 when not waiting); ``gaze_ratio``; ``speed_mps`` (mean over the
    last second); ``half_road_m`` of their road."""

    x_m: np.ndarray
    y_m: np.ndarray
    wait_time_s: np.ndarray
    gaze_ratio: np.ndarray
    speed_mps: np.ndarray
    half_road_m: np.ndarray


def gap_features(names: list[str], ped: PedestrianAtGap, veh_x: np.ndarray,
                 veh_vx: np.ndarray) -> np.ndarray:
    """Table II features at a gap start from predicted states, shape (m, len(names)).

    ``veh_x, veh_vx`` (m, V) predicted vehicles. The next approaching vehicle is the nearest
    one that has not yet passed the pedestrian (in its direction of travel):
    ``av_distance_m`` its longitudinal distance, ``av_speed_mps`` its speed (both NaN when
    none is known). ``curb_distance_m`` = ``|y| - half_road`` (positive on the sidewalk),
    ``cw_distance_m`` = ``|x|``.
    """
    x = ped.x_m
    direction = np.where(veh_vx < 0, -1.0, 1.0)
    ahead = (x[:, None] - veh_x) * direction
    ahead = np.where(np.isfinite(ahead) & (ahead > 0), ahead, np.inf)
    j = np.argmin(ahead, axis=1)
    d = ahead[np.arange(len(x)), j]
    has = np.isfinite(d)
    av_dist = np.where(has, d, np.nan)
    av_speed = np.where(has, np.abs(veh_vx[np.arange(len(x)), j]), np.nan)
    cols: dict[str, np.ndarray] = {
        "av_distance_m": av_dist,
        "av_speed_mps": av_speed,
        "wait_time_s": ped.wait_time_s,
        "gaze_ratio": ped.gaze_ratio,
        "curb_distance_m": np.abs(ped.y_m) - ped.half_road_m,
        "cw_distance_m": np.abs(x),
        "ped_speed_mps": ped.speed_mps,
    }
    unknown = [n for n in names if n not in cols]
    if unknown:
        raise ModelError(f"gap model uses feature(s) the predictor cannot compute from "
                         f"predicted states: {', '.join(unknown)}")
    return np.column_stack([cols[n] for n in names]) if len(x) else np.zeros((0, len(names)))


@dataclass
class _Futures:
    """Flat per-future inputs of the simulation loop (size M) and per-origin vehicles."""

    q: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    origin: np.ndarray  # origin index of each future
    half: np.ndarray
    far_y: np.ndarray  # |y| where a crossing ends (far kerb + sidewalk offset)
    zone: np.ndarray
    direction: np.ndarray
    walk_dir: np.ndarray
    keep_heading: np.ndarray  # beyond the far kerb: keep the crossing velocity
    sidewalk_speed: np.ndarray
    wait_from: np.ndarray
    t_cross: np.ndarray
    v_start: np.ndarray
    gaze: np.ndarray
    ped_speed0: np.ndarray
    t_cross_now: np.ndarray  # delay after the origin when the current gap is accepted
    clear_s: np.ndarray  # time to be clear of the road from the kerb (clearance_time_s)


@dataclass
class _Events:
    """Evaluated gap starts of pass 1: future index, step, features (rows)."""

    future: list[np.ndarray]
    step: list[np.ndarray]
    features: list[np.ndarray]


@dataclass
class _Run:
    """The mutable state of the M futures during a pass, and the recorded trajectories.

    ``sp`` each future's current speed (m/s); ``scheduled`` the time (s after the origin) a
    waiting future starts crossing (inf: none); ``n_pending`` how many are scheduled;
    ``out_x``, ``out_y``, ``out_q`` (N, M) the state after each step.
    """

    q: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    sp: np.ndarray
    wait_from: np.ndarray
    scheduled: np.ndarray
    out_x: np.ndarray
    out_y: np.ndarray
    out_q: np.ndarray
    n_pending: int = 0

    @classmethod
    def start(cls, f: _Futures, n_steps: int) -> _Run:
        M = len(f.q)
        return cls(q=f.q.copy(), x=f.x.copy(), y=f.y.copy(), vx=f.vx.copy(), vy=f.vy.copy(),
                   sp=np.hypot(f.vx, f.vy), wait_from=f.wait_from.copy(),
                   scheduled=np.full(M, np.inf), out_x=np.empty((n_steps, M)),
                   out_y=np.empty((n_steps, M)), out_q=np.empty((n_steps, M), dtype=np.int8))

    def trajectories(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x (N, M), y (N, M), state codes (N, M)."""
        return self.out_x, self.out_y, self.out_q


class _Pass(Protocol):
    """What distinguishes the two passes: step 4 (gap starts) and the end of a step."""

    def gap_step(self, s: _Run, k: int, x_prev: np.ndarray) -> None: ...

    def end_step(self, s: _Run, k: int) -> None: ...


def _arrive_at_kerb(s: _Run, f: _Futures, batch: OriginBatch, params: HybridParams,
                    tau: float, x_prev: np.ndarray) -> None:
    """Step 2: approach -> wait at the crosswalk line or the kerb (or on across the road)."""
    at_line = (s.q == APPROACH) & (x_prev * s.x <= 0.0) & (s.vx != 0.0)
    arrive = at_line | ((s.q == APPROACH) & (np.abs(s.y) <= f.half) & (s.y * s.vy < 0.0))
    if not arrive.any():
        return
    s.x[at_line] = 0.0
    ai = np.flatnonzero(arrive)
    if params.kerb_conflict:
        # no vehicle in conflict: walk on across the road at the own speed (an instantaneous
        # wait); otherwise stop and wait for a gap. A crossing that is due (accepted gap,
        # delay over) starts from the wait in step 5 (v_start).
        veh_vx = np.nan_to_num(batch.veh_vx_mps, nan=0.0)
        oi = f.origin[ai]
        v_on = np.maximum(np.hypot(s.vx[ai], s.vy[ai]), params.min_v_start_mps)
        ped = KerbArrival(s.x[ai], s.y[ai], v_on, f.direction[ai], f.clear_s[ai])
        free = ~vehicle_in_conflict(ped, batch.veh_x_m[oi] + veh_vx[oi] * tau, veh_vx[oi],
                                    batch.veh_y_m[oi], params)
        free &= ~(s.scheduled[ai] <= tau + 1e-9)
        go_i = ai[free]
        ai = ai[~free]
        if len(go_i):
            v_on = np.maximum(np.hypot(s.vx[go_i], s.vy[go_i]), params.min_v_start_mps)
            s.vx[go_i] = 0.0
            s.vy[go_i] = f.direction[go_i] * v_on
            s.sp[go_i] = v_on
            s.q[go_i] = CROSS
            s.scheduled[go_i] = np.inf
    s.vx[ai] = 0.0
    s.vy[ai] = 0.0
    s.sp[ai] = 0.0
    s.q[ai] = WAIT
    s.wait_from[ai] = tau


def _reach_far_kerb(s: _Run, f: _Futures, params: HybridParams) -> None:
    """Step 3: cross -> walkaway at the far kerb (plus the sidewalk offset)."""
    far = (s.q == CROSS) & (f.direction * s.y >= f.far_y)
    if not far.any():
        return
    fi = np.flatnonzero(far)
    if params.keep_heading:
        # came across the sidewalk, not along it: leaves the same way (no reset)
        keep = f.keep_heading[fi]
        s.q[fi[keep]] = WALKAWAY
        fi = fi[~keep]
    xf = s.x[fi]
    wd = np.where(np.abs(xf) > params.walk_dir_min_offset_m, np.sign(xf), f.walk_dir[fi])
    s.vx[fi] = wd * f.sidewalk_speed[fi]
    s.vy[fi] = 0.0
    s.sp[fi] = np.abs(s.vx[fi])
    s.q[fi] = WALKAWAY


def _start_due_crossings(s: _Run, f: _Futures, tau: float) -> None:
    """Step 5: wait -> cross when the scheduled time is reached (an approaching
    pedestrian's wait at the kerb may be instantaneous)."""
    if not s.n_pending:
        return
    go = (s.q == WAIT) & (s.scheduled <= tau + 1e-9)
    if go.any():
        s.vx[go] = 0.0
        s.vy[go] = f.direction[go] * f.v_start[go]
        s.sp[go] = f.v_start[go]
        s.q[go] = CROSS
        s.scheduled[go] = np.inf
        s.n_pending -= int(go.sum())


def _run(s: _Run, f: _Futures, batch: OriginBatch, params: HybridParams,
         pass_: _Pass) -> None:
    """Advance the futures ``f`` over N steps (steps 1-5 of the module docstring), step 4
    and the end of each step as ``pass_`` says; the trajectories are recorded in ``s``."""
    dt = params.dt_s
    for k in range(1, params.n_steps + 1):
        tau = k * dt
        x_prev = s.x.copy()  # 1. move
        s.x += s.vx * dt
        s.y += s.vy * dt
        _arrive_at_kerb(s, f, batch, params, tau, x_prev)
        _reach_far_kerb(s, f, params)
        pass_.gap_step(s, k, x_prev)
        _start_due_crossings(s, f, tau)
        pass_.end_step(s, k)
        s.out_x[k - 1] = s.x
        s.out_y[k - 1] = s.y
        s.out_q[k - 1] = s.q


class _RejectingPass:
    """Pass 1: every gap rejected; the evaluated gap starts and their features recorded."""

    def __init__(self, f: _Futures, batch: OriginBatch, names: list[str],
                 params: HybridParams) -> None:
        self.f, self.batch, self.names, self.dt = f, batch, names, params.dt_s
        self.w = max(1, round(1.0 / params.dt_s))  # steps in the 1 s speed window
        self.sp_hist = np.empty((params.n_steps, len(f.q)))
        self.veh_vx = np.nan_to_num(batch.veh_vx_mps, nan=0.0)
        self.veh_dir = np.where(self.veh_vx < 0, -1.0, 1.0)
        # futures of each origin, for the origins with a vehicle in the zone
        self.order = np.argsort(f.origin, kind="stable")
        self.first = np.searchsorted(f.origin[self.order], np.arange(len(batch) + 1))
        self.events = _Events([], [], [])

    def gap_step(self, s: _Run, k: int, x_prev: np.ndarray) -> None:
        """Step 4: gap starts on the predicted states where they can matter: only futures in
        the decision zone evaluate gaps, so only origins with a vehicle moving through the
        zone in this step need the test."""
        f, batch, dt = self.f, self.batch, self.dt
        tau = k * dt
        veh_x0, veh_vx, zone_o = batch.veh_x_m, self.veh_vx, batch.zone_m[:, None]
        v_now = veh_x0 + veh_vx * tau
        v_prev = v_now - veh_vx * dt
        near = ((np.maximum(v_now, v_prev) >= -zone_o)
                & (np.minimum(v_now, v_prev) <= zone_o)).any(axis=1)
        no = np.flatnonzero(near)
        if not len(no):
            return
        order, first = self.order, self.first
        ei = order[np.concatenate([np.arange(first[o], first[o + 1]) for o in no])] \
            if len(no) < 64 else order[np.isin(f.origin[order], no)]
        ei = ei[(s.q[ei] <= WAIT) & (np.abs(s.x[ei]) < f.zone[ei])]
        if not len(ei):
            return
        oi = f.origin[ei]
        vxo, dirs, x0v = veh_vx[oi], self.veh_dir[oi], veh_x0[oi]
        rel = (x0v + vxo * tau - s.x[ei, None]) * dirs
        rel_prev = (x0v + vxo * (tau - dt) - x_prev[ei, None]) * dirs
        start = ((rel_prev < 0) & (rel >= 0)).any(axis=1)
        if not start.any():
            return
        ci = ei[start]
        w, lo = self.w, max(0, k - self.w)
        hist = self.sp_hist[lo:k - 1, ci].sum(axis=0) + s.sp[ci]
        ped = PedestrianAtGap(
            x_m=s.x[ci], y_m=s.y[ci],
            wait_time_s=np.where(s.q[ci] == WAIT, tau - s.wait_from[ci], 0.0),
            gaze_ratio=f.gaze[ci], speed_mps=(hist + f.ped_speed0[ci] * (w - (k - lo))) / w,
            half_road_m=f.half[ci])
        self.events.features.append(gap_features(
            self.names, ped, x0v[start] + vxo[start] * tau, batch.veh_vx_mps[oi[start]]))
        self.events.future.append(ci)
        self.events.step.append(np.full(len(ci), k))

    def end_step(self, s: _Run, k: int) -> None:
        self.sp_hist[k - 1] = s.sp


class _AcceptingPass:
    """Pass 2: each future accepts the gap of its step ``accept_step`` (0: the gap current
    at the origin; a value beyond N: none); no gap detection."""

    def __init__(self, f: _Futures, accept_step: np.ndarray, dt_s: float) -> None:
        self.f, self.accept_step, self.dt = f, accept_step, dt_s

    def gap_step(self, s: _Run, k: int, x_prev: np.ndarray) -> None:
        acc = self.accept_step == k
        if acc.any():
            s.scheduled[acc] = k * self.dt + self.f.t_cross[acc]
            s.n_pending += int(acc.sum())

    def end_step(self, s: _Run, k: int) -> None:
        pass


def _simulate_rejecting(f: _Futures, batch: OriginBatch, names: list[str],
                        params: HybridParams) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                       _Events]:
    """Pass 1 over N steps: every gap rejected, each evaluated gap start recorded. Returns
    x (N, M), y (N, M), state codes (N, M) and the events."""
    s = _Run.start(f, params.n_steps)
    pass_ = _RejectingPass(f, batch, names, params)
    _run(s, f, batch, params, pass_)
    return (*s.trajectories(), pass_.events)


def _simulate_accepting(f: _Futures, batch: OriginBatch, params: HybridParams,
                        accept_step: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pass 2 over N steps: each future accepts the gap starting at its ``accept_step``.
    Returns x (N, M), y (N, M), state codes (N, M)."""
    s = _Run.start(f, params.n_steps)
    now = accept_step == 0  # the current gap (started before the origin) accepted
    s.scheduled[now] = f.t_cross_now[now]
    s.n_pending += int(now.sum())
    _run(s, f, batch, params, _AcceptingPass(f, accept_step, params.dt_s))
    return s.trajectories()


def _origin_futures(batch: OriginBatch, model: GapModel, params: HybridParams,
                    o: np.ndarray, sample: np.ndarray) -> _Futures:
    """The futures ``sample`` (0: most likely) of the origins ``o``, ready to simulate."""
    waiting0 = batch.q0 == WAIT
    loc = model.t_cross_loc_s or 0.0
    t_cross, v_start = crossing_draws(model, batch.key[o], sample, params)
    stand = waiting0[o] & params.wait_zero_velocity
    return _Futures(
        q=batch.q0.astype(np.int8)[o], x=batch.state0[o, 0].copy(),
        y=batch.state0[o, 1].copy(), vx=np.where(stand, 0.0, batch.state0[o, 2]),
        vy=np.where(stand, 0.0, batch.state0[o, 3]), origin=o, half=batch.half_road_m[o],
        far_y=batch.half_road_m[o] + batch.sidewalk_offset_m[o], zone=batch.zone_m[o],
        direction=-batch.side[o], walk_dir=batch.walk_dir[o],
        keep_heading=batch.leave_across[o], sidewalk_speed=batch.sidewalk_speed_mps[o],
        wait_from=np.where(waiting0[o], -batch.wait_time_s[o], 0.0),
        t_cross=t_cross, v_start=v_start, gaze=batch.gaze_ratio[o],
        ped_speed0=batch.ped_speed_mps[o],
        t_cross_now=np.maximum(loc - np.nan_to_num(batch.gap_elapsed_s[o]), 0.0)
        + (t_cross - loc), clear_s=clearance_time_s(model, batch.half_road_m, params)[o])


def _current_gaps(batch: OriginBatch, names: list[str], ev: _Events) -> np.ndarray:
    """Put the gap current at each origin (started before it) first among the events, at
    step 0; return those origins."""
    cur = np.flatnonzero(np.isfinite(batch.gap_elapsed_s))
    if len(cur):
        col = {c: i for i, c in enumerate(GAP_FEATURES)}
        feats = (batch.gap_features[:, [col[c] for c in names]]
                 if names != list(GAP_FEATURES) else batch.gap_features)
        ev.future.insert(0, cur)
        ev.step.insert(0, np.zeros(len(cur), dtype=np.int64))
        ev.features.insert(0, feats[cur])
    return cur


def _accept_steps(batch: OriginBatch, model: GapModel, params: HybridParams, ev: _Events,
                  cur: np.ndarray) -> tuple[np.ndarray, int]:
    """The step at which each of the n * (K+1) futures accepts its first gap (N + 1: none)
    and the number of gap evaluations a step-by-step run makes, from one classifier call."""
    S, N = params.n_samples + 1, params.n_steps
    eo = np.concatenate(ev.future)  # origin of each evaluated gap start
    step = np.concatenate(ev.step)
    p = np.asarray(model.predict_accept_proba(np.vstack(ev.features)), dtype=np.float64)
    if len(cur):
        # the current gap: not crossed after `elapsed` s is evidence of a rejection
        p[: len(cur)] = current_gap_posterior(p[: len(cur)], batch.gap_elapsed_s[cur], model)
    samples = np.arange(S, dtype=np.uint64)
    u = np.empty((len(eo), S))
    # draw index 2 + step: one Bernoulli number per (origin, sample, step)
    for kk in np.unique(step):
        sel = np.flatnonzero(step == kk)
        u[sel] = hash_uniform(np.repeat(batch.key[eo[sel]], S), np.tile(samples, len(sel)),
                              2 + int(kk)).reshape(len(sel), S)
    acc = u < p[:, None]
    acc[:, 0] = model.accepts(p)  # the most likely future: the model's own rule
    accept_step = np.full(len(batch) * S, N + 1, dtype=np.int64)
    fut = eo[:, None] * S + np.arange(S)[None, :]
    np.minimum.at(accept_step, fut[acc], np.broadcast_to(step[:, None], acc.shape)[acc])
    # evaluations of a step-by-step run: up to and including the first acceptance
    return accept_step, int(np.sum(step[:, None] <= accept_step[fut]))


def predict_hybrid(batch: OriginBatch, model: GapModel, params: HybridParams) -> HybridResult:
    """Predict ``n_steps`` of every origin's K+1 futures with the hybrid automaton.

    Every origin starts from the filtered velocity, a pedestrian in wait too (with
    ``wait_zero_velocity``: from zero, the paper's wait dynamics), so a future without a
    transition is the filter's constant-velocity extrapolation. Until a future accepts a
    gap, all futures of an origin are the same, so pass 1 runs one future per origin; one
    classifier call per batch gives P(accept) at its gap starts; each future's decisions
    are drawn from those.
    """
    n, S, N = len(batch), params.n_samples + 1, params.n_steps
    names = list(model.feature_names)
    # pass 1: one all-rejecting future per origin
    base = _origin_futures(batch, model, params, np.arange(n), np.zeros(n, dtype=np.uint64))
    x1, y1, q1, ev = _simulate_rejecting(base, batch, names, params)
    cur = _current_gaps(batch, names, ev)  # evaluated at step 0
    # every future starts as the origin's all-rejecting one; accepting futures overwrite it
    xy = np.empty((n, S, N, 2))
    xy[..., 0] = np.ascontiguousarray(x1.T)[:, None, :]
    xy[..., 1] = np.ascontiguousarray(y1.T)[:, None, :]
    state = np.empty((n, S, N), dtype=np.int8)
    state[...] = np.ascontiguousarray(q1.T)[:, None, :]
    if not ev.future:
        return HybridResult(xy_m=xy, state=state)
    accept_step, n_eval = _accept_steps(batch, model, params, ev, cur)
    chosen = np.flatnonzero(accept_step <= N)
    if len(chosen):  # pass 2: the futures that accept a gap
        co, cs = chosen // S, chosen % S
        f2 = _origin_futures(batch, model, params, co, cs.astype(np.uint64))
        x2, y2, q2 = _simulate_accepting(f2, batch, params, accept_step[chosen])
        xy[co, cs, :, 0] = x2.T
        xy[co, cs, :, 1] = y2.T
        state[co, cs] = q2.T
    return HybridResult(xy_m=xy, state=state, n_gap_evaluations=n_eval,
                        n_accepted=len(chosen))
