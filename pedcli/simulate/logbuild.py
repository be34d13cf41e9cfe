"""A finished session's log: the sensor streams sampled from its recordings, in the world
frame, the truth topics, and a summary.

Sensor draws come from the session's sensor generator in a fixed order (rates, tracker,
vehicle log, eye tracker), so the bytes depend only on the session's seed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from pedcli.io.log_writer import SessionLog
from pedcli.simulate.recorder import Recorder
from pedcli.simulate.scenario import Geometry, make_scene, to_world
from pedcli.simulate.sensors import GazeProcess, sample_gaze, sample_times

if TYPE_CHECKING:
    from pedcli.simulate.session import SessionRun

GAP_COLUMNS = ["gap_start_s", "accepted", "vehicle_id", "p_accept", "av_distance_m",
               "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m", "cw_distance_m",
               "ped_speed_mps"]


def tracker_frame(rng: np.random.Generator, rec: Recorder, pid: str, t_end: float,
                  rate_hz: float, sens: dict[str, Any]) -> pd.DataFrame:
    """Position-tracker samples (world frame): jittered times, dropped samples, noise, and
    positions logged at the tracker's resolution (``tracker_resolution_m``; 0: none)."""
    tp = sample_times(rng, t_end, rate_hz, sens["tracker_jitter_sd_s"], sens["tracker_drop_prob"])
    rt, rx, ry = rec.pedestrian()
    px = np.interp(tp, rt, rx) + rng.normal(0.0, sens["tracker_noise_sd_m"], len(tp))
    py = np.interp(tp, rt, ry) + rng.normal(0.0, sens["tracker_noise_sd_m"], len(tp))
    wx, wy = to_world(px, py)
    res = float(sens["tracker_resolution_m"])
    if res > 0:
        wx, wy = np.round(wx / res) * res, np.round(wy / res) * res
    return pd.DataFrame({"t_s": np.round(tp, 6), "pedestrian_id": pid,
                         "x": np.round(wx, 4), "y": np.round(wy, 4)})


def vehicle_frame(rng: np.random.Generator, rec: Recorder, t_end: float, rate_hz: float,
                  sens: dict[str, Any], geo: Geometry) -> pd.DataFrame:
    """The vehicle log: every vehicle present at each engine frame (world frame)."""
    tv = sample_times(rng, t_end, rate_hz, sens["vehicle_jitter_sd_s"],
                      sens["vehicle_drop_prob"])
    track = rec.vehicles()
    order = np.lexsort((track.t, track.index))
    vt, vi, vx, vv = track.t[order], track.index[order], track.x[order], track.v[order]
    bounds = np.searchsorted(vi, np.arange(len(track.names) + 1))
    parts = []
    for j in range(len(track.names)):
        a, b = bounds[j], bounds[j + 1]
        if b - a < 2:
            continue
        sel = tv[(tv >= vt[a]) & (tv <= vt[b - 1])]
        if len(sel) == 0:
            continue
        x = np.interp(sel, vt[a:b], vx[a:b])
        v = np.interp(sel, vt[a:b], vv[a:b])
        y = np.full(len(sel), geo.lane_center_y(track.lanes[j]))
        parts.append(pd.DataFrame({"t_s": sel, "j": j, "x": x, "y": y, "speed_mps": v}))
    vdf = pd.concat(parts, ignore_index=True).sort_values(["t_s", "j"], kind="stable")
    wx, wy = to_world(vdf["x"].to_numpy(), vdf["y"].to_numpy())
    names = np.asarray(track.names, dtype=object)
    lanes = np.asarray(track.lanes, dtype=np.int64)
    jj = vdf["j"].to_numpy()
    return pd.DataFrame({"t_s": np.round(vdf["t_s"].to_numpy(), 6), "vehicle_id": names[jj],
                         "x": np.round(wx, 4), "y": np.round(wy, 4),
                         "speed_mps": np.round(vdf["speed_mps"].to_numpy(), 4),
                         "lane": lanes[jj]})


def gaze_frame(rng: np.random.Generator, gaze: GazeProcess, t_end: float, rate_hz: float,
               sens: dict[str, Any]) -> pd.DataFrame:
    """Eye-tracker samples of the fixation process (blinks, jitter, drops)."""
    te = sample_times(rng, t_end, rate_hz, sens["eye_jitter_sd_s"], sens["eye_drop_prob"])
    kinds, ids, conf = sample_gaze(rng, gaze, te, sens["gaze"])
    return pd.DataFrame({"t_s": np.round(te, 6), "target_kind": kinds, "target_id": ids,
                         "confidence": conf})


def truth_frames(pid: str, events: list[tuple[float, str]],
                 gaps: list[dict[str, Any]]) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``/truth/action`` and ``/truth/gap`` tables (the gaps evaluated at their start), and
    all gap records (with the state, the latent decision and ``evaluated_at``)."""
    actions = pd.DataFrame({"t_s": [round(e[0], 6) for e in events],
                            "pedestrian_id": pid, "action": [e[1] for e in events]})
    gdf = pd.DataFrame(gaps, columns=[*GAP_COLUMNS, "state", "crossing", "decided",
                                      "evaluated_at", "aborted"])
    truth_gaps = gdf.loc[gdf["evaluated_at"] == "gap_start", GAP_COLUMNS].reset_index(drop=True)
    truth_gaps.insert(0, "pedestrian_id", pid)
    for c in GAP_COLUMNS:
        if c not in ("accepted", "vehicle_id"):
            truth_gaps[c] = truth_gaps[c].astype(np.float64).round(6)
    truth_gaps["accepted"] = truth_gaps["accepted"].astype(bool)
    return actions, truth_gaps, gdf


def tracker_samples(run: SessionRun) -> tuple[float, float, pd.DataFrame]:
    """The session's tracker and eye-tracker rates (Hz) and its position-tracker samples:
    the first draws of the session's sensor generator."""
    spec, sens, rng = run.spec, run.params["sensors"], run.sensor_rng
    tr_rate = spec.tracker_rate_hz or float(rng.uniform(*sens["tracker_rate_hz_range"]))
    eye_rate = spec.eye_rate_hz or float(rng.uniform(*sens["eye_rate_hz_range"]))
    frame = tracker_frame(rng, run.recorder, spec.participant_id, run.t_end, tr_rate, sens)
    return tr_rate, eye_rate, frame


def build_log(run: SessionRun) -> tuple[SessionLog, dict[str, Any]]:
    """The session's log (world frame) and its summary, from a finished run."""
    spec, sens, rng = run.spec, run.params["sensors"], run.sensor_rng
    pid, t_end, w = spec.participant_id, run.t_end, run.walker
    scene = make_scene(pid, spec.condition, run.geo)
    tr_rate, eye_rate, pedestrians = tracker_samples(run)
    veh_rate = spec.vehicle_rate_hz or float(sens["vehicle_rate_hz"])
    vehicles = vehicle_frame(rng, run.recorder, t_end, veh_rate, sens, run.geo)
    gaze_df = gaze_frame(rng, run.gaze, t_end, eye_rate, sens)
    actions, truth_gaps, gdf = truth_frames(pid, w.events, w.gaps)
    log = SessionLog(scene=scene, pedestrians=pedestrians, vehicles=vehicles, gaze=gaze_df,
                     truth_actions=actions, truth_gaps=truth_gaps)
    stats = run.fleet.stats
    summary = {
        "session_id": scene.session_id, "participant_id": pid, "condition": spec.condition,
        "duration_s": t_end, "crossings": len(w.crossings),
        "gaps": len(truth_gaps), "accepted": int(truth_gaps["accepted"].sum()),
        "gaps_at_zone_entry": len(gdf) - len(truth_gaps),
        "vehicles": len(run.recorder.veh_names), "conflicts": stats.conflicts,
        "queue_clamps": stats.queue_clamps, "blocked_spawns": stats.blocked_spawns,
        "tracker_rate_hz": tr_rate, "eye_rate_hz": eye_rate, "vehicle_rate_hz": veh_rate,
        "wait_times_s": [c["wait_s"] for c in w.crossings],
        "latent_decisions_disagreeing": int((gdf["decided"] != gdf["accepted"]).sum())
        if len(gdf) else 0,
        "aborts": len(w.aborts),
        "aborts_detail": [{"crossing": a["crossing"], "start_s": round(a["start_s"], 6),
                           "end_s": round(a["end_s"], 6), "depth_m": round(a["depth_m"], 6),
                           "dwell_s": round(a["dwell_s"], 6)} for a in w.aborts],
        "spawn_times_s": run.traffic.spawn_times,
    }
    return log, summary
