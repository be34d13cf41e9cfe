"""Scripted sessions in the ingest table schemas, for hand-computed feature tests.

The base scene (crosswalk frame, two 3.5 m lanes: road |y| <= 3.5, decision zone |x| < 3):

- the pedestrian walks along the kerb line y = 3.8 at 1.4 m/s from x = -14.5 (t = 0) to the
  wait position x = -0.5 (t = 10), waits, crosses at 1.6 m/s towards -y from t = 22 to
  y = -3.8 (t = 26.75), then walks away along +x at 1.4 m/s for 10 s;
- vehicles at constant speed pass the pedestrian's x at t = 4 (pedestrian approaching far
  from the crosswalk: not evaluated), 8.5 (approaching inside the decision zone), 15 and 21
  (waiting) and 28 (after the crossing). The gap opened at 4 is evaluated when the pedestrian
  enters the decision zone (t = 8.214); it and the gaps starting at 8.5 and 15 are rejected,
  the one at 21 is accepted (crossing 1 s later);
- gaze: at a vehicle during [8.2, 8.5], [14.0, 14.5] and [20.0, 21.0], the road during
  [14.5, 15.0], the sidewalk otherwise; so the ratios before the three gaps are 0.3, 0.5, 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

HALF = 3.5
KERB_Y = 3.8
WAIT_X = -0.5
WALK = 1.4
CROSS_V = 1.6
T_ARRIVE = 10.0
T_CROSS = 22.0
T_OFF = T_CROSS + 2 * KERB_Y / CROSS_V  # 26.75
T_END = T_OFF + 10.0
# (pass time at the pedestrian's x, speed m/s, lane)
VEHICLES = [(4.0, 15.6, 1), (8.5, 15.6, 2), (15.0, 10.0, 1), (21.0, 12.0, 2), (28.0, 15.6, 1)]
# hand-computed features of the four evaluated gaps (see the module docstring): the gap
# opened by v0 at t = 4 is running when the pedestrian enters the decision zone (x = -3 at
# t = 11.5 / 1.4 = 8.214), so it is evaluated there ("zone_entry"); the others at their start.
#   av_distance = x_p(t0) - x_next(t0) = speed_next * (pass_next - t0) for a standing
#   pedestrian; at the entry the next vehicle (15.6 m/s) passes x = -2.6 at 8.5, so it is
#   15.6 * (8.5 - 8.214) = 4.46 m behind x = -2.6, i.e. 4.46 - 0.4 = 4.06 m behind the
#   pedestrian at x = -3.0; at 8.5 the pedestrian is at x = -14.5 + 1.4 * 8.5 = -2.6 and the
#   next vehicle (10 m/s) passes x = -0.5 at 15: x_next(8.5) = -0.5 - 10 * 6.5 = -65.5. The
#   last vehicle passes the walking-away pedestrian at t = 28, x = -0.5 + 1.4 * 1.25 = 1.25,
#   so at 21 it is at 1.25 - 15.6 * 7 = -107.95, 107.45 m behind the waiting pedestrian.
#   cw_distance = hypot(x, curb distance 0.3) (pedcli.features.geometry).
T_ENTRY = (-3.0 + 14.5) / WALK
EXPECTED = pd.DataFrame({
    "gap_start_s": [T_ENTRY, 8.5, 15.0, 21.0],
    "av_distance_m": [15.6 * (8.5 - T_ENTRY) - 0.4, -2.6 + 65.5, 12.0 * 6.0,
                      -0.5 - (1.25 - 15.6 * 7.0)],
    "av_speed_mps": [15.6, 10.0, 12.0, 15.6],
    "wait_time_s": [0.0, 0.0, 15.0 - T_ARRIVE, 21.0 - T_ARRIVE],
    "gaze_ratio": [0.0, 0.3, 0.5, 1.0],
    "curb_distance_m": [KERB_Y - HALF] * 4,
    "cw_distance_m": list(np.hypot([3.0, 2.6, 0.5, 0.5], KERB_Y - HALF)),
    "ped_speed_mps": [WALK, WALK, 0.0, 0.0],
    "accepted": [False, False, False, True],
    "crossing_delay_s": [np.nan, np.nan, np.nan, T_CROSS - 21.0],
    "evaluated_at": ["zone_entry", "gap_start", "gap_start", "gap_start"],
})


def ped_position(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The base scene's pedestrian (x, y) at times t."""
    tk = [0.0, T_ARRIVE, T_CROSS, T_OFF, T_END]
    xk = [-14.5, WAIT_X, WAIT_X, WAIT_X, WAIT_X + WALK * (T_END - T_OFF)]
    yk = [KERB_Y, KERB_Y, KERB_Y, -KERB_Y, -KERB_Y]
    return np.interp(t, tk, xk), np.interp(t, tk, yk)


@dataclass
class Scene:
    pedestrians: pd.DataFrame
    vehicles: pd.DataFrame
    gaze: pd.DataFrame
    sessions: pd.DataFrame

    def tables(self) -> dict[str, pd.DataFrame]:
        return {"pedestrians": self.pedestrians, "vehicles": self.vehicles,
                "gaze": self.gaze, "sessions": self.sessions}


def session_row(session_id: str = "s1", lanes: int = 2) -> dict[str, object]:
    return {"session_id": session_id, "participant_id": "p01", "condition": "normal",
            "source_path": "scripted", "source_format": "csv", "origin_x_m": 0.0,
            "origin_y_m": 0.0, "road_heading_rad": 0.0, "crosswalk_width_m": 3.0,
            "lanes": lanes, "lane_width_m": 3.5, "one_way": True, "decision_zone_m": 3.0}


def sample_times(t_end: float, rate_hz: float, rng: np.random.Generator, jitter_s: float,
                 drop: float) -> np.ndarray:
    t = np.arange(0.0, t_end, 1.0 / rate_hz)
    t = t + rng.uniform(-jitter_s, jitter_s, len(t))
    t = np.sort(np.clip(t, 0.0, None))
    keep = rng.random(len(t)) >= drop
    return t[keep]


def base_scene(seed: int = 0, mirror_y: bool = False, session_id: str = "s1",
               pedestrian_id: str = "ped1", noise_m: float = 0.01, gaze: bool = True
               ) -> Scene:
    """The base scene (module docstring); ``mirror_y`` puts it on the other side of the road
    (pedestrian and vehicle lanes reflected in y), which must give the same gap features."""
    rng = np.random.default_rng(seed)
    sy = -1.0 if mirror_y else 1.0
    tp = sample_times(T_END, 60.0, rng, 0.004, 0.05)
    px, py = ped_position(tp)
    peds = pd.DataFrame({
        "session_id": session_id, "pedestrian_id": pedestrian_id, "t_s": tp,
        "x_m": px + rng.normal(0, noise_m, len(tp)),
        "y_m": sy * py + rng.normal(0, noise_m, len(tp))})
    rows = []
    for i, (t_pass, v, lane) in enumerate(VEHICLES):
        x_pass = float(ped_position(np.array([t_pass]))[0][0])
        t0 = t_pass - (x_pass + 150.0) / v  # spawned 150 m upstream
        t1 = t_pass + 50.0 / v
        tv = np.arange(max(t0, 0.0), min(t1, T_END), 1 / 30.0)
        lane_y = sy * (-1.75 if lane == 1 else 1.75)
        rows.append(pd.DataFrame({
            "session_id": session_id, "vehicle_id": f"v{i}", "t_s": tv,
            "x_m": x_pass + v * (tv - t_pass), "y_m": lane_y, "speed_mps": v, "lane": lane}))
    veh = pd.concat(rows, ignore_index=True)
    tg = np.arange(0.0, T_END, 1 / 90.0)
    kind = np.full(len(tg), "sidewalk", dtype=object)
    for a, b, k in [(8.2, 8.5, "vehicle"), (14.0, 14.5, "vehicle"), (14.5, 15.0, "road"),
                    (20.0, 21.0, "vehicle")]:
        kind[(tg >= a) & (tg < b)] = k
    gz = pd.DataFrame({"session_id": session_id, "t_s": tg, "target_kind": kind,
                       "target_id": None})
    if not gaze:
        gz = gz.iloc[0:0]
    return Scene(peds, veh, gz, pd.DataFrame([session_row(session_id)]))


# --- a pedestrian who walks straight on across (no wait) ------------------------------------
# along the kerb at 1.4 m/s from x = -14.5 (t = 0) to x = -0.5 (t = 10), then straight across
# at 1.6 m/s (y 3.8 -> -3.8, t = 10 -> 14.75), then away along +x. It enters the decision
# zone (|x| < 3) at t = 11.5 / 1.4 = 8.214 s, walking.
WALK_ON_ENTRY = (-3.0 + 14.5) / WALK
WALK_ON_CROSS = T_ARRIVE
WALK_ON_OFF = WALK_ON_CROSS + 2 * KERB_Y / CROSS_V


def walk_on_position(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tk = [0.0, T_ARRIVE, WALK_ON_OFF, WALK_ON_OFF + 10.0]
    xk = [-14.5, WAIT_X, WAIT_X, WAIT_X + WALK * 10.0]
    yk = [KERB_Y, KERB_Y, -KERB_Y, -KERB_Y]
    return np.interp(t, tk, xk), np.interp(t, tk, yk)


def walk_on_scene(passes: list[tuple[float, float]], seed: int = 0, session_id: str = "s1",
                  pedestrian_id: str = "walker") -> Scene:
    """The walk-on pedestrian with vehicles of lane 1 passing x = 0 at (time, speed m/s)."""
    rng = np.random.default_rng(seed)
    t_end = WALK_ON_OFF + 10.0
    tp = sample_times(t_end, 60.0, rng, 0.004, 0.05)
    px, py = walk_on_position(tp)
    peds = pd.DataFrame({"session_id": session_id, "pedestrian_id": pedestrian_id, "t_s": tp,
                         "x_m": px + rng.normal(0, 0.01, len(tp)),
                         "y_m": py + rng.normal(0, 0.01, len(tp))})
    veh = pd.concat([vehicle_rows(session_id, f"v{i}", t0, v, t_end)
                     for i, (t0, v) in enumerate(passes)], ignore_index=True)
    gz = pd.DataFrame({"session_id": session_id, "t_s": np.arange(0.0, t_end, 1 / 90.0),
                       "target_kind": "sidewalk", "target_id": None})
    return Scene(peds, veh, gz, pd.DataFrame([session_row(session_id)]))


def vehicle_rows(session_id: str, vehicle_id: str, t_pass: float, speed: float,
                 t_end: float) -> pd.DataFrame:
    """A lane-1 vehicle at constant speed (+x) passing x = 0 at ``t_pass``, sampled at 30 Hz
    from 150 m upstream to 50 m past (within [0, t_end))."""
    tv = np.arange(max(t_pass - 150.0 / speed, 0.0), min(t_pass + 50.0 / speed, t_end),
                   1 / 30.0)
    return pd.DataFrame({"session_id": session_id, "vehicle_id": vehicle_id, "t_s": tv,
                         "x_m": speed * (tv - t_pass), "y_m": -1.75, "speed_mps": speed,
                         "lane": 1})
