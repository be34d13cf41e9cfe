"""The hybrid automaton's prediction step (Algorithm 1, PREDICT), vectorised.

All origins of a batch and all their futures (sample 0: the most likely future; samples
1..K: sampled futures) advance together as flat arrays of size n_origins * (K + 1), one
time step ``dt`` at a time for ``N`` steps. Continuous dynamics: constant velocity within
each discrete state. Per step, in this order:

1. **move**: ``(x, y) += (vx, vy) * dt``; vehicles move at their origin velocity.
2. **approach -> wait** (kerb reached): an approaching pedestrian whose x crosses the
   crosswalk line (x = 0) stops there. Reset: velocity zero.
3. **cross -> walkaway** (far kerb reached): a crossing pedestrian whose y passes the far
   road edge (``direction * y >= half_road``). Reset: velocity along the sidewalk,
   ``vx = walk_dir * sidewalk_speed``, ``vy = 0``, where ``walk_dir`` is ``sign(x)`` when the
   pedestrian is more than 0.5 m from the crosswalk line and otherwise continues the
   direction of the pedestrian's last observed approach; ``sidewalk_speed`` is the mean
   sidewalk speed observed so far in the track (1.48 m/s before any is observed).
4. **gap start**: a vehicle passes the predicted pedestrian's x between the previous step
   and this one. If the pedestrian is then in the decision zone (``|x| < zone``) and in wait
   (or approach), with no gap accepted yet, the Table II features are computed from the
   predicted states (:func:`gap_features`) and the gap model gives P(accept) - one
   classifier call per step for the whole batch. Most likely future: accepted when
   P > 0.5. Sampled futures: accepted with probability P (a Bernoulli draw). On acceptance
   the crossing is scheduled ``t_cross`` later.
5. **wait -> cross**: when the scheduled time is reached while waiting (an approaching
   pedestrian who accepted a gap crosses as soon as it reaches the kerb: an instantaneous
   wait). Reset: ``vx = 0``, ``vy = direction * v_start`` towards the far side
   (``direction = -side``).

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

DEFAULT_V_START_MPS = 1.68  # the study's mean crossing speed (shared/data README)


class GapModel(Protocol):
    """What the predictor needs from a gap-model bundle."""

    feature_names: list[str]
    t_cross_rate_per_s: float | None
    t_cross_loc_s: float | None
    v_start_mean_mps: float | None
    v_start_sd_mps: float | None

    def predict_accept_proba(self, X: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class HybridParams:
    """Parameters of the automaton beyond the gap model (units in the names)."""

    dt_s: float = 0.1
    n_steps: int = 100
    n_samples: int = 5
    threshold: float = 0.5
    min_v_start_mps: float = 0.3
    default_v_start_mps: float = DEFAULT_V_START_MPS
    walk_dir_min_offset_m: float = 0.5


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


def gap_features(names: list[str], x: np.ndarray, y: np.ndarray, veh_x: np.ndarray,
                 veh_vx: np.ndarray, wait_time_s: np.ndarray, gaze_ratio: np.ndarray,
                 ped_speed_mps: np.ndarray, half_road_m: np.ndarray) -> np.ndarray:
    """Table II features at a gap start from predicted states, shape (m, len(names)).

    ``x, y`` (m,) predicted pedestrian position; ``veh_x, veh_vx`` (m, V) predicted vehicles.
    The next approaching vehicle is the nearest one that has not yet passed the pedestrian
    (in its direction of travel): ``av_distance_m`` its longitudinal distance, ``av_speed_mps``
    its speed (both NaN when none is known). ``curb_distance_m`` = ``|y| - half_road``
    (positive on the sidewalk), ``cw_distance_m`` = ``|x|``.
    """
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
        "wait_time_s": wait_time_s,
        "gaze_ratio": gaze_ratio,
        "curb_distance_m": np.abs(y) - half_road_m,
        "cw_distance_m": np.abs(x),
        "ped_speed_mps": ped_speed_mps,
    }
    unknown = [n for n in names if n not in cols]
    if unknown:
        raise ModelError(f"gap model uses feature(s) the predictor cannot compute from "
                         f"predicted states: {', '.join(unknown)}")
    return np.column_stack([cols[n] for n in names]) if len(x) else np.zeros((0, len(names)))


def predict_hybrid(batch: OriginBatch, model: GapModel, params: HybridParams) -> HybridResult:
    """Predict ``n_steps`` of every origin's K+1 futures with the hybrid automaton."""
    n = len(batch)
    S = params.n_samples + 1
    N = params.n_steps
    dt = params.dt_s
    M = n * S
    rep = np.repeat
    x = rep(batch.state0[:, 0], S)
    y = rep(batch.state0[:, 1], S)
    vx = rep(batch.state0[:, 2], S)
    vy = rep(batch.state0[:, 3], S)
    q = rep(batch.q0, S).astype(np.int8)
    sample = np.tile(np.arange(S, dtype=np.uint64), n)
    key = rep(batch.key, S)
    half = rep(batch.half_road_m, S)
    zone = rep(batch.zone_m, S)
    direction = -rep(batch.side, S)
    sw_speed = rep(batch.sidewalk_speed_mps, S)
    walk_dir = rep(batch.walk_dir, S)
    gaze = rep(batch.gaze_ratio, S)
    wait_el = np.where(q == WAIT, rep(batch.wait_time_s, S), 0.0)
    t_cross, v_start = crossing_draws(model, key, sample, params)
    scheduled = np.full(M, np.inf)
    accepted = np.zeros(M, dtype=bool)
    is_ml = sample == 0
    # ped speed averaged over the previous second: ring buffer, initialised with the origin mean
    w = max(1, round(1.0 / dt))
    ring = np.repeat(rep(batch.ped_speed_mps, S)[:, None], w, axis=1)
    ring_sum = ring.sum(axis=1)
    veh_x0 = batch.veh_x_m
    veh_vx = np.nan_to_num(batch.veh_vx_mps, nan=0.0)
    veh_dir = np.where(veh_vx < 0, -1.0, 1.0)
    V = veh_x0.shape[1]
    origin_idx = rep(np.arange(n), S)
    out_xy = np.empty((M, N, 2))
    out_q = np.empty((M, N), dtype=np.int8)
    names = list(model.feature_names)
    rel_prev = ((veh_x0[:, None, :] - x.reshape(n, S)[:, :, None]) * veh_dir[:, None, :]
                ).reshape(M, V) if V else np.zeros((M, 0))
    n_eval = 0
    for k in range(1, N + 1):
        tau = k * dt
        x_prev = x
        x = x + vx * dt
        y = y + vy * dt
        # 2. approach -> wait at the crosswalk line
        arrive = (q == APPROACH) & (x_prev * x <= 0) & (vx != 0)
        if arrive.any():
            x = np.where(arrive, 0.0, x)
            vx = np.where(arrive, 0.0, vx)
            vy = np.where(arrive, 0.0, vy)
            q = np.where(arrive, WAIT, q).astype(np.int8)
            wait_el = np.where(arrive, 0.0, wait_el)
        # 3. cross -> walkaway at the far kerb
        far = (q == CROSS) & (direction * y >= half)
        if far.any():
            wd = np.where(np.abs(x) > params.walk_dir_min_offset_m, np.sign(x), walk_dir)
            vx = np.where(far, wd * sw_speed, vx)
            vy = np.where(far, 0.0, vy)
            q = np.where(far, WALKAWAY, q).astype(np.int8)
        # 4. gap starts on the predicted states
        if V:
            vxk = veh_x0 + veh_vx * tau  # (n, V)
            rel = ((vxk[:, None, :] - x.reshape(n, S)[:, :, None]) * veh_dir[:, None, :]
                   ).reshape(M, V)
            start = ((rel_prev < 0) & (rel >= 0)).any(axis=1)
            rel_prev = rel
            cand = (start & ~accepted & (np.abs(x) < zone)
                    & ((q == WAIT) | (q == APPROACH)))
            if cand.any():
                ci = np.flatnonzero(cand)
                oi = origin_idx[ci]
                ped_speed = ring_sum[ci] / w
                X = gap_features(names, x[ci], y[ci], vxk[oi], batch.veh_vx_mps[oi],
                                 np.where(q[ci] == WAIT, wait_el[ci], 0.0), gaze[ci],
                                 ped_speed, half[ci])
                p = np.asarray(model.predict_accept_proba(X), dtype=np.float64)
                n_eval += len(ci)
                u = hash_uniform(key[ci], sample[ci], 2 + k)
                acc = np.where(is_ml[ci], p > params.threshold, u < p)
                acc_i = ci[acc]
                accepted[acc_i] = True
                scheduled[acc_i] = tau + t_cross[acc_i]
        # 5. wait -> cross (an approaching pedestrian's wait at the kerb may be instantaneous)
        go = (q == WAIT) & (tau + 1e-9 >= scheduled)
        if go.any():
            vx = np.where(go, 0.0, vx)
            vy = np.where(go, direction * v_start, vy)
            q = np.where(go, CROSS, q).astype(np.int8)
        wait_el = np.where(q == WAIT, wait_el + dt, wait_el)
        sp = np.hypot(vx, vy)
        slot = (k - 1) % w
        ring_sum += sp - ring[:, slot]
        ring[:, slot] = sp
        out_xy[:, k - 1, 0] = x
        out_xy[:, k - 1, 1] = y
        out_q[:, k - 1] = q
    return HybridResult(xy_m=out_xy.reshape(n, S, N, 2), state=out_q.reshape(n, S, N),
                        n_gap_evaluations=n_eval, n_accepted=int(accepted.sum()))
