"""Crossings: one row per crossing of the road, with speeds and the accepted gap.

A crossing is a run of ``cross`` labels; runs separated only by samples on the road (a
pedestrian pausing mid-road) are one crossing. It **starts** at the onset of its first cross
run (when the guards first gave cross, ``min_duration_s`` before the label switched) and
**ends** at the onset of the state after it. A crossing from standing is refined post hoc on
the lateral position, since the guards' onset lags the motion by part of the velocity window:
it starts where a line fitted to y over the first 0.5 s after the onset meets the median y of
the wait (its samples in [onset - 1.2 s, onset - 0.3 s]), at most 0.6 s before the onset. It
is **completed** when the pedestrian ends on the other side of the road centre line than it
started; others (turning back, or the log ending mid-road) are counted in the run report and
not written as crossings.

Columns (see :data:`pedcli.tables.CROSSINGS`):

- ``direction``: +1 when crossing towards +y, -1 towards -y.
- ``wait_time_s``: start minus the start of the wait just before (0 when the pedestrian
  crossed straight from approach).
- ``sidewalk_speed_before_mps`` / ``_after_mps``: time-weighted mean causal speed over the
  approach run just before / the walk-away run just after, counting samples faster than the
  guards' ``move_speed_mps`` only (standing and turning are not walking).
- ``crossing_speed_mps``: straight-line distance between the points where the pedestrian
  stepped onto and off the road, divided by the time between them.
- ``start_speed_mps`` (the paper's v_start): displacement over the first
  ``start_speed_window_s`` (1 s) after the crossing start divided by that time.
- ``road_entry_s`` / ``road_exit_s``: when |y| passes the road edge (linear interpolation
  between the two samples either side).
- ``accepted_gap_s`` (Yannis et al.'s measure): from ``road_entry_s`` to the next time a
  vehicle passes the pedestrian's longitudinal position (``gap_vehicle_id``). When that
  vehicle stopped (speed below ``stop_speed_mps``) in between, ``vehicle_stopped`` is True
  and the gap is still the time until it passed (finite, flagged: exclude it when comparing
  with studies of non-yielding traffic). No vehicle passing before the log ends: NaN.

Crossing rows are post-hoc summaries: they may use samples after the crossing start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from pedcli.features.gaps import Vehicles
from pedcli.features.guards import APPROACH, CROSS, WAIT, WALKAWAY
from pedcli.features.kinematics import hold_durations
from pedcli.features.params import FeatureParams
from pedcli.features.track import PedTrack, runs

FloatArray = npt.NDArray[np.float64]


def crossing_segments(track: PedTrack, road_half_width_m: float) -> list[tuple[int, int]]:
    """[first, last] sample indices of each crossing (merged cross runs), in time order."""
    starts, ends = runs(track.label)
    segs: list[tuple[int, int]] = []
    on_road = np.abs(track.y) < road_half_width_m
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        if track.label[a] != CROSS:
            continue
        if segs:
            pa, pb = segs[-1]
            if on_road[pb + 1:a].all() and pb + 1 <= a:
                segs[-1] = (pa, b - 1)
                continue
        segs.append((a, b - 1))
    return segs


def _cross_edge(t: FloatArray, d: FloatArray, i: int) -> float:
    """Time where d (|y| - half) changes sign between samples i-1 and i, interpolated."""
    if i <= 0:
        return float(t[0])
    d0, d1 = d[i - 1], d[i]
    if d0 == d1:
        return float(t[i])
    f = d0 / (d0 - d1)
    return float(t[i - 1] + np.clip(f, 0.0, 1.0) * (t[i] - t[i - 1]))


def _kink_time(t: FloatArray, y: FloatArray, steady: tuple[float, float],
               moving: tuple[float, float], lo: float, hi: float) -> float:
    """Where a line fitted to y over the ``moving`` interval meets the median of y over the
    ``steady`` interval (the moment lateral motion began or ended); NaN when either interval
    holds fewer than 3 samples or the line is flat. The result is clipped to [lo, hi]."""
    s = (t >= steady[0]) & (t <= steady[1])
    m = (t >= moving[0]) & (t <= moving[1])
    if s.sum() < 3 or m.sum() < 3:
        return float("nan")
    slope, icpt = np.polyfit(t[m], y[m], 1)
    if abs(slope) < 1e-6:
        return float("nan")
    return float(np.clip((np.median(y[s]) - icpt) / slope, lo, hi))


def _interp_pos(track: PedTrack, when: float) -> tuple[float, float]:
    return (float(np.interp(when, track.t, track.x)), float(np.interp(when, track.t, track.y)))


def _mean_walking_speed(track: PedTrack, lo: int, hi: int, min_speed: float,
                        max_hold_s: float) -> float:
    """Time-weighted mean speed over samples [lo, hi) faster than ``min_speed``."""
    if hi <= lo:
        return float("nan")
    sp = track.speed[lo:hi]
    w = hold_durations(track.t[lo:hi], max_hold_s) * (sp > min_speed)
    return float(np.sum(sp * w) / np.sum(w)) if np.sum(w) > 0 else float("nan")


@dataclass(frozen=True)
class _Runs:
    """The label runs of a track: ``starts``/``ends`` sample ranges, ``of`` each sample's run."""

    starts: npt.NDArray[np.intp]
    ends: npt.NDArray[np.intp]
    of: npt.NDArray[np.intp]

    @classmethod
    def of_track(cls, track: PedTrack) -> _Runs:
        starts, ends = runs(track.label)
        return cls(starts, ends, np.repeat(np.arange(len(starts)), ends - starts))


def _crossing_start(track: PedTrack, r: _Runs, first: int) -> float:
    """Start (s) of the crossing whose first sample is ``first``. From standing, refined on the
    lateral position, where the steady y of the wait meets the crossing line (post hoc; the
    guards' onset lags the motion by part of the velocity window); from walking, the onset."""
    start_s = float(track.onset[first])
    r_prev = int(r.of[first]) - 1
    if r_prev >= 0 and track.label[r.starts[r_prev]] == WAIT:
        on = start_s
        lo = max(float(track.onset[r.starts[r_prev]]) + 0.1, on - 1.2)
        k = _kink_time(track.t, track.y, (lo, on - 0.3), (on, on + 0.5), on - 0.6, on)
        start_s = k if np.isfinite(k) else on
    return start_s


def _on_road(track: PedTrack, d_edge: FloatArray, i0: int, nxt: int
             ) -> tuple[float, float, float]:
    """Road entry and exit times (s; NaN when not seen on the road) of the crossing over
    samples ``i0..nxt`` and the crossing speed between them (m/s; straight line)."""
    t, n = track.t, len(track.t)
    road = np.flatnonzero(d_edge[i0:nxt + 1] < 0.0) + i0
    if len(road):
        entry = _cross_edge(t, d_edge, int(road[0]))
        exit_ = _cross_edge(t, d_edge, int(road[-1]) + 1) if road[-1] + 1 < n else np.nan
    else:  # sampled too sparsely to see it on the road
        entry = exit_ = float("nan")
    if np.isfinite(entry) and np.isfinite(exit_) and exit_ > entry:
        (ax, ay), (bx, by) = _interp_pos(track, entry), _interp_pos(track, exit_)
        return entry, exit_, float(np.hypot(bx - ax, by - ay) / (exit_ - entry))
    return entry, exit_, float("nan")


def _start_speed(track: PedTrack, start_s: float, window_s: float) -> float:
    """Mean speed (m/s, straight line) over the first ``window_s`` of the crossing."""
    s_end = min(start_s + window_s, float(track.t[-1]))
    if s_end > start_s:
        (ax, ay), (bx, by) = _interp_pos(track, start_s), _interp_pos(track, s_end)
        return float(np.hypot(bx - ax, by - ay) / (s_end - start_s))
    return float("nan")


def _around(track: PedTrack, r: _Runs, first: int, nxt: int, start_s: float,
            params: FeatureParams) -> tuple[float, float, float]:
    """The wait before the crossing (s; NaN when the track starts crossing) and the mean
    sidewalk speeds (m/s) of the approach before it and the walk-away after it."""
    g = params.gaps
    r_before = int(r.of[first]) - 1
    wait_time = 0.0
    approach_run = r_before
    if r_before >= 0 and track.label[r.starts[r_before]] == WAIT:
        ws = track.wait_start[r.starts[r_before]]
        wait_time = start_s - float(ws)
        approach_run = r_before - 1
        # skip the runs inside this wait (earlier waits merged into it, shuffles)
        while approach_run >= 0 and track.onset[r.starts[approach_run]] >= ws:
            approach_run -= 1
    if r_before < 0:
        wait_time = float("nan")
    before = float("nan")
    if approach_run >= 0 and track.label[r.starts[approach_run]] == APPROACH:
        before = _mean_walking_speed(track, int(r.starts[approach_run]),
                                     int(r.ends[approach_run]),
                                     params.guards.move_speed_mps, g.speed_max_hold_s)
    after = float("nan")
    if nxt < len(track.t) and track.label[nxt] == WALKAWAY:
        k = int(r.of[nxt])
        after = _mean_walking_speed(track, int(r.starts[k]), int(r.ends[k]),
                                    params.guards.move_speed_mps, g.speed_max_hold_s)
    return wait_time, before, after


def _accepted_gap(entry: float, veh: Vehicles, passing_times: FloatArray,
                  passing_vids: npt.NDArray[np.object_], stop_speed_mps: float
                  ) -> tuple[float, str | None, bool | None]:
    """Yannis et al.: road entry to the next vehicle passing the pedestrian (s), that
    vehicle's id and whether it went slower than ``stop_speed_mps`` in between."""
    if not np.isfinite(entry):
        return float("nan"), None, None
    p = int(np.searchsorted(passing_times, entry, side="left"))
    if p >= len(passing_times):
        return float("nan"), None, None
    gap_vid = str(passing_vids[p])
    a, b = veh.bounds[veh.ids.index(gap_vid)]
    vt, vs = veh.t[a:b], veh.speed[a:b]
    between = (vt >= entry) & (vt <= passing_times[p])
    return (float(passing_times[p] - entry), gap_vid,
            bool((vs[between] < stop_speed_mps).any()))


def pedestrian_crossings(
    track: PedTrack, veh: Vehicles, road_half_width_m: float, params: FeatureParams,
    passing_times: FloatArray, passing_vids: npt.NDArray[np.object_],
) -> tuple[pd.DataFrame, int]:
    """Completed crossings of one pedestrian (a DataFrame without the session columns,
    ``crossing_id`` numbered 1.. per pedestrian), and the number of incomplete ones."""
    t = track.t
    n = len(t)
    d_edge = np.abs(track.y) - road_half_width_m
    r = _Runs.of_track(track)
    rows: list[dict[str, object]] = []
    incomplete = 0
    for first, last in crossing_segments(track, road_half_width_m):
        nxt = last + 1
        complete_log = nxt < n
        end_s = float(track.onset[nxt]) if complete_log else float(t[last])
        start_s = _crossing_start(track, r, first)
        i0 = int(np.searchsorted(t, start_s, side="left"))
        y0, y1 = track.y[i0], track.y[min(nxt, n - 1)]
        if not complete_log or np.sign(y0) == np.sign(y1) or y0 == 0.0:
            incomplete += 1
            continue
        entry, exit_, cross_speed = _on_road(track, d_edge, i0, nxt)
        wait_time, before, after = _around(track, r, first, nxt, start_s, params)
        gap_s, gap_vid, stopped = _accepted_gap(entry, veh, passing_times, passing_vids,
                                                params.gaps.stop_speed_mps)
        rows.append({
            "pedestrian_id": track.pedestrian_id,
            "crossing_id": len(rows) + 1,
            "start_s": start_s, "end_s": end_s,
            "direction": 1 if y1 > y0 else -1,
            "wait_time_s": wait_time,
            "sidewalk_speed_before_mps": before,
            "sidewalk_speed_after_mps": after,
            "crossing_speed_mps": cross_speed,
            "start_speed_mps": _start_speed(track, start_s, params.gaps.start_speed_window_s),
            "accepted_gap_s": gap_s,
            "gap_vehicle_id": gap_vid,
            "vehicle_stopped": stopped,
            "road_entry_s": entry,
            "road_exit_s": exit_,
        })
    return pd.DataFrame(rows), incomplete


def number_in_session(crossings: pd.DataFrame, gaps: pd.DataFrame
                      ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Renumber ``crossing_id`` 1.. across a session's pedestrians in order of start time
    (ties: pedestrian id), in the crossings and the gaps of that session (each as
    :func:`pedestrian_crossings` / ``pedestrian_gaps`` numbered them, per pedestrian); so
    (participant, session, crossing_id) identifies a crossing. Null gap ids stay null."""
    if not len(crossings):
        return crossings, gaps
    order = crossings.sort_values(["start_s", "pedestrian_id"], kind="stable")
    new_id = pd.Series(np.arange(1, len(order) + 1), index=pd.MultiIndex.from_frame(
        order[["pedestrian_id", "crossing_id"]]))
    cro = crossings.copy()
    cro["crossing_id"] = new_id.reindex(pd.MultiIndex.from_frame(
        cro[["pedestrian_id", "crossing_id"]])).to_numpy()
    gap = gaps.copy()
    if len(gap):
        key = pd.MultiIndex.from_arrays([gap["pedestrian_id"],
                                         gap["crossing_id"].astype("Int64")])
        gap["crossing_id"] = pd.array(new_id.reindex(key).to_numpy(), dtype="Int64")
    return cro, gap
