"""Hand-made origin batches and recording gap models for unit tests of the automaton."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pedcli.predict.origins import OriginBatch
from pedcli.tables import GAP_FEATURES


def batch(state0, q0, veh_x=(), veh_vx=(), veh_y=(), wait_time=0.0, side=-1.0, walk_dir=1.0,
          sidewalk_speed=1.5, ped_speed=0.0, gaze=0.5, n_steps=100, key=1, cur_gap=None,
          cur_elapsed=0.0, leave_across=False, half_road=3.5) -> OriginBatch:
    """One origin with the given filter state (x, y, vx, vy) and vehicles (x, vx, y).

    A vehicle without ``veh_y`` has an unknown lateral position (NaN).
    """
    V = max(1, len(veh_x))
    vx_ = np.full((1, V), np.nan)
    vv_ = np.full((1, V), np.nan)
    vx_[0, : len(veh_x)] = veh_x
    vv_[0, : len(veh_vx)] = veh_vx
    vy_ = np.full((1, V), np.nan)
    vy_[0, : len(veh_y)] = veh_y
    return OriginBatch(
        session_id=np.array(["s"], dtype=object), pedestrian_id=np.array(["p"], dtype=object),
        origin_s=np.array([0.0]), state0=np.array([state0], dtype=float),
        q0=np.array([q0], dtype=np.int8), wait_time_s=np.array([wait_time]),
        ped_speed_mps=np.array([ped_speed]), gaze_ratio=np.array([gaze]),
        sidewalk_speed_mps=np.array([sidewalk_speed]),
        sidewalk_offset_m=np.array([0.0]), side=np.array([side]),
        walk_dir=np.array([walk_dir]), leave_across=np.array([leave_across]),
        half_road_m=np.array([half_road]), zone_m=np.array([3.0]),
        veh_x_m=vx_, veh_vx_mps=vv_, veh_y_m=vy_, key=np.array([key], dtype=np.uint64),
        truth_xy_m=np.full((1, n_steps, 2), np.nan),
        gap_features=np.full((1, len(GAP_FEATURES)), np.nan) if cur_gap is None
        else np.array([cur_gap], dtype=float),
        gap_elapsed_s=np.array([np.nan if cur_gap is None else cur_elapsed]))


@dataclass
class RecordingModel:
    """A gap model returning a fixed P(accept) and recording every feature row it saw."""

    p: float = 0.9
    feature_names: list = field(default_factory=lambda: list(GAP_FEATURES))
    t_cross_rate_per_s: float | None = 2.0
    t_cross_loc_s: float | None = 0.5
    v_start_mean_mps: float | None = 1.6
    v_start_sd_mps: float | None = 0.2
    seen: list = field(default_factory=list)
    calls: int = 0

    def predict_accept_proba(self, X):
        X = np.asarray(X)
        self.calls += 1
        self.seen.extend(X.tolist())
        return np.full(len(X), self.p)

    def accepts(self, proba: np.ndarray) -> np.ndarray:
        return np.asarray(proba) > 0.5
