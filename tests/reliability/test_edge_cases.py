"""Numerical edge cases through the features stage: long gaps between samples, a pedestrian
who never crosses, a wait of several minutes, two pedestrians at the same place. The session
without vehicles: tests/features/test_scripted.py::
test_several_pedestrians_both_sides_no_vehicle_session."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.features.stage import extract
from tests.features.scripted import base_scene, session_row

FEATURES = ["av_distance_m", "av_speed_mps", "wait_time_s", "curb_distance_m",
            "cw_distance_m", "ped_speed_mps"]


def _scene(ped_t: np.ndarray, ped_x: np.ndarray, ped_y: np.ndarray, t_end: float,
           pass_times: list[float], ids: tuple[str, ...] = ("ped1",)) -> dict[str, pd.DataFrame]:
    """Pedestrian(s) on keyframes; vehicles at 10 m/s in lane 1 passing x = -0.5 at pass_times."""
    t = np.arange(0.0, t_end, 1 / 30.0)
    peds = pd.concat([pd.DataFrame({"session_id": "s1", "pedestrian_id": pid, "t_s": t,
                                    "x_m": np.interp(t, ped_t, ped_x),
                                    "y_m": np.interp(t, ped_t, ped_y)}) for pid in ids],
                     ignore_index=True)
    rows = []
    for i, tp in enumerate(pass_times):
        tv = t[(t > tp - 15.0) & (t < tp + 5.0)]
        rows.append(pd.DataFrame({"session_id": "s1", "vehicle_id": f"v{i}", "t_s": tv,
                                  "x_m": -0.5 + 10.0 * (tv - tp), "y_m": -1.75,
                                  "speed_mps": 10.0, "lane": 1}))
    gaze = pd.DataFrame({"session_id": "s1", "t_s": t, "target_kind": "vehicle",
                         "target_id": None})
    return {"pedestrians": peds, "vehicles": pd.concat(rows, ignore_index=True),
            "gaze": gaze, "sessions": pd.DataFrame([session_row("s1")])}


def _finite(gaps: pd.DataFrame) -> None:
    """No infinite feature; NaN only for the next vehicle's distance and speed of a gap
    after which no vehicle comes (the session ends)."""
    values = gaps[FEATURES].to_numpy(float)
    assert not np.isinf(values).any(), gaps[FEATURES]
    assert np.isfinite(gaps[FEATURES[2:]].to_numpy(float)).all(), gaps[FEATURES]


def test_wait_of_several_minutes() -> None:
    # walks to the kerb by t = 10, waits 5 minutes through 30 rejected gaps, crosses at 310
    tables = _scene(np.array([0, 10, 310, 314.75, 330]), np.array([-14.5, -0.5, -0.5, -0.5, 20]),
                    np.array([3.8, 3.8, 3.8, -3.8, -3.8]), 330.0,
                    [15.0 + 10.0 * k for k in range(30)])
    out, _ = extract(tables)
    gaps = out["gaps"]
    _finite(gaps)
    waiting = gaps[gaps["action_at_start"] == "wait"]
    assert len(waiting) >= 25
    assert np.allclose(waiting["wait_time_s"], waiting["gap_start_s"] - 10.0, atol=1.0)
    assert waiting["wait_time_s"].max() > 280.0
    assert gaps["accepted"].sum() == 1
    assert len(out["crossings"]) == 1


def test_pedestrian_who_never_crosses() -> None:
    tables = _scene(np.array([0, 10, 60]), np.array([-14.5, -0.5, -0.5]),
                    np.array([3.8, 3.8, 3.8]), 60.0, [15.0, 25.0, 35.0, 45.0])
    out, rep = extract(tables)
    gaps = out["gaps"]
    _finite(gaps)
    assert len(gaps) >= 3 and not gaps["accepted"].any()
    assert len(out["crossings"]) == 0
    assert set(out["actions"]["action"]) <= {"approach", "wait"}
    assert rep["sessions"][0]["crossings"] == 0


def test_long_gaps_between_samples() -> None:
    """8 s without pedestrian samples while waiting, and 5 s without vehicle samples: no
    crash, no infinite feature, and the crossing is still found."""
    scene = base_scene(seed=3)
    p, v = scene.pedestrians, scene.vehicles
    scene.pedestrians = p[(p["t_s"] < 11.0) | (p["t_s"] > 19.0)].reset_index(drop=True)
    scene.vehicles = v[(v["t_s"] < 16.0) | (v["t_s"] > 21.0)].reset_index(drop=True)
    out, _ = extract(scene.tables())
    _finite(out["gaps"])
    assert out["gaps"]["accepted"].sum() == 1
    assert len(out["crossings"]) == 1
    assert np.isfinite(out["crossings"].select_dtypes("number").to_numpy(float)
                       [:, :1]).all()


def test_two_pedestrians_at_the_same_place_get_the_same_features() -> None:
    tables = _scene(np.array([0, 10, 22, 26.75, 36]), np.array([-14.5, -0.5, -0.5, -0.5, 13]),
                    np.array([3.8, 3.8, 3.8, -3.8, -3.8]), 36.0, [15.0, 21.0, 28.0],
                    ids=("a", "b"))
    out, _ = extract(tables)
    gaps = out["gaps"]
    _finite(gaps)
    a = gaps[gaps["pedestrian_id"] == "a"].reset_index(drop=True)
    b = gaps[gaps["pedestrian_id"] == "b"].reset_index(drop=True)
    assert len(a) == len(b) >= 2
    pd.testing.assert_frame_equal(a[[*FEATURES, "accepted", "gap_start_s"]],
                                  b[[*FEATURES, "accepted", "gap_start_s"]])


def test_pedestrians_seen_in_a_single_sample_get_no_gaps_and_are_counted() -> None:
    # a crowd of one-frame detections at the kerb while cars pass: before, each such
    # pedestrian was labelled waiting with speed 0.0 m/s and got evaluated gaps
    tables = _scene(np.array([0, 10, 40]), np.array([-0.5, -0.5, -0.5]),
                    np.array([3.8, 3.8, 3.8]), 40.0, [15.0, 25.0, 35.0])
    single = pd.DataFrame({"session_id": "s1", "pedestrian_id": [f"once{k}" for k in range(5)],
                           "t_s": [14.9, 14.95, 24.9, 24.95, 34.9], "x_m": -0.4, "y_m": 3.8})
    tables["pedestrians"] = pd.concat([tables["pedestrians"], single], ignore_index=True)
    out, report = extract(tables)
    gaps = out["gaps"]
    assert len(gaps) > 0 and set(gaps["pedestrian_id"]) == {"ped1"}
    assert set(single["pedestrian_id"]) <= set(out["actions"]["pedestrian_id"])
    assert report["totals"]["pedestrians_single_sample"] == 5
    assert report["sessions"][0]["pedestrians_single_sample"] == 5
