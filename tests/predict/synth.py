"""A small synthetic crosswalk study in the ingest tables' schemas, for predictor tests.

One pedestrian per session walks along the sidewalk to the crosswalk (approach, 1.5 m/s),
waits at the kerb, accepts the first gap whose next vehicle arrives more than
``accept_gap_s`` later, starts crossing ``t_cross`` after the gap start (0.5 s + Exp(mean
0.7 s)), crosses at 1.6 m/s, walks away 12 m continuing its direction, turns round and
does it again from the other side. Vehicles (one-way, +x, 15.6 m/s, two lanes) spawn 150 m
upstream every 3 or 5 s and do not react. The tracker samples at ~60 Hz with 2 cm noise,
timestamp jitter and 2 % dropped samples; gaze at 100 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

LANE_W = 3.5
HALF_ROAD = LANE_W  # two lanes
KERB_Y = HALF_ROAD + 0.4
SIDEWALK_Y = HALF_ROAD + 1.5


@dataclass
class Synth:
    pedestrians: pd.DataFrame
    vehicles: pd.DataFrame
    gaze: pd.DataFrame
    sessions: pd.DataFrame
    gaps: pd.DataFrame  # true gap starts with features and the decision


def _session_row(sid: str) -> dict:
    return {"session_id": sid, "participant_id": sid.split("-")[0], "condition": "normal",
            "source_path": f"{sid}.mcap", "source_format": "mcap", "origin_x_m": 0.0,
            "origin_y_m": 0.0, "road_heading_rad": 0.0, "crosswalk_width_m": 3.0, "lanes": 2,
            "lane_width_m": LANE_W, "one_way": True, "decision_zone_m": 3.0}


def simulate_session(sid: str, rng: np.random.Generator, crossings: int = 2,
                     accept_gap_s: float = 4.0, dt: float = 0.01) -> tuple[dict, list]:
    # vehicles: spawn times and lanes
    horizon = 40.0 * crossings + 40.0
    spawn = np.cumsum(rng.choice([3.0, 5.0], size=int(horizon / 3) + 5)) - 20.0
    lanes = rng.choice([-1, 1], size=len(spawn)) * LANE_W / 2
    v_speed = 15.6
    # vehicle i at time t: x = -150 + v*(t - spawn_i); passes x=0 at spawn_i + 150/v
    pass0 = spawn + 150.0 / v_speed
    ts = np.arange(0.0, horizon, dt)
    px = np.zeros_like(ts)
    py = np.zeros_like(ts)
    act = np.empty(len(ts), dtype=object)
    x, y = -12.0, -SIDEWALK_Y
    side = -1.0
    dirx = 1.0
    phase = "approach"
    t_start_cross = np.inf
    walk_left = 0.0
    done = 0
    gaps = []
    for i, t in enumerate(ts):
        if phase == "approach":
            # walk along the sidewalk to x = 0 then to the kerb
            tgt = np.array([0.0, side * KERB_Y])
            d = tgt - np.array([x, y])
            dist = np.hypot(*d)
            step = 1.5 * dt
            if dist <= step:
                x, y = tgt
                phase = "wait"
            else:
                x += d[0] / dist * step
                y += d[1] / dist * step
        if phase in ("approach", "wait") and abs(x) < 3.0 and np.isinf(t_start_cross):
            passed = np.flatnonzero((pass0 > t - dt) & (pass0 <= t))
            if len(passed):
                upcoming = pass0[pass0 > t]
                tta = upcoming.min() - t if len(upcoming) else np.inf
                acc = tta > accept_gap_s
                gaps.append({"t": t, "tta": tta, "accepted": bool(acc),
                             "dist": tta * v_speed, "cw": abs(x),
                             "curb": abs(y) - HALF_ROAD})
                if acc:
                    t_start_cross = t + 0.5 + rng.exponential(0.7)
        if phase == "wait" and t >= t_start_cross:
            phase = "cross"
        if phase == "cross":
            y -= side * 1.6 * dt
            if -side * y >= SIDEWALK_Y:
                phase = "walkaway"
                walk_left = 12.0
                side = -side
                t_start_cross = np.inf
        elif phase == "walkaway":
            x += dirx * 1.5 * dt
            walk_left -= 1.5 * dt
            if walk_left <= 0:
                done += 1
                if done >= crossings:
                    phase = "end"
                else:
                    dirx = -dirx
                    phase = "approach"
        if phase == "end":
            ts, px, py, act = ts[:i], px[:i], py[:i], act[:i]
            break
        px[i], py[i] = x, y
        act[i] = "wait" if phase == "wait" else phase
    return ({"t": ts, "x": px, "y": py, "action": act, "spawn": spawn, "lanes": lanes,
             "v": v_speed}, gaps)


def make_study(n_sessions: int = 2, seed: int = 0, crossings: int = 2) -> Synth:
    rng = np.random.default_rng(seed)
    peds, vehs, gazes, sess, gap_rows = [], [], [], [], []
    for s in range(n_sessions):
        sid = f"p{s:02d}-normal"
        tr, gaps = simulate_session(sid, rng, crossings)
        t_end = tr["t"][-1]
        # tracker ~60 Hz, jitter, drops, noise
        mt = np.arange(0.0, t_end, 1 / 60) + rng.normal(0, 0.002, int(np.ceil(t_end * 60)))[
            : len(np.arange(0.0, t_end, 1 / 60))]
        mt = np.sort(mt[(mt >= 0) & (rng.random(len(mt)) > 0.02)])
        mx = np.interp(mt, tr["t"], tr["x"]) + rng.normal(0, 0.02, len(mt))
        my = np.interp(mt, tr["t"], tr["y"]) + rng.normal(0, 0.02, len(mt))
        peds.append(pd.DataFrame({"session_id": sid, "pedestrian_id": "ped", "t_s": mt,
                                  "x_m": mx, "y_m": my}))
        vt = np.arange(0.0, t_end, 1 / 30)
        for j, (sp, ln) in enumerate(zip(tr["spawn"], tr["lanes"], strict=True)):
            x = -150 + tr["v"] * (vt - sp)
            ok = (vt >= sp) & (x <= 60)
            if ok.any():
                vehs.append(pd.DataFrame({"session_id": sid, "vehicle_id": f"v{j:03d}",
                                          "t_s": vt[ok], "x_m": x[ok], "y_m": ln,
                                          "speed_mps": tr["v"], "lane": int(ln > 0)}))
        gt = np.arange(0.0, t_end, 0.01)
        waiting = np.interp(gt, tr["t"], (tr["action"] == "wait").astype(float)) > 0.5
        look = rng.random(len(gt)) < np.where(waiting, 0.6, 0.2)
        gazes.append(pd.DataFrame({"session_id": sid, "t_s": gt,
                                   "target_kind": np.where(look, "vehicle", "road"),
                                   "target_id": None}))
        sess.append(_session_row(sid))
        for g in gaps:
            gap_rows.append({"session_id": sid, "participant_id": sid[:3], "condition": "normal",
                             "pedestrian_id": "ped", "gap_start_s": g["t"],
                             "av_distance_m": g["dist"], "av_speed_mps": tr["v"],
                             "wait_time_s": 1.0, "gaze_ratio": 0.5,
                             "curb_distance_m": g["curb"], "cw_distance_m": g["cw"],
                             "ped_speed_mps": 0.2, "accepted": g["accepted"]})
    return Synth(pd.concat(peds, ignore_index=True), pd.concat(vehs, ignore_index=True),
                 pd.concat(gazes, ignore_index=True), pd.DataFrame(sess),
                 pd.DataFrame(gap_rows))


def write_tracks(study: Synth, folder) -> None:
    """Write the study as an ingest TRACKS folder."""
    from pedcli.io.parquet import write_table
    from pedcli.tables import GAZE, PEDESTRIANS, SESSIONS, VEHICLES

    write_table(study.pedestrians, PEDESTRIANS, folder / "pedestrians.parquet")
    write_table(study.vehicles, VEHICLES, folder / "vehicles.parquet")
    write_table(study.gaze, GAZE, folder / "gaze.parquet")
    write_table(study.sessions, SESSIONS, folder / "sessions.parquet")


@dataclass
class StandInModel:
    """A gap model with the bundle's interface: logistic on the time gap av_distance/av_speed.

    Used until the gapmodel stage's bundles are available in tests.
    """

    feature_names: list
    accept_gap_s: float = 4.0
    t_cross_rate_per_s: float | None = 1 / 0.7
    t_cross_loc_s: float | None = 0.5
    v_start_mean_mps: float | None = 1.6
    v_start_sd_mps: float | None = 0.1

    def predict_accept_proba(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float).reshape(-1, len(self.feature_names))
        d = X[:, self.feature_names.index("av_distance_m")]
        v = X[:, self.feature_names.index("av_speed_mps")]
        with np.errstate(divide="ignore", invalid="ignore"):
            tta = np.where(np.isfinite(d), d / np.maximum(v, 0.1), 100.0)
        return 1.0 / (1.0 + np.exp(-4.0 * (tta - self.accept_gap_s)))

    def accepts(self, proba: np.ndarray) -> np.ndarray:
        return np.asarray(proba) > 0.5


def stand_in_model() -> StandInModel:
    from pedcli.tables import GAP_FEATURES

    return StandInModel(list(GAP_FEATURES))
