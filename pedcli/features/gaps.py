"""Traffic gaps: gap starts, which gaps are evaluated, and the Table II features at each start.

Definitions (docs/design.md "Gaps and features", the paper's section IV-A and Fig. 4):

- **Gap start**: a vehicle passes the pedestrian's longitudinal position, i.e. between two of
  its samples its x goes from behind the pedestrian's x to at or beyond it (in its direction of
  travel, the sign of its last x displacement: +x on the paper's one-way road, either way on a
  two-way road). ``gap_start_s`` is the time of the vehicle sample that shows the passing (the
  first moment it is observable, at most one vehicle sample period after the instant); the
  features and the evaluated test refer to the **pass instant** itself (``pass_time_s``, linear
  interpolation between the two vehicle samples), computed from samples at or before it except
  for the one sample that reveals the passing. The pedestrian's position at a time is its last
  causally smoothed position (the trailing least-squares line at its sample) moved on by its
  causal velocity; a vehicle's is its last sample moved on by its logged speed.
- **Gap end**: the next gap start of the same pedestrian (the next vehicle passing, in either
  lane); the vehicle that passes then is ``closing_vehicle_id``. No later passing: NaN.
- **Evaluated**: the pedestrian's (causal) label at the gap start is wait, or approach with
  |x| < the scene's ``decision_zone_m``. When no vehicle is approaching (sparse real traffic)
  the gap is kept with NaN ``av_distance_m`` / ``av_speed_mps`` and counted in the report;
  ``require_next_vehicle`` leaves such gaps out instead (the simulator's convention).
- **Accepted**: a completed crossing of that pedestrian starts at or after the gap's pass
  instant and before the next one. ``crossing_id`` is the next crossing starting at or after
  the pass instant (accepted or not); ``crossing_delay_s`` (accepted gaps, the paper's
  t_cross) is its start minus the pass instant.

Table II features, at the pass instant t0 (see above), from samples at or before it:

- ``av_distance_m``, ``av_speed_mps``: the next approaching vehicle, the nearest vehicle
  behind the pedestrian in its direction of travel (either lane, a sample within
  ``max_stale_s``): |x_p - x_v| and its logged speed_mps.
- ``wait_time_s``: t0 minus the start of the current wait (0 when approaching).
- ``gaze_ratio``: share of the tracked time in [t0 - 1 s, t0] with ``target_kind ==
  "vehicle"``, time-weighted by the sample spacing (each sample holds until the next, at most
  ``gaze_max_hold_s``). Samples with ``target_kind == "none"`` (blinks, tracking lost) or a
  ``confidence`` below ``gaze_min_confidence`` are not tracked time. NaN when the session has
  no gaze or tracked samples cover less than ``gaze_min_cover`` of the window.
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
    """All vehicle samples of a session sorted by (vehicle, time): arrays of shape (m,).

    ``heading`` is the direction of travel along x at each sample (+1 or -1): the sign of the
    last non-zero x displacement (+1 before any), so it uses no later sample.
    """

    vehicle_id: npt.NDArray[np.object_]
    t: FloatArray
    x: FloatArray
    speed: FloatArray
    heading: FloatArray
    ids: list[str]  # distinct vehicle ids, sorted
    bounds: list[tuple[int, int]]  # [start, end) of each vehicle in the arrays

    @classmethod
    def from_frame(cls, df: pd.DataFrame) -> Vehicles:
        d = df.sort_values(["vehicle_id", "t_s"], kind="stable")
        vid = d["vehicle_id"].to_numpy(dtype=object)
        ids = sorted(pd.unique(vid).tolist()) if len(vid) else []
        starts = np.searchsorted(vid, ids, side="left") if len(vid) else np.zeros(0, int)
        ends = np.searchsorted(vid, ids, side="right") if len(vid) else np.zeros(0, int)
        x = d["x_m"].to_numpy(np.float64)
        dx = np.diff(x, prepend=np.nan)
        first = np.zeros(len(x), bool)
        first[starts] = True
        step = np.where(first | (np.abs(dx) < 1e-6), np.nan, np.sign(dx))
        step[first] = np.where(np.isnan(step[first]), 1.0, step[first])
        heading: FloatArray = np.asarray(pd.Series(step).ffill().fillna(1.0), dtype=np.float64)
        return cls(vid, d["t_s"].to_numpy(np.float64), x,
                   d["speed_mps"].to_numpy(np.float64), heading, ids,
                   list(zip(starts.tolist(), ends.tolist(), strict=True)))

    def state_at(self, times: FloatArray, max_stale_s: float
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """x (m), speed (m/s) and heading (+1/-1) of every vehicle at each time, each of shape
        (len(times), n_vehicles): its last sample at or before the time, x moved on by the
        logged speed; NaN when there is no sample within ``max_stale_s``."""
        nt, nv = len(times), len(self.ids)
        xs = np.full((nt, nv), np.nan)
        vs = np.full((nt, nv), np.nan)
        hs = np.full((nt, nv), np.nan)
        for j, (a, b) in enumerate(self.bounds):
            t = self.t[a:b]
            k = np.searchsorted(t, times, side="right") - 1
            kk = np.maximum(k, 0)
            age = times - t[kk]
            ok = (k >= 0) & (age <= max_stale_s)
            h = self.heading[a:b][kk]
            v = self.speed[a:b][kk]
            xs[:, j] = np.where(ok, self.x[a:b][kk] + h * v * age, np.nan)
            vs[:, j] = np.where(ok, v, np.nan)
            hs[:, j] = np.where(ok, h, np.nan)
        return xs, vs, hs


@dataclass
class Gaze:
    """A session's gaze samples sorted by time: at a vehicle (0/1) and tracked (0/1)."""

    t: FloatArray
    vehicle: FloatArray
    valid: FloatArray

    @classmethod
    def from_frame(cls, df: pd.DataFrame, min_confidence: float) -> Gaze:
        g = df.sort_values("t_s", kind="stable")
        kind = g["target_kind"].astype(str).to_numpy()
        valid = kind != "none"
        if "confidence" in g.columns:
            conf = g["confidence"].to_numpy(np.float64, na_value=np.nan)
            valid &= ~(conf < min_confidence)
        return cls(g["t_s"].to_numpy(np.float64),
                   ((kind == "vehicle") & valid).astype(np.float64), valid.astype(np.float64))

    def ratio(self, t0: FloatArray, params: GapParams) -> FloatArray:
        """Gaze ratio at each time of ``t0`` (see the module docstring)."""
        if not len(self.t):
            return np.full(len(t0), np.nan)
        veh, cover = window_mean(self.t, self.vehicle, t0, params.gaze_window_s,
                                 params.gaze_max_hold_s)
        tracked, _ = window_mean(self.t, self.valid, t0, params.gaze_window_s,
                                 params.gaze_max_hold_s)
        tracked_s = np.nan_to_num(tracked) * cover
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.nan_to_num(veh) * cover / tracked_s
        ok = tracked_s >= params.gaze_min_cover * params.gaze_window_s
        return np.where(ok, ratio, np.nan)


def ped_x_at(track: PedTrack, times: FloatArray, max_stale_s: float
             ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Pedestrian x at each time from its last sample at or before it, moved on by the causal
    velocity, and whether that sample is within ``max_stale_s`` (the pedestrian is tracked)."""
    k = track.index_at(times)
    kk = np.maximum(k, 0)
    age = times - track.t[kk]
    tracked = (k >= 0) & (age <= max_stale_s)
    return track.xf[kk] + track.vx[kk] * age, tracked


def passing_events(track: PedTrack, veh: Vehicles, max_stale_s: float
                   ) -> tuple[FloatArray, npt.NDArray[np.object_], FloatArray]:
    """Every vehicle passing the pedestrian's x while the pedestrian is tracked, sorted by
    time (ties by vehicle id): (detection times = ``gap_start_s``, vehicle ids, pass instants)."""
    if len(track.t) == 0 or len(veh.t) == 0:
        return np.zeros(0), np.zeros(0, dtype=object), np.zeros(0)
    xp, tracked = ped_x_at(track, veh.t, max_stale_s)
    d = (veh.x - xp) * veh.heading  # distance ahead of the pedestrian along the travel
    d_prev = (veh.x[:-1] - xp[:-1]) * veh.heading[1:]
    same = veh.vehicle_id[1:] == veh.vehicle_id[:-1]
    hit = same & tracked[1:] & tracked[:-1] & (d_prev < 0.0) & (d[1:] >= 0.0)
    idx = np.flatnonzero(hit) + 1
    times = veh.t[idx]
    vids = veh.vehicle_id[idx]
    d0, d1 = d_prev[idx - 1], d[idx]
    frac = np.where(d1 > d0, -d0 / np.where(d1 > d0, d1 - d0, 1.0), 1.0)
    instants = veh.t[idx - 1] + np.clip(frac, 0.0, 1.0) * (veh.t[idx] - veh.t[idx - 1])
    order = np.lexsort((vids.astype(str), times))
    return times[order], vids[order], instants[order]


def gap_features(
    track: PedTrack, veh: Vehicles, gaze: Gaze,
    t0: FloatArray, road_half_width_m: float, params: GapParams,
    passing_ids: npt.NDArray[np.object_] | None = None,
) -> pd.DataFrame:
    """Table II features of one pedestrian at the times ``t0`` (shape (k,)), causally.

    ``passing_ids`` (shape (k,)): the vehicle passing at each time, never the next one."""
    k = track.index_at(t0)
    kk = np.maximum(k, 0)
    age = t0 - track.t[kk]
    xp = track.xf[kk] + track.vx[kk] * age
    yp = track.yf[kk] + track.vy[kk] * age
    label = track.label[kk]
    xs, vs, hs = veh.state_at(t0, params.max_stale_s)
    ahead = (xp[:, None] - xs) * hs  # > 0: still to reach the pedestrian
    dist = np.where(ahead > 0.0, ahead, np.inf)
    if passing_ids is not None and veh.ids:
        dist[np.asarray(passing_ids, dtype=object)[:, None]
             == np.asarray(veh.ids, dtype=object)[None, :]] = np.inf
    nv = xs.shape[1]
    has_next = np.isfinite(dist).any(axis=1) if nv else np.zeros(len(t0), bool)
    j = np.argmin(dist, axis=1) if nv else np.zeros(len(t0), int)
    rows = np.arange(len(t0))
    av_d = np.where(has_next, dist[rows, j] if nv else np.nan, np.nan)
    av_v = np.where(has_next, vs[rows, j] if nv else np.nan, np.nan)
    next_id = np.where(has_next, np.asarray(veh.ids, dtype=object)[j] if veh.ids else None, None)
    wait = np.where(label == WAIT, t0 - track.wait_start[kk], 0.0)
    speed, _ = window_mean(track.t, track.speed, t0, params.speed_window_s,
                           params.speed_max_hold_s)
    ratio = gaze.ratio(t0, params)
    return pd.DataFrame({
        "av_distance_m": av_d,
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
    track: PedTrack, veh: Vehicles, gaze: Gaze,
    road_half_width_m: float, decision_zone_m: float, params: GapParams,
    crossing_starts_s: FloatArray, crossing_ids: npt.NDArray[np.int64],
    crossing_completed: npt.NDArray[np.bool_],
) -> tuple[pd.DataFrame, int, int]:
    """Evaluated gaps of one pedestrian, the number of passing events seen, and the number of
    evaluated gaps with no vehicle approaching.

    ``crossing_*`` describe this pedestrian's crossings (sorted by start).
    """
    times, vids, instants = passing_events(track, veh, params.max_stale_s)
    if len(times) == 0:
        return pd.DataFrame(), 0, 0
    ends = np.append(times[1:], np.nan)
    closing = np.concatenate([vids[1:], np.array([None], dtype=object)])
    feats = gap_features(track, veh, gaze, instants, road_half_width_m, params, vids)
    evaluated = evaluated_mask(feats["_code"].to_numpy(), feats["ped_x_m"].to_numpy(),
                               decision_zone_m)
    # no vehicle approaching: an open-ended gap with NaN AV features (or left out, on request)
    no_next = evaluated & feats["av_distance_m"].isna().to_numpy()
    keep = evaluated & ~no_next if params.require_next_vehicle else evaluated
    # the next crossing at or after each gap start, and whether it starts before the gap end
    # the gap runs from its pass instant to the next one
    c = np.searchsorted(crossing_starts_s, instants, side="left")
    has_c = c < len(crossing_starts_s)
    cc = np.minimum(c, max(len(crossing_starts_s) - 1, 0))
    c_start = np.where(has_c, crossing_starts_s[cc] if len(crossing_starts_s) else np.nan, np.nan)
    c_done = has_c & (crossing_completed[cc] if len(crossing_completed) else False)
    next_instant = np.append(instants[1:], np.nan)
    accepted = c_done & ((c_start < next_instant) | np.isnan(next_instant))
    out = feats.drop(columns=["_code"])
    out.insert(0, "pass_time_s", instants)
    out.insert(0, "gap_start_s", times)
    out.insert(0, "pedestrian_id", track.pedestrian_id)
    out["accepted"] = accepted
    out["gap_end_s"] = ends
    out["opening_vehicle_id"] = vids
    out["closing_vehicle_id"] = closing
    out["crossing_id"] = pd.array(
        np.where(has_c, crossing_ids[cc] if len(crossing_ids) else 0, 0), dtype="Int64")
    out.loc[~has_c, "crossing_id"] = pd.NA
    out["crossing_delay_s"] = np.where(accepted, c_start - instants, np.nan)
    return out[keep].reset_index(drop=True), len(times), int(no_next.sum())
