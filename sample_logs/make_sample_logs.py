"""Write the hand-scripted sample sessions of sample_logs/ (see sample_logs/README.md).

    PYTHONPATH=. python sample_logs/make_sample_logs.py

Deterministic (fixed seed): running it again gives byte-identical files.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd

from pedcli.frames import crosswalk_to_world
from pedcli.io.log_writer import SessionLog, write_csv_session, write_mcap_session
from pedcli.scene import Scene

HERE = Path(__file__).resolve().parent
SEED = 7
LANE_Y = (-1.75, 1.75)  # lane centres, crosswalk frame (2 lanes x 3.5 m, one way)


def _piecewise(t: np.ndarray, knots: list[tuple[float, float, float]]) -> tuple[np.ndarray,
                                                                                  np.ndarray]:
    """Linear interpolation of crosswalk-frame (t_s, x_m, y_m) knots."""
    kt, kx, ky = (np.array(v) for v in zip(*knots, strict=True))
    return np.interp(t, kt, kx), np.interp(t, kt, ky)


def scripted_session(scene: Scene, side: float, duration_s: float, ped_hz: float,
                     veh_hz: float, gaze_hz: float, pass_times: list[float],
                     cross_start_s: float, rng: np.random.Generator,
                     truth: bool) -> SessionLog:
    """A pedestrian walks along the kerb (side -1: y < 0, +1: y > 0), waits, crosses in a
    long gap and walks away; vehicles at 10 m/s pass the crosswalk at ``pass_times``."""
    cross_s = 7.8 / 1.5  # kerb to kerb (y = -3.9 .. 3.9) at 1.5 m/s
    knots = [(0.0, -15.0, 6.0), (10.0, -1.0, 6.0), (11.5, 0.0, 3.9), (cross_start_s, 0.0, 3.9),
             (cross_start_s + cross_s, 0.3, -3.9), (cross_start_s + cross_s + 1.5, 1.0, -6.0),
             (duration_s, 1.0 + 1.4 * (duration_s - cross_start_s - cross_s - 1.5), -6.0)]
    knots = [(t, x, side * y) for t, x, y in knots]  # side -1 starts at y = -6
    tp = np.round(np.arange(0.0, duration_s, 1 / ped_hz), 6)
    px, py = _piecewise(tp, knots)
    px += rng.normal(0, 0.03, len(tp))  # tracker noise (m)
    py += rng.normal(0, 0.03, len(tp))
    wx, wy = crosswalk_to_world(px, py, scene.origin_xy_m, scene.road_heading_rad)
    ped = pd.DataFrame({"t_s": tp, "pedestrian_id": "ped1", "x": wx, "y": wy})

    tv = np.round(np.arange(0.0, duration_s, 1 / veh_hz), 6)
    rows = []
    for k, t_pass in enumerate(pass_times):
        vx = 10.0 * (tv - t_pass)  # x = 0 at the crosswalk at t_pass
        keep = (vx > -80.0) & (vx < 60.0)
        lane = k % 2
        vy = np.full(keep.sum(), LANE_Y[lane]) + rng.normal(0, 0.05, keep.sum())
        wvx, wvy = crosswalk_to_world(vx[keep], vy, scene.origin_xy_m, scene.road_heading_rad)
        rows.append(pd.DataFrame({"t_s": tv[keep], "vehicle_id": f"av{k + 1}", "x": wvx,
                                  "y": wvy, "speed_mps": 10.0, "lane": lane + 1}))
    veh = pd.concat(rows).sort_values(["t_s", "vehicle_id"], kind="stable")
    veh = veh.reset_index(drop=True)

    tg = np.round(np.arange(0.0, duration_s, 1 / gaze_hz), 6)
    waiting = (tg >= 11.5) & (tg < cross_start_s + 0.5)
    # while waiting, look at the next vehicle to pass; otherwise mostly at the sidewalk
    nxt = np.searchsorted(np.array(pass_times), tg)
    look_vehicle = waiting & (rng.uniform(size=len(tg)) < 0.7) & (nxt < len(pass_times))
    kind = np.where(look_vehicle, "vehicle",
                    np.where(waiting, "road", np.where(rng.uniform(size=len(tg)) < 0.8,
                                                       "sidewalk", "other")))
    target = np.where(look_vehicle, [f"av{min(n, len(pass_times) - 1) + 1}" for n in nxt], None)
    gaze = pd.DataFrame({"t_s": tg, "target_kind": kind, "target_id": target,
                         "confidence": np.round(rng.uniform(0.6, 1.0, len(tg)), 3)})
    actions = gaps = None
    if truth:
        actions = pd.DataFrame({
            "t_s": [0.0, 11.5, cross_start_s, cross_start_s + cross_s],
            "pedestrian_id": "ped1", "action": ["approach", "wait", "cross", "walkaway"]})
        gap_rows = [("ped1", t, bool(t < cross_start_s < nt), f"av{k + 2}")
                    for k, (t, nt) in enumerate(itertools.pairwise(pass_times))
                    if 10.0 <= t <= cross_start_s]
        gaps = pd.DataFrame(gap_rows, columns=["pedestrian_id", "gap_start_s", "accepted",
                                               "vehicle_id"])
    return SessionLog(scene, ped, veh, gaze, actions, gaps)


def main() -> None:
    rng = np.random.default_rng(SEED)
    mcap_scene = Scene("p01-aggressive", "p01", "aggressive", 512.3, -87.6, 0.35, 3.0, 2, 3.5)
    log = scripted_session(mcap_scene, side=-1.0, duration_s=40.0, ped_hz=30.0, veh_hz=30.0,
                           gaze_hz=60.0, pass_times=[4.0, 9.0, 13.0, 16.5, 20.0, 23.5, 33.5,
                                                     37.0],
                           cross_start_s=24.5, rng=rng, truth=True)
    write_mcap_session(log, HERE / "p01-aggressive.mcap")
    csv_scene = Scene("p02-defensive", "p02", "defensive", -40.0, 215.0, -2.0, 3.0, 2, 3.5)
    log = scripted_session(csv_scene, side=1.0, duration_s=30.0, ped_hz=10.0, veh_hz=10.0,
                           gaze_hz=20.0, pass_times=[3.0, 8.0, 12.0, 15.0, 24.0, 28.0],
                           cross_start_s=16.0, rng=rng, truth=True)
    write_csv_session(log, HERE / "p02-defensive")


if __name__ == "__main__":
    main()
