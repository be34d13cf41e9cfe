"""Run simulated sessions and studies: the joint pedestrian-vehicle loop and the logs.

One session = one participant in one driving condition. The loop advances the pedestrian,
the vehicles and the gaze process in steps of ``task.dt_s`` (50 ms) in the crosswalk frame;
gap starts are found between steps by linear interpolation of (vehicle x - pedestrian x);
the streams are then sampled by the sensors and mapped to the world frame.

Truth definitions (DESIGN.md "Gaps and features"):

- a **gap starts** when a vehicle's front x passes the pedestrian's x (x_vehicle - x_ped
  goes from < 0 to >= 0); the gap ends at the next such pass of any vehicle;
- it is **evaluated** when at its start the pedestrian is in ``wait`` or in ``approach`` with
  |x| < decision zone (3 m); it is **accepted** when the pedestrian's ``cross`` starts before
  it ends;
- its features are those at the gap start: ``av_distance_m``/``av_speed_mps`` of the next
  approaching vehicle = the nearest vehicle, in either lane, whose front is behind the
  pedestrian's x (longitudinal distance, m; speed, m/s); ``wait_time_s`` since the
  current wait began (0 while approaching); ``gaze_ratio`` = share of the previous 1 s
  fixating a vehicle; ``curb_distance_m`` = |y| - road half width (negative on the road);
  ``cw_distance_m`` = |x| (distance to the crosswalk centre line); ``ped_speed_mps`` = mean
  speed over the previous 1 s. ``vehicle_id`` is that next approaching vehicle.
- ``/truth/action`` messages are events: the action holds from the message's time on.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pedcli import __version__
from pedcli.errors import ParameterError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.jsonio import write_json
from pedcli.io.log_writer import SessionLog, write_csv_session, write_mcap_session
from pedcli.parallel import map_tasks
from pedcli.simulate import pedestrian as ped
from pedcli.simulate.decision import LatentModel, load_params
from pedcli.simulate.scenario import CONDITIONS, GEOMETRY, make_scene, to_world
from pedcli.simulate.sensors import GazeProcess, sample_gaze, sample_times
from pedcli.simulate.vehicles import BEHAVIOURS, Fleet, Vehicle

CONDITION_INDEX = {c: i for i, c in enumerate(CONDITIONS)}
SUMMARY_FILE = "simulation.json"
PARAMS_FILE = "params.json"


@dataclass(frozen=True)
class SessionSpec:
    """What to simulate: participant (1-based index), condition, study seed, options."""

    participant: int
    condition: str
    seed: int
    n_participants: int = 30
    crossings: int | None = None
    tracker_rate_hz: float | None = None
    eye_rate_hz: float | None = None
    vehicle_rate_hz: float | None = None
    params_path: str | None = None

    @property
    def participant_id(self) -> str:
        width = max(2, len(str(self.n_participants)))
        return f"p{self.participant:0{width}d}"


@dataclass
class SessionResult:
    """A simulated session: its log and a summary of what happened."""

    log: SessionLog
    summary: dict[str, Any] = field(default_factory=dict)


def _time_to_reach(dist: float, v: float, amax: float, vmax: float) -> float:
    """Time (s) to drive ``dist`` from speed ``v`` accelerating at ``amax`` up to ``vmax``."""
    if dist <= 0:
        return 0.0
    t_acc = max(vmax - v, 0.0) / amax
    d_acc = v * t_acc + 0.5 * amax * t_acc * t_acc
    if d_acc >= dist:
        return (-v + math.sqrt(v * v + 2 * amax * dist)) / amax
    return t_acc + (dist - d_acc) / vmax


def _hurry_speed(vehicles: list[Vehicle], pos: tuple[float, float], lane_width_m: float,
                 v_max: float) -> float:
    """Crossing speed needed to clear each approaching vehicle's lane before it arrives at
    its current speed (capped at ``v_max``; 0 when no vehicle arrives within 6 s)."""
    need = 0.0
    for w in vehicles:
        d = pos[0] - w.x
        if d <= 0 or w.v < 0.5:
            continue
        t_arr = d / w.v
        if t_arr > 6.0:
            continue
        far_edge = abs(GEOMETRY.lane_center_y(w.lane) - pos[1]) + lane_width_m / 2.0
        need = max(need, far_edge / max(t_arr, 0.3))
    return min(need, v_max)


def _rngs(seed: int, participant: int, condition: str) -> tuple[np.random.Generator, ...]:
    """Independent generators: participant traits (shared by the participant's sessions),
    and per session: traffic, pedestrian/decisions, gaze, sensors."""
    traits = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(participant, 0)))
    ss = np.random.SeedSequence(seed, spawn_key=(participant, 1 + CONDITION_INDEX[condition]))
    return (traits, *[np.random.default_rng(s) for s in ss.spawn(4)])


def simulate_session(spec: SessionSpec, params: dict[str, Any] | None = None) -> SessionResult:
    """Simulate one session and return its log (world frame) and a summary."""
    if spec.condition not in BEHAVIOURS:
        raise ParameterError(f"unknown condition {spec.condition!r}; expected one of "
                             f"{', '.join(CONDITIONS)}")
    P = params if params is not None else load_params(spec.params_path)
    pp, task, sens = P["pedestrian"], P["task"], P["sensors"]
    geo = GEOMETRY
    model = LatentModel.from_params(P)
    r_traits, r_traffic, r_ped, r_gaze, r_sens = _rngs(spec.seed, spec.participant,
                                                       spec.condition)
    traits = ped.draw_traits(r_traits, P, model.intercept_sd)
    beh = BEHAVIOURS[spec.condition]
    fleet = Fleet(beh, geo)
    gaze = GazeProcess(r_gaze, traits.gaze_vehicle_share, sens["gaze"])
    dt = float(task["dt_s"])
    n_cross = int(spec.crossings if spec.crossings is not None else task["crossings"])
    if n_cross < 1:
        raise ParameterError(f"crossings must be at least 1, found {n_cross}")
    acc, dec = float(pp["accel_mps2"]), float(pp["decel_mps2"])
    h = geo.half_width_m
    pid = spec.participant_id

    def side_speed() -> float:
        return float(np.clip(r_ped.normal(traits.sidewalk_speed_mps,
                                          pp["sidewalk_speed_within_sd_mps"]), 0.7, 2.6))

    def new_approach(k: int, start: tuple[float, float]) -> tuple[ped.Leg, int, int]:
        side = -1 if k % 2 == 0 else 1
        direction = 1 if k % 2 == 0 else -1
        x_wait = -direction * float(r_ped.uniform(*pp["wait_x_range_m"]))
        off = float(np.clip(r_ped.normal(traits.wait_offset_m, pp["wait_offset_within_sd_m"]),
                            0.05, 0.74))
        leg = ped.approach_leg(start, side, direction, traits, side_speed(), x_wait, off,
                               acc, dec, geo)
        return leg, side, direction

    # --- state ---------------------------------------------------------------------------
    k = 0
    start_pt = (-geo.ball_distance_m, -(h + traits.walk_offset_m))
    leg, side, direction = new_approach(k, start_pt)
    state = "approach"
    events: list[tuple[float, str]] = [(0.0, "approach")]
    wait_start = 0.0
    pending: float | None = None  # planned crossing start after an accepted decision
    open_gap: int | None = None
    gaps: list[dict[str, Any]] = []
    crossings: list[dict[str, Any]] = []
    speed_hist: deque[tuple[float, float]] = deque()
    pos = leg.position()
    t = -float(task["warmup_s"])
    next_spawn = t
    spawn_times: list[float] = []
    spawn_gaps = [float(s) for s in task["spawn_gaps_s"]]
    # recordings (t >= 0)
    rec_t: list[float] = []
    rec_px: list[float] = []
    rec_py: list[float] = []
    veh_t: list[float] = []
    veh_i: list[int] = []
    veh_x: list[float] = []
    veh_v: list[float] = []
    vehicles_seen: dict[str, int] = {}
    veh_lane: list[int] = []
    veh_name: list[str] = []
    t_end: float | None = None
    max_t = float(task["max_session_s"])

    def approaching_ids(xp: float) -> list[str]:
        up = [w for w in fleet.vehicles if w.x < xp]
        up.sort(key=lambda w: xp - w.x)
        return [w.vid for w in up]

    def record_vehicles(tt: float) -> None:
        for w in fleet.vehicles:
            j = vehicles_seen.get(w.vid)
            if j is None:
                j = len(veh_name)
                vehicles_seen[w.vid] = j
                veh_name.append(w.vid)
                veh_lane.append(w.lane)
            veh_t.append(tt)
            veh_i.append(j)
            veh_x.append(w.x)
            veh_v.append(w.v)

    while True:
        if t >= 0 and not rec_t:
            rec_t.append(t)
            rec_px.append(pos[0])
            rec_py.append(pos[1])
            record_vehicles(t)
        # (a) pedestrian transitions at time t
        if t >= 0:
            if state == "approach" and leg.done:
                if pending is not None and t >= pending - 1e-9:
                    state = "cross"
                else:
                    state = "wait"
                    wait_start = t
                    events.append((t, "wait"))
            if state == "wait" and pending is not None and t >= pending - 1e-9:
                state = "cross"
            if state == "cross" and leg.kind != "cross":
                v0 = leg.v
                wait_s = t - wait_start if events[-1][1] == "wait" else 0.0
                v_c = float(np.clip(r_ped.normal(traits.crossing_speed_mps,
                                                 pp["crossing_speed_within_sd_mps"]), 0.8, 3.2))
                v_c = max(v_c, _hurry_speed(fleet.vehicles, pos, geo.lane_width_m,
                                            float(pp["hurry_max_mps"])))
                drift = direction * float(r_ped.uniform(*pp["cross_drift_range_m"]))
                far = float(r_ped.uniform(*pp["far_offset_range_m"]))
                leg = ped.cross_leg(pos, side, drift, far, v0, v_c, acc, dec, geo)
                events.append((t, "cross"))
                crossings.append({"start_s": t, "wait_s": wait_s, "gap": open_gap})
                if open_gap is not None:
                    gaps[open_gap]["accepted"] = True
                pending = None
            elif state == "cross" and leg.done:
                state = "walkaway"
                crossings[-1]["end_s"] = t
                leg = ped.walkaway_leg(pos, -side, direction, traits, leg.v, side_speed(),
                                       acc, dec, geo)
                events.append((t, "walkaway"))
            elif state == "walkaway" and leg.done:
                k += 1
                if k >= n_cross:
                    t_end = t + float(task["end_pause_s"])
                    state = "done"
                else:
                    leg, side, direction = new_approach(k, pos)
                    state = "approach"
                    events.append((t, "approach"))
        if t_end is not None and t >= t_end:
            break
        if t > max_t:
            raise ParameterError(f"session {pid}-{spec.condition} did not finish within "
                                 f"{max_t:.0f} s of simulated time")
        # (b) spawn, move the pedestrian and the vehicles to t + dt
        while next_spawn <= t + 1e-9:
            fleet.spawn(next_spawn, int(r_traffic.integers(1, 3)))
            spawn_times.append(next_spawn)
            next_spawn += spawn_gaps[int(r_traffic.integers(0, len(spawn_gaps)))]
        prev_pos = pos
        prev_x = {w.vid: w.x for w in fleet.vehicles}
        if t >= 0 and state not in ("wait", "done"):
            leg.step(dt)
            pos = leg.position()
        fleet.step(dt, pos[0], pos[1])
        t_new = t + dt
        gaze_action = state if state != "done" else "walkaway"
        if t >= 0:
            gaze.update(t_new, gaze_action, approaching_ids(pos[0]))
            speed_hist.append((t_new, leg.v if state != "wait" else 0.0))
            while speed_hist and speed_hist[0][0] <= t_new - 1.0 - 1e-9:
                speed_hist.popleft()
        # (c) gap starts in (t, t + dt]
        if t >= 0:
            passes: list[tuple[float, Vehicle]] = []
            for w in fleet.vehicles:
                x0 = prev_x.get(w.vid)
                if x0 is None:
                    continue
                d0 = x0 - prev_pos[0]
                d1 = w.x - pos[0]
                if d0 < 0 <= d1:
                    f = -d0 / (d1 - d0) if d1 != d0 else 1.0
                    passes.append((t + f * dt, w))
            passes.sort(key=lambda pw: pw[0])
            for t_pass, w_pass in passes:
                f = (t_pass - t) / dt
                xp = prev_pos[0] + f * (pos[0] - prev_pos[0])
                yp = prev_pos[1] + f * (pos[1] - prev_pos[1])
                open_gap = None
                evaluated = state == "wait" or (state == "approach"
                                                and abs(xp) < geo.decision_zone_m)
                if not evaluated:
                    continue
                # next approaching vehicle at t_pass (interpolated positions)
                best: tuple[float, Vehicle, float] | None = None
                for w in fleet.vehicles:
                    if w is w_pass or w.vid not in prev_x:
                        continue
                    xv = prev_x[w.vid] + f * (w.x - prev_x[w.vid])
                    if xv < xp and (best is None or xv > best[0]):
                        best = (xv, w, w.v)
                if best is None:
                    continue  # no vehicle approaching: not a gap
                xv, w_next, v_next = best
                wait_s = (t_pass - wait_start) if state == "wait" else 0.0
                speeds = [s for tt, s in speed_hist if tt <= t_pass + 1e-9]
                feats = {
                    "av_distance_m": xp - xv,
                    "av_speed_mps": v_next,
                    "wait_time_s": wait_s,
                    "gaze_ratio": gaze.vehicle_ratio(t_pass),
                    "curb_distance_m": abs(yp) - h,
                    "cw_distance_m": abs(xp),
                    "ped_speed_mps": float(np.mean(speeds)) if speeds else 0.0,
                }
                p = model.p_accept(traits.intercept, **feats)
                u = float(r_ped.random())
                gaps.append({"gap_start_s": t_pass, "vehicle_id": w_next.vid, "p_accept": p,
                             "accepted": False, "decided": pending is None and u < p,
                             "state": state, "crossing": k, **feats})
                open_gap = len(gaps) - 1
                if pending is None and u < p:
                    # start early enough to clear the next vehicle's lane before it can
                    # arrive (at full acceleration), walking at the personal crossing speed
                    t_safe = 1e9
                    for w in fleet.vehicles:
                        if w is w_pass or w.vid not in prev_x:
                            continue
                        xv_w = prev_x[w.vid] + f * (w.x - prev_x[w.vid])
                        if xv_w >= xp:
                            continue
                        far_edge = (abs(geo.lane_center_y(w.lane) - yp)
                                    + geo.lane_width_m / 2.0)
                        t_w = (_time_to_reach(xp - xv_w, w.v, beh.max_accel_mps2,
                                              beh.full_speed_mps)
                               - far_edge / traits.crossing_speed_mps)
                        t_safe = min(t_safe, t_w)
                    pending = t_pass + model.delay(r_ped, t_safe)
                    if state == "approach":
                        arrive = t_pass + leg.remaining() / max(leg.v, 0.3)
                        if pending <= arrive:
                            leg.stop_at_end = False
        t = t_new
        if t >= 0:
            rec_t.append(t)
            rec_px.append(pos[0])
            rec_py.append(pos[1])
            record_vehicles(t)

    assert t_end is not None
    return _build_log(spec, P, traits, fleet, gaze, events, gaps, crossings, spawn_times,
                      np.asarray(rec_t), np.asarray(rec_px), np.asarray(rec_py),
                      np.asarray(veh_t), np.asarray(veh_i, dtype=np.int64),
                      np.asarray(veh_x), np.asarray(veh_v), veh_name, veh_lane, t_end, r_sens)


def _build_log(spec: SessionSpec, P: dict[str, Any], traits: ped.Traits, fleet: Fleet,
               gaze: GazeProcess, events: list[tuple[float, str]],
               gaps: list[dict[str, Any]], crossings: list[dict[str, Any]],
               spawn_times: list[float], rec_t: np.ndarray, rec_px: np.ndarray,
               rec_py: np.ndarray, veh_t: np.ndarray, veh_i: np.ndarray, veh_x: np.ndarray,
               veh_v: np.ndarray, veh_name: list[str], veh_lane: list[int], t_end: float,
               rng: np.random.Generator) -> SessionResult:
    sens = P["sensors"]
    geo = GEOMETRY
    pid = spec.participant_id
    scene = make_scene(pid, spec.condition, geo)
    tr_rate = spec.tracker_rate_hz or float(rng.uniform(*sens["tracker_rate_hz_range"]))
    eye_rate = spec.eye_rate_hz or float(rng.uniform(*sens["eye_rate_hz_range"]))
    veh_rate = spec.vehicle_rate_hz or float(sens["vehicle_rate_hz"])
    # pedestrian tracker
    tp = sample_times(rng, t_end, tr_rate, sens["tracker_jitter_sd_s"], sens["tracker_drop_prob"])
    px = np.interp(tp, rec_t, rec_px) + rng.normal(0.0, sens["tracker_noise_sd_m"], len(tp))
    py = np.interp(tp, rec_t, rec_py) + rng.normal(0.0, sens["tracker_noise_sd_m"], len(tp))
    wx, wy = to_world(px, py)
    pedestrians = pd.DataFrame({"t_s": np.round(tp, 6), "pedestrian_id": pid,
                                "x": np.round(wx, 4), "y": np.round(wy, 4)})
    # vehicle log: every vehicle present at each engine frame
    tv = sample_times(rng, t_end, veh_rate, sens["vehicle_jitter_sd_s"],
                      sens["vehicle_drop_prob"])
    parts = []
    order = np.lexsort((veh_t, veh_i))
    vt, vi, vx, vv = veh_t[order], veh_i[order], veh_x[order], veh_v[order]
    bounds = np.searchsorted(vi, np.arange(len(veh_name) + 1))
    for j in range(len(veh_name)):
        a, b = bounds[j], bounds[j + 1]
        if b - a < 2:
            continue
        sel = tv[(tv >= vt[a]) & (tv <= vt[b - 1])]
        if len(sel) == 0:
            continue
        x = np.interp(sel, vt[a:b], vx[a:b])
        v = np.interp(sel, vt[a:b], vv[a:b])
        y = np.full(len(sel), geo.lane_center_y(veh_lane[j]))
        parts.append(pd.DataFrame({"t_s": sel, "j": j, "x": x, "y": y, "speed_mps": v}))
    vdf = pd.concat(parts, ignore_index=True).sort_values(["t_s", "j"], kind="stable")
    wx, wy = to_world(vdf["x"].to_numpy(), vdf["y"].to_numpy())
    names = np.asarray(veh_name, dtype=object)
    lanes = np.asarray(veh_lane, dtype=np.int64)
    jj = vdf["j"].to_numpy()
    vehicles = pd.DataFrame({"t_s": np.round(vdf["t_s"].to_numpy(), 6), "vehicle_id": names[jj],
                             "x": np.round(wx, 4), "y": np.round(wy, 4),
                             "speed_mps": np.round(vdf["speed_mps"].to_numpy(), 4),
                             "lane": lanes[jj]})
    # eye tracker
    te = sample_times(rng, t_end, eye_rate, sens["eye_jitter_sd_s"], sens["eye_drop_prob"])
    kinds, ids, conf = sample_gaze(rng, gaze, te, sens["gaze"])
    gaze_df = pd.DataFrame({"t_s": np.round(te, 6), "target_kind": kinds, "target_id": ids,
                            "confidence": conf})
    # truth
    truth_actions = pd.DataFrame({"t_s": [round(e[0], 6) for e in events],
                                  "pedestrian_id": pid, "action": [e[1] for e in events]})
    cols = ["gap_start_s", "accepted", "vehicle_id", "p_accept", "av_distance_m",
            "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m", "cw_distance_m",
            "ped_speed_mps"]
    gdf = pd.DataFrame(gaps, columns=[*cols, "state", "crossing", "decided"])
    truth_gaps = gdf[cols].copy()
    truth_gaps.insert(0, "pedestrian_id", pid)
    for c in cols:
        if c not in ("accepted", "vehicle_id"):
            truth_gaps[c] = truth_gaps[c].astype(np.float64).round(6)
    truth_gaps["accepted"] = truth_gaps["accepted"].astype(bool)
    log = SessionLog(scene=scene, pedestrians=pedestrians, vehicles=vehicles, gaze=gaze_df,
                     truth_actions=truth_actions, truth_gaps=truth_gaps)
    summary = {
        "session_id": scene.session_id, "participant_id": pid, "condition": spec.condition,
        "duration_s": t_end, "crossings": len(crossings),
        "gaps": len(gaps), "accepted": int(truth_gaps["accepted"].sum()),
        "vehicles": len(veh_name), "conflicts": fleet.stats.conflicts,
        "queue_clamps": fleet.stats.queue_clamps, "blocked_spawns": fleet.stats.blocked_spawns,
        "tracker_rate_hz": tr_rate, "eye_rate_hz": eye_rate, "vehicle_rate_hz": veh_rate,
        "wait_times_s": [c["wait_s"] for c in crossings],
        "latent_decisions_disagreeing": int((gdf["decided"] != gdf["accepted"]).sum())
        if len(gdf) else 0,
        "spawn_times_s": spawn_times,
    }
    return SessionResult(log=log, summary=summary)


# --- studies -------------------------------------------------------------------------------

@dataclass(frozen=True)
class StudyTask:
    spec: SessionSpec
    out_dir: str
    fmt: str


def _run_task(task: StudyTask) -> dict[str, Any]:
    res = simulate_session(task.spec)
    out = Path(task.out_dir)
    sid = res.log.scene.session_id
    if task.fmt == "mcap":
        write_mcap_session(res.log, out / f"{sid}.mcap")
    else:
        write_csv_session(res.log, out / sid)
    s = dict(res.summary)
    s.pop("spawn_times_s", None)
    return s


def study_specs(n_participants: int, seed: int,
                conditions: Sequence[str] = CONDITIONS, **options: Any) -> list[SessionSpec]:
    """The sessions of a study: participants 1..N x conditions, in that order."""
    if n_participants < 1:
        raise ParameterError(f"--participants must be at least 1, found {n_participants}")
    bad = [c for c in conditions if c not in BEHAVIOURS]
    if bad:
        raise ParameterError(f"unknown condition(s) {', '.join(bad)}; expected "
                             f"{', '.join(CONDITIONS)}")
    return [SessionSpec(participant=p, condition=c, seed=seed, n_participants=n_participants,
                        **options)
            for p in range(1, n_participants + 1) for c in conditions]


def simulate_study(n_participants: int, seed: int, out_dir: str | Path, fmt: str = "mcap",
                   conditions: Sequence[str] = CONDITIONS, workers: int = 1,
                   on_done: Callable[[int], None] | None = None,
                   **options: Any) -> dict[str, Any]:
    """Simulate a study and write one MCAP file or CSV folder per session into ``out_dir``.

    Sessions are seeded from (seed, participant, condition), so the files do not depend on
    ``workers`` or on which other sessions are simulated. The folder is staged and moved in
    when every session is written. Beside the sessions, ``params.json`` records the
    command's parameters and the simulator parameters (as every stage does), and
    ``simulation.json`` the same plus totals and one summary per session. Returns the latter.
    """
    if fmt not in ("mcap", "csv"):
        raise ParameterError(f"--format must be mcap or csv, found {fmt!r}")
    specs = study_specs(n_participants, seed, conditions, **options)
    params = load_params(options.get("params_path"))
    with atomic_outputs(out_dir) as stage:
        tasks = [StudyTask(s, str(stage), fmt) for s in specs]
        sessions = map_tasks(_run_task, tasks, workers=workers, on_done=on_done)
        record = {
            "pedcli_version": __version__,
            "command": {"participants": n_participants, "seed": seed, "format": fmt,
                        "conditions": list(conditions),
                        **{k: v for k, v in options.items() if v is not None}},
            "parameters": params,
            "totals": study_totals(sessions),
            "sessions": sessions,
        }
        write_json(stage / SUMMARY_FILE, record)
        write_json(stage / PARAMS_FILE, {"stage": "simulate", "pedcli_version": __version__,
                                         "command": record["command"],
                                         "parameters": params})
    return record


def study_totals(sessions: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Totals over session summaries: sessions, crossings, gaps, accepted, waits, conflicts."""
    waits = np.asarray([w for s in sessions for w in s["wait_times_s"]], dtype=np.float64)
    n_gaps = int(sum(s["gaps"] for s in sessions))
    n_acc = int(sum(s["accepted"] for s in sessions))
    return {
        "sessions": len(sessions),
        "crossings": int(sum(s["crossings"] for s in sessions)),
        "gaps": n_gaps, "accepted": n_acc,
        "accepted_share": n_acc / n_gaps if n_gaps else float("nan"),
        "wait_median_s": float(np.median(waits)) if len(waits) else float("nan"),
        "wait_mean_s": float(np.mean(waits)) if len(waits) else float("nan"),
        "wait_max_s": float(np.max(waits)) if len(waits) else float("nan"),
        "conflicts": int(sum(s["conflicts"] for s in sessions)),
        "vehicles": int(sum(s["vehicles"] for s in sessions)),
    }
