"""Traffic gaps: gap starts, which gaps are evaluated, and the Table II features there.

Definitions (docs/features.md gives each beside the paper's words and the authors' code;
docs/design.md "Gaps and features"):

- **Gap start**: a vehicle passes the pedestrian's longitudinal position, i.e. between two of
  its samples its x goes from behind the pedestrian's x to at or beyond it (in its direction of
  travel, :func:`trailing_heading`: +x on the paper's one-way road, either way on a two-way
  road). ``gap_start_s`` is the time of the vehicle sample that shows the passing (the
  gap-start sample, at most one vehicle sample period after the instant); ``pass_time_s`` is
  the pass instant itself (linear interpolation between the two vehicle samples). The
  pedestrian's position at a time is its last causally smoothed position (the trailing
  least-squares line at its sample) moved on by its causal velocity; a vehicle's is its last
  sample moved on by its logged speed.
- **Gap end**: the next gap start of the same pedestrian (the next vehicle passing, in either
  lane); the vehicle that passes then is ``closing_vehicle_id``. No later passing: NaN.
- **Evaluated at the gap start** (``evaluated_at = "gap_start"``): the pedestrian's (causal)
  label at the gap-start sample is wait, or approach with |x| < the scene's
  ``decision_zone_m``. The features are those at the gap-start sample.
- **Evaluated at zone entry** (``evaluated_at = "zone_entry"``): a gap whose start was not
  evaluated, running when the pedestrian is seen entering those states from outside the
  zone or, before its first crossing, arriving (:func:`zone_entries`: the previous sample
  was in neither state, and outside |x| < ``decision_zone_m`` or before any cross label;
  after a crossing, turning, setting off or changing state inside the zone is no entry), is
  evaluated at the entry sample, once, with the features of that instant; its
  ``gap_start_s`` is the entry time and ``pass_time_s`` the instant its opening vehicle passed
  (NaN, with no ``opening_vehicle_id``, when none was seen).
- When no vehicle is approaching (sparse real traffic) the gap is kept with NaN
  ``av_distance_m`` / ``av_speed_mps`` and counted in the report; ``require_next_vehicle``
  leaves such gaps out instead (the simulator's convention).
- **Accepted**: a completed crossing of that pedestrian starts at or after the gap opened
  for the pedestrian (its pass instant; for a zone-entry gap the entry) and before the next
  pass instant. ``crossing_id`` is the next crossing starting at or after that moment
  (accepted or not); ``crossing_delay_s`` (accepted gaps, the paper's t_cross) is its start
  minus that moment.

Table II features at the evaluation instant t0, from samples at or before it:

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
- ``curb_distance_m``, ``cw_distance_m``: :mod:`pedcli.features.geometry` (|y| - road half
  width; the distance to the crosswalk's kerb point, as in the released VR table).
- ``ped_speed_mps``: time-weighted mean of the causal speed over [t0 - 1 s, t0].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from pedcli.features.geometry import curb_distance, cw_distance
from pedcli.features.guards import APPROACH, CROSS, WAIT, code_names
from pedcli.features.kinematics import window_mean
from pedcli.features.params import GapParams
from pedcli.features.track import PedTrack

FloatArray = npt.NDArray[np.float64]
Columns = dict[str, npt.NDArray[Any]]  # one array of shape (k,) per column


def trailing_heading(t_s: FloatArray, x_m: FloatArray, window_s: float) -> FloatArray:
    """Direction of travel along x (+1 / -1) at each sample of one vehicle (sorted by time),
    shape (n,): the sign of its x displacement from its first sample in the trailing
    ``window_s`` (at least the previous sample) to this one; where that displacement is
    below 1 mm (standing) the previous heading holds, +1 before any. Tracking noise flips
    one frame's step of a slow car (a car creeping at 0.5 m/s moves 2 cm a frame), not its
    displacement over a second; the predictor's vehicle velocities use the same window."""
    n = len(t_s)
    if n == 0:
        return np.zeros(0)
    i0 = np.searchsorted(t_s, t_s - window_s, side="left")
    i0 = np.minimum(i0, np.maximum(np.arange(n) - 1, 0))
    dx = x_m - x_m[i0]
    step = pd.Series(np.where(np.abs(dx) >= 1e-3, np.sign(dx), np.nan))
    return np.asarray(step.ffill().fillna(1.0), dtype=np.float64)


@dataclass
class Vehicles:
    """All vehicle samples of a session sorted by (vehicle, time): arrays of shape (m,).

    ``heading`` is the direction of travel along x at each sample (+1 or -1,
    :func:`trailing_heading`), so it uses no later sample.
    """

    vehicle_id: npt.NDArray[np.object_]
    t: FloatArray
    x: FloatArray
    speed: FloatArray
    heading: FloatArray
    ids: list[str]  # distinct vehicle ids, sorted
    bounds: list[tuple[int, int]]  # [start, end) of each vehicle in the arrays

    @classmethod
    def from_frame(cls, df: pd.DataFrame, heading_window_s: float = 1.0) -> Vehicles:
        d = df.sort_values(["vehicle_id", "t_s"], kind="stable")
        vid = d["vehicle_id"].to_numpy(dtype=object)
        ids = sorted(pd.unique(vid).tolist()) if len(vid) else []
        starts = np.searchsorted(vid, ids, side="left") if len(vid) else np.zeros(0, int)
        ends = np.searchsorted(vid, ids, side="right") if len(vid) else np.zeros(0, int)
        t = d["t_s"].to_numpy(np.float64)
        x = d["x_m"].to_numpy(np.float64)
        heading = np.ones(len(x))
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            heading[a:b] = trailing_heading(t[a:b], x[a:b], heading_window_s)
        return cls(vid, t, x, d["speed_mps"].to_numpy(np.float64), heading, ids,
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
) -> Columns:
    """Table II features of one pedestrian at the times ``t0`` (shape (k,)), causally: one
    array of shape (k,) per column (plain arrays: this runs once per pedestrian and gap kind,
    where building a DataFrame would cost more than the features).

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
    next_id: npt.NDArray[np.object_] = np.asarray(np.where(
        has_next, np.asarray(veh.ids, dtype=object)[j] if veh.ids else None, None))
    wait = np.where(label == WAIT, t0 - track.wait_start[kk], 0.0)
    speed, _ = window_mean(track.t, track.speed, t0, params.speed_window_s,
                           params.speed_max_hold_s)
    ratio = gaze.ratio(t0, params)
    return {
        "av_distance_m": av_d,
        "av_speed_mps": av_v,
        "wait_time_s": wait,
        "gaze_ratio": ratio,
        "curb_distance_m": curb_distance(yp, road_half_width_m),
        "cw_distance_m": cw_distance(xp, yp, road_half_width_m),
        "ped_speed_mps": speed,
        "action_at_start": code_names(label),
        "next_vehicle_id": next_id,
        "ped_x_m": xp,
        "ped_y_m": yp,
        "_code": label,
    }


def evaluated_mask(codes: npt.ArrayLike, x_m: npt.ArrayLike, decision_zone_m: float
                   ) -> npt.NDArray[np.bool_]:
    """Gaps are evaluated in wait, or in approach inside the decision zone |x| < D."""
    c = np.asarray(codes)
    return (c == WAIT) | ((c == APPROACH) & (np.abs(np.asarray(x_m)) < decision_zone_m))


def zone_entries(track: PedTrack, decision_zone_m: float, max_stale_s: float) -> FloatArray:
    """Times (s) at which the pedestrian is seen coming into the evaluated states: a sample
    in wait or in approach inside the zone (smoothed x) whose previous sample, at most
    ``max_stale_s`` earlier, was neither, and was outside the zone (|x| >= D) or before the
    pedestrian's first crossing (no cross label yet: a pedestrian arriving, whose track
    begins walking towards the road). After a crossing, turning, setting off or changing
    state inside the zone (the walk back from the ball box, a step back from the road to
    wait) is no entry. A track that starts in those states has no entry."""
    ev = evaluated_mask(track.label, track.xf, decision_zone_m)
    arriving = np.cumsum(track.label == CROSS) == 0
    came_in = ~ev & ((np.abs(track.xf) >= decision_zone_m) | arriving)
    seen = np.r_[False, came_in[:-1] & (np.diff(track.t) <= max_stale_s)]
    return track.t[ev & seen]


@dataclass
class Crossings:
    """One pedestrian's crossings sorted by start: start times (s), ids, completed flags."""

    starts_s: FloatArray
    ids: npt.NDArray[np.int64]
    completed: npt.NDArray[np.bool_]

    def outcome(self, eval_s: FloatArray, next_pass_s: FloatArray) -> Columns:
        """``accepted``, ``crossing_id`` (float, NaN: none) and ``crossing_delay_s`` of gaps
        evaluated at ``eval_s`` whose next passing is at ``next_pass_s`` (NaN: none), shapes
        (k,): the next crossing starting at or after ``eval_s``; accepted when it is
        completed and starts before the next passing."""
        n = len(self.starts_s)
        c = np.searchsorted(self.starts_s, eval_s, side="left")
        has_c = c < n
        cc = np.minimum(c, max(n - 1, 0))
        c_start = np.where(has_c, self.starts_s[cc] if n else np.nan, np.nan)
        c_done = has_c & (self.completed[cc] if n else False)
        accepted = c_done & ((c_start < next_pass_s) | np.isnan(next_pass_s))
        ids = np.where(has_c, self.ids[cc] if n else 0, 0).astype(np.float64)
        ids[~has_c] = np.nan
        return {"accepted": accepted, "crossing_id": ids,
                "crossing_delay_s": np.where(accepted, c_start - eval_s, np.nan)}


@dataclass
class Passings:
    """A pedestrian's passing events (see :func:`passing_events`), each of shape (k,)."""

    times: FloatArray
    vids: npt.NDArray[np.object_]
    instants: FloatArray


@dataclass
class Road:
    """The session's road: half width and decision zone half length (m)."""

    half_width_m: float
    decision_zone_m: float


def _take(values: npt.NDArray[Any], idx: npt.NDArray[np.int64], ok: npt.NDArray[np.bool_],
          fill: Any) -> npt.NDArray[Any]:
    """``values[idx]`` where ``ok``, else ``fill`` (``values`` may be empty)."""
    out = np.full(len(idx), fill, dtype=object if values.dtype == object else np.float64)
    out[ok] = values[idx[ok]]
    return out


@dataclass(frozen=True)
class _Pedestrian:
    """What the gaps of one pedestrian are computed from: the track, the session's vehicles,
    gaze and road, the parameters, the pedestrian's crossings and the vehicles passing it."""

    track: PedTrack
    veh: Vehicles
    gaze: Gaze
    params: GapParams
    road: Road
    crossings: Crossings
    passings: Passings


def _gap_rows(ped: _Pedestrian, at: npt.NDArray[np.int64], eval_s: FloatArray,
              kind: str) -> Columns:
    """Columns of the gaps opened by passing ``at`` (shape (k,); -1: before any passing
    seen), evaluated at ``eval_s``; ``kind`` is their ``evaluated_at``."""
    track, p = ped.track, ped.passings
    opened = at >= 0
    nxt = at + 1
    has_next = nxt < len(p.times)
    feats = gap_features(track, ped.veh, ped.gaze, eval_s, ped.road.half_width_m, ped.params,
                         p.vids[at] if kind == "gap_start" else None)
    # outcomes from the moment the gap opened for the pedestrian (pass instant / entry)
    ref = p.instants[at] if kind == "gap_start" else eval_s
    res = ped.crossings.outcome(ref, _take(p.instants, nxt, has_next, np.nan))
    n = len(eval_s)
    return {
        "pedestrian_id": np.full(n, track.pedestrian_id, dtype=object),
        "gap_start_s": np.asarray(eval_s, dtype=np.float64),
        "pass_time_s": _take(p.instants, at, opened, np.nan),
        **feats,
        "accepted": res["accepted"],
        "gap_end_s": _take(p.times, nxt, has_next, np.nan),
        "opening_vehicle_id": _take(p.vids, at, opened, None),
        "closing_vehicle_id": _take(p.vids, nxt, has_next, None),
        "crossing_id": res["crossing_id"],
        "crossing_delay_s": res["crossing_delay_s"],
        "evaluated_at": np.full(n, kind, dtype=object),
    }


def _select(parts: list[tuple[Columns, npt.NDArray[np.bool_]]]) -> Columns:
    """The rows ``mask`` of each part, concatenated column by column."""
    return {c: np.concatenate([cols[c][mask] for cols, mask in parts]) for c in parts[0][0]}


def _gaps_frame(cols: Columns) -> pd.DataFrame:
    """One pedestrian's gap columns as a frame sorted by ``gap_start_s`` (stable), without
    the internal ``_code``; ``crossing_id`` as nullable integers."""
    order = np.argsort(cols["gap_start_s"], kind="stable")
    data: dict[str, Any] = {c: v[order] for c, v in cols.items() if c != "_code"}
    cid = data["crossing_id"]
    ids = pd.array(np.where(np.isnan(cid), 0, cid).astype(np.int64), dtype="Int64")
    ids[np.isnan(cid)] = pd.NA
    data["crossing_id"] = ids
    return pd.DataFrame(data)


@dataclass
class GapCounts:
    """One pedestrian's counts for the run report."""

    passing_events: int
    without_next_vehicle: int  # evaluated gaps with no vehicle approaching
    entries_without_traffic: int  # zone entries with no vehicle passed or approaching


def pedestrian_gaps(track: PedTrack, veh: Vehicles, gaze: Gaze, road: Road,
                    params: GapParams, crossings: Crossings
                    ) -> tuple[pd.DataFrame, GapCounts]:
    """Evaluated gaps of one pedestrian (sorted by ``gap_start_s``) and its counts.

    A gap is evaluated at its start (``evaluated_at = "gap_start"``) when the pedestrian is
    then in an evaluated state (:func:`evaluated_mask`); a gap whose start was not evaluated
    is evaluated at the first zone entry (:func:`zone_entries`) while it runs
    (``"zone_entry"``: ``gap_start_s`` is the entry time, the features are those at that
    instant, and ``pass_time_s`` the instant its opening vehicle passed, NaN when none was
    seen). An entry with no vehicle seen at all (none passed, none approaching) has no gap:
    it is counted, not written.
    """
    times, vids, instants = passing_events(track, veh, params.max_stale_s)
    ped = _Pedestrian(track, veh, gaze, params, road, crossings,
                      Passings(times, vids, instants))
    rows = _gap_rows(ped, np.arange(len(times)), times, "gap_start")
    at_start = evaluated_mask(rows["_code"], rows["ped_x_m"], road.decision_zone_m)
    # the gap running at each zone entry (-1: none seen yet), once per gap, unless its
    # start was evaluated
    entries = zone_entries(track, road.decision_zone_m, params.max_stale_s)
    running = np.searchsorted(instants, entries, side="right") - 1
    fresh = (running < 0) | ~np.r_[at_start, False][running]
    first = np.unique(running[fresh], return_index=True)[1]
    entry_rows = _gap_rows(ped, running[fresh][first], entries[fresh][first], "zone_entry")
    # no vehicle passed before and none approaching: no traffic, so no gap to evaluate
    traffic = (pd.notna(entry_rows["opening_vehicle_id"])
               | pd.notna(entry_rows["av_distance_m"]))
    out = _select([(rows, at_start), (entry_rows, traffic)])
    no_next = np.isnan(out["av_distance_m"].astype(np.float64))
    if params.require_next_vehicle:
        out = _select([(out, ~no_next)])
    return _gaps_frame(out), GapCounts(len(times), int(no_next.sum()),
                                       int((~traffic).sum()))
