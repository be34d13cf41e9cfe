"""Traffic gaps: gap starts, which gaps are evaluated, and the Table II features at each start.

Definitions (DESIGN.md "Gaps and features", the paper's section IV-A and Fig. 4):

- **Gap start**: a vehicle passes the pedestrian's longitudinal position, i.e. at one of its
  samples its x is at or beyond the pedestrian's current x while at its previous sample it
  was behind. The gap start time is that vehicle sample's time (the first moment the passing
  is observable; at most one vehicle sample period after the exact crossing of the two x).
  The pedestrian's x at a time is its last sample at or before that time.
- **Gap end**: the next gap start of the same pedestrian (the next vehicle passing, in either
  lane); the vehicle that passes then is ``closing_vehicle_id``. No later passing: NaN.
- **Evaluated**: the pedestrian's (causal) label at the gap start is wait, or approach with
  |x| < the scene's ``decision_zone_m``.
- **Accepted**: a completed crossing of that pedestrian starts at or after the gap start and
  before the gap end. ``crossing_id`` is the next crossing starting at or after the gap start
  (accepted or not); ``crossing_delay_s`` (accepted gaps) is its start minus the gap start.

Table II features, at the gap start t0, from samples at or before t0 only:

- ``av_distance_m``, ``av_speed_mps``: the next approaching vehicle, the nearest vehicle
  behind the pedestrian (x_v < x_p, either lane, a sample within ``max_stale_s``):
  x_p - x_v and its logged speed_mps.
- ``wait_time_s``: t0 minus the start of the current wait (0 when approaching).
- ``gaze_ratio``: share of [t0 - 1 s, t0] with ``target_kind == "vehicle"``, time-weighted
  by the sample spacing (each sample holds until the next, at most ``gaze_max_hold_s``); NaN
  when the session has no gaze or the samples cover less than ``gaze_min_cover`` of the window.
  Gaze belongs to the session (the participant), so every pedestrian of a session shares it.
- ``curb_distance_m``: |y| - road half width (positive on the sidewalk, negative on the road).
- ``cw_distance_m``: |x| (longitudinal distance to the crosswalk centre line).
- ``ped_speed_mps``: time-weighted mean of the causal speed over [t0 - 1 s, t0].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from pedcli.features.guards import APPROACH, WAIT, code_names
from pedcli.features.kinematics import window_mean
from pedcli.features.params import GapParams
from pedcli.features.track import PedTrack

FloatArray = npt.NDArray[np.float64]


@dataclass
class Vehicles:
    """All vehicle samples of a session sorted by (vehicle, time): arrays of shape (m,)."""

    vehicle_id: npt.NDArray[np.object_]
    t: FloatArray
    x: FloatArray
    speed: FloatArray
    ids: list[str]  # distinct vehicle ids, sorted
    bounds: list[tuple[int, int]]  # [start, end) of each vehicle in the arrays

    @classmethod
    def from_frame(cls, df: pd.DataFrame) -> Vehicles:
        d = df.sort_values(["vehicle_id", "t_s"], kind="stable")
        vid = d["vehicle_id"].to_numpy(dtype=object)
        ids = sorted(pd.unique(vid).tolist()) if len(vid) else []
        starts = np.searchsorted(vid, ids, side="left") if len(vid) else np.zeros(0, int)
        ends = np.searchsorted(vid, ids, side="right") if len(vid) else np.zeros(0, int)
        return cls(vid, d["t_s"].to_numpy(np.float64), d["x_m"].to_numpy(np.float64),
                   d["speed_mps"].to_numpy(np.float64), ids,
                   list(zip(starts.tolist(), ends.tolist(), strict=True)))

    def state_at(self, times: FloatArray, max_stale_s: float
                 ) -> tuple[FloatArray, FloatArray]:
        """x (m) and speed (m/s) of every vehicle at each time, shape (len(times), n_vehicles),
        from its last sample at or before the time; NaN when none within ``max_stale_s``."""
        nt, nv = len(times), len(self.ids)
        xs = np.full((nt, nv), np.nan)
        vs = np.full((nt, nv), np.nan)
        for j, (a, b) in enumerate(self.bounds):
            t = self.t[a:b]
            k = np.searchsorted(t, times, side="right") - 1
            ok = (k >= 0) & (times - t[np.maximum(k, 0)] <= max_stale_s)
            xs[:, j] = np.where(ok, self.x[a:b][np.maximum(k, 0)], np.nan)
            vs[:, j] = np.where(ok, self.speed[a:b][np.maximum(k, 0)], np.nan)
        return xs, vs


def passing_events(track: PedTrack, veh: Vehicles, max_stale_s: float
                   ) -> tuple[FloatArray, npt.NDArray[np.object_]]:
    """Times (s) and vehicle ids of every vehicle passing the pedestrian's x, sorted by time
    (ties by vehicle id). Only while the pedestrian is tracked (a sample within max_stale_s)."""
    if len(track.t) == 0 or len(veh.t) == 0:
        return np.zeros(0), np.zeros(0, dtype=object)
    k = track.index_at(veh.t)
    tracked = (k >= 0) & (veh.t - track.t[np.maximum(k, 0)] <= max_stale_s)
    d = veh.x - track.x[np.maximum(k, 0)]
    same = veh.vehicle_id[1:] == veh.vehicle_id[:-1]
    hit = same & tracked[1:] & tracked[:-1] & (d[:-1] < 0.0) & (d[1:] >= 0.0)
    idx = np.flatnonzero(hit) + 1
    times = veh.t[idx]
    vids = veh.vehicle_id[idx]
    order = np.lexsort((vids.astype(str), times))
    return times[order], vids[order]


def gap_features(
    track: PedTrack, veh: Vehicles, gaze_t: FloatArray, gaze_vehicle: FloatArray,
    t0: FloatArray, road_half_width_m: float, params: GapParams,
) -> pd.DataFrame:
    """Table II features of one pedestrian at the times ``t0`` (shape (k,)), causally."""
    k = track.index_at(t0)
    kk = np.maximum(k, 0)
    xp, yp = track.x[kk], track.y[kk]
    label = track.label[kk]
    xs, vs = veh.state_at(t0, params.max_stale_s)
    behind = np.where(xs < xp[:, None], xs, -np.inf)
    has_next = np.isfinite(behind).any(axis=1) if xs.shape[1] else np.zeros(len(t0), bool)
    j = np.argmax(behind, axis=1) if xs.shape[1] else np.zeros(len(t0), int)
    rows = np.arange(len(t0))
    av_x = np.where(has_next, xs[rows, j] if xs.shape[1] else np.nan, np.nan)
    av_v = np.where(has_next, vs[rows, j] if xs.shape[1] else np.nan, np.nan)
    next_id = np.where(has_next, np.asarray(veh.ids, dtype=object)[j] if veh.ids else None, None)
    wait = np.where(label == WAIT, t0 - track.wait_start[kk], 0.0)
    speed, _ = window_mean(track.t, track.speed, t0, params.speed_window_s,
                           params.speed_max_hold_s)
    if len(gaze_t):
        ratio, cover = window_mean(gaze_t, gaze_vehicle, t0, params.gaze_window_s,
                                   params.gaze_max_hold_s)
        ratio = np.where(cover >= params.gaze_min_cover * params.gaze_window_s, ratio, np.nan)
    else:
        ratio = np.full(len(t0), np.nan)
    return pd.DataFrame({
        "av_distance_m": xp - av_x,
        "av_speed_mps": av_v,
        "wait_time_s": wait,
        "gaze_ratio": ratio,
        "curb_distance_m": np.abs(yp) - road_half_width_m,
        "cw_distance_m": np.abs(xp),
        "ped_speed_mps": speed,
        "action_at_start": code_names(label),
        "next_vehicle_id": next_id,
        "ped_x_m": xp,
        "ped_y_m": yp,
        "_code": label,
    })


def evaluated_mask(codes: npt.ArrayLike, x_m: npt.ArrayLike, decision_zone_m: float
                   ) -> npt.NDArray[np.bool_]:
    """Gaps are evaluated in wait, or in approach inside the decision zone |x| < D."""
    c = np.asarray(codes)
    return (c == WAIT) | ((c == APPROACH) & (np.abs(np.asarray(x_m)) < decision_zone_m))


def pedestrian_gaps(
    track: PedTrack, veh: Vehicles, gaze_t: FloatArray, gaze_vehicle: FloatArray,
    road_half_width_m: float, decision_zone_m: float, params: GapParams,
    crossing_starts_s: FloatArray, crossing_ids: npt.NDArray[np.int64],
    crossing_completed: npt.NDArray[np.bool_],
) -> tuple[pd.DataFrame, int]:
    """Evaluated gaps of one pedestrian, and the number of passing events seen.

    ``crossing_*`` describe this pedestrian's crossings (sorted by start).
    """
    times, vids = passing_events(track, veh, params.max_stale_s)
    if len(times) == 0:
        return pd.DataFrame(), 0
    ends = np.append(times[1:], np.nan)
    closing = np.concatenate([vids[1:], np.array([None], dtype=object)])
    feats = gap_features(track, veh, gaze_t, gaze_vehicle, times, road_half_width_m, params)
    keep = evaluated_mask(feats["_code"].to_numpy(), feats["ped_x_m"].to_numpy(),
                          decision_zone_m)
    # the next crossing at or after each gap start, and whether it starts before the gap end
    c = np.searchsorted(crossing_starts_s, times, side="left")
    has_c = c < len(crossing_starts_s)
    cc = np.minimum(c, max(len(crossing_starts_s) - 1, 0))
    c_start = np.where(has_c, crossing_starts_s[cc] if len(crossing_starts_s) else np.nan, np.nan)
    c_done = has_c & (crossing_completed[cc] if len(crossing_completed) else False)
    accepted = c_done & ((c_start < ends) | np.isnan(ends))
    out = feats.drop(columns=["_code"])
    out.insert(0, "gap_start_s", times)
    out.insert(0, "pedestrian_id", track.pedestrian_id)
    out["accepted"] = accepted
    out["gap_end_s"] = ends
    out["opening_vehicle_id"] = vids
    out["closing_vehicle_id"] = closing
    out["crossing_id"] = pd.array(
        np.where(has_c, crossing_ids[cc] if len(crossing_ids) else 0, 0), dtype="Int64")
    out.loc[~has_c, "crossing_id"] = pd.NA
    out["crossing_delay_s"] = np.where(accepted, c_start - times, np.nan)
    return out[keep].reset_index(drop=True), len(times)
