"""Scripted crossings tables (schema CROSSINGS) with known speeds and gaps, for the tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.tables import ACTIONS_TABLE, CROSSINGS, GAPS, validate


def scripted_crossings(gaps_s: np.ndarray | None = None, n_participants: int = 4,
                       per_participant: int = 5, sidewalk_mps: float = 1.45,
                       crossing_mps: float = 1.65, speed_step_mps: float = 0.02,
                       noise_mps: float = 0.0, seed: int = 0,
                       stopped: np.ndarray | None = None) -> pd.DataFrame:
    """Crossings of ``n_participants`` x ``per_participant`` rows.

    Participant k walks on the sidewalk at ``sidewalk_mps + k*speed_step_mps`` and crosses at
    ``crossing_mps + k*speed_step_mps`` (plus Gaussian noise of sd ``noise_mps``). Gaps are
    ``gaps_s`` in order (cycled to fill the table's rows), default 2, 3, 4, ... s.
    """
    rng = np.random.default_rng(seed)
    n = n_participants * per_participant
    if gaps_s is None:
        gaps_s = 2.0 + np.arange(n, dtype=float)
    gaps = np.resize(np.asarray(gaps_s, dtype=float), n)
    rows = []
    for i in range(n):
        k = i // per_participant
        pid = f"p{k:02d}"
        rows.append({
            "session_id": f"{pid}-{'ab'[i % 2]}", "participant_id": pid,
            "condition": "ab"[i % 2], "pedestrian_id": "ped0", "crossing_id": i,
            "start_s": 10.0 * i, "end_s": 10.0 * i + 5.0, "direction": 1 if i % 2 else -1,
            "wait_time_s": 1.0,
            "sidewalk_speed_before_mps": sidewalk_mps + k * speed_step_mps
            + rng.normal(0, noise_mps),
            "sidewalk_speed_after_mps": sidewalk_mps + k * speed_step_mps
            + rng.normal(0, noise_mps),
            "crossing_speed_mps": crossing_mps + k * speed_step_mps + rng.normal(0, noise_mps),
            "start_speed_mps": 0.3, "accepted_gap_s": gaps[i], "gap_vehicle_id": f"v{i}",
            "vehicle_stopped": False if stopped is None else bool(stopped[i]),
        })
    return validate(pd.DataFrame(rows), CROSSINGS)


def participants_for(gaps_s: np.ndarray, n_participants: int) -> pd.DataFrame:
    """A crossings table holding exactly ``gaps_s``, spread evenly over participants."""
    n = len(gaps_s)
    per = int(np.ceil(n / n_participants))
    df = scripted_crossings(np.asarray(gaps_s), n_participants=n_participants,
                            per_participant=per)
    return df.iloc[:n].reset_index(drop=True)


KERB_M = 5.0  # the scripted tracks walk the sidewalk at |y| = 5 m; the road is |y| < 3.5 m
ROAD_HALF_M = 3.5


def scripted_actions(crossings: pd.DataFrame, dt_s: float = 0.05) -> tuple[pd.DataFrame,
                                                                           pd.DataFrame]:
    """Labelled tracks (ACTIONS_TABLE) for a scripted crossings table, and the table updated.

    Crossing row i gets its own pedestrian ``ped{i}``: 6 s of approach along +x at the row's
    sidewalk speed at |y| = KERB_M, a straight crossing to the other kerb at its crossing
    speed, 6 s of walking away along +x at its sidewalk speed. ``end_s``, ``road_entry_s`` and
    ``road_exit_s`` of the returned crossings follow from those speeds.
    """
    rows, out = [], crossings.copy()
    for i, c in crossings.iterrows():
        v_side = float(np.nanmean([c["sidewalk_speed_before_mps"],
                                   c["sidewalk_speed_after_mps"]]))
        v_cross, t0, sgn = float(c["crossing_speed_mps"]), float(c["start_s"]), -c["direction"]
        t_end = t0 + 2 * KERB_M / v_cross
        t = np.arange(t0 - 6.0, t_end + 6.0, dt_s)
        x = np.interp(t, [t0 - 6.0, t0, t_end, t_end + 6.0],
                      [-6.0 * v_side, 0.0, 0.0, 6.0 * v_side])
        y = np.interp(t, [t0, t_end], [sgn * KERB_M, -sgn * KERB_M])
        action = np.where(t < t0, "approach", np.where(t < t_end, "cross", "walkaway"))
        rows.append(pd.DataFrame({"session_id": c["session_id"], "pedestrian_id": f"ped{i}",
                                  "t_s": t, "x_m": x, "y_m": y, "vx_mps": 0.0, "vy_mps": 0.0,
                                  "action": action}))
        out.loc[i, ["pedestrian_id", "end_s", "road_entry_s", "road_exit_s"]] = [
            f"ped{i}", t_end, t0 + (KERB_M - ROAD_HALF_M) / v_cross,
            t0 + (KERB_M + ROAD_HALF_M) / v_cross]
    return validate(pd.concat(rows, ignore_index=True), ACTIONS_TABLE), validate(out, CROSSINGS)


def logit_gaps(n_participants: int, per_participant: int, intercept: float, slope: float,
               seed: int = 0) -> pd.DataFrame:
    """A gaps table (GAPS) whose decisions follow P(accept | g) = expit(intercept + slope g).

    Gap sizes g are uniform on [1, 10] s, made of av_distance_m = 15 g at av_speed_mps = 15.
    """
    rng = np.random.default_rng(seed)
    n = n_participants * per_participant
    g = rng.uniform(1.0, 10.0, n)
    accepted = rng.random(n) < 1.0 / (1.0 + np.exp(-(intercept + slope * g)))
    pid = np.repeat([f"p{k:02d}" for k in range(n_participants)], per_participant)
    df = pd.DataFrame({
        "session_id": pid, "participant_id": pid, "condition": "a", "pedestrian_id": "ped0",
        "gap_start_s": np.arange(n, dtype=float), "av_distance_m": 15.0 * g,
        "av_speed_mps": 15.0, "wait_time_s": 0.0, "gaze_ratio": 0.5, "curb_distance_m": 0.3,
        "cw_distance_m": 0.5, "ped_speed_mps": 0.0, "accepted": accepted})
    return validate(df, GAPS)
