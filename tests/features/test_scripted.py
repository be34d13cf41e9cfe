"""Hand-computed scripted scenes: gap features, crossings, mirroring, no future data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.features.stage import extract
from tests.features import scripted
from tests.features.scripted import EXPECTED, base_scene

TOL = {"av_distance_m": 1.0, "av_speed_mps": 0.25, "wait_time_s": 0.5, "gaze_ratio": 0.07,
       "curb_distance_m": 1.0, "cw_distance_m": 1.0, "ped_speed_mps": 0.25,
       "crossing_delay_s": 0.5}
FEATURES = ["av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
            "cw_distance_m", "ped_speed_mps"]


def _gaps(scene: scripted.Scene) -> pd.DataFrame:
    out, _ = extract(scene.tables())
    return out["gaps"]


def _check_against_hand(gaps: pd.DataFrame, crossing_id: int = 1) -> None:
    assert len(gaps) == len(EXPECTED), gaps
    assert np.allclose(gaps["gap_start_s"], EXPECTED["gap_start_s"], atol=0.05)
    assert gaps["accepted"].tolist() == EXPECTED["accepted"].tolist()
    for col, tol in TOL.items():
        got, want = gaps[col].to_numpy(float), EXPECTED[col].to_numpy(float)
        both_nan = np.isnan(got) & np.isnan(want)
        assert (both_nan | (np.abs(got - want) <= tol)).all(), (col, got, want)
    assert gaps["evaluated_at"].tolist() == EXPECTED["evaluated_at"].tolist()
    assert gaps["action_at_start"].tolist() == ["approach", "approach", "wait", "wait"]
    assert gaps["opening_vehicle_id"].tolist() == ["v0", "v1", "v2", "v3"]
    assert gaps["closing_vehicle_id"].tolist() == ["v1", "v2", "v3", "v4"]
    assert np.allclose(gaps["gap_end_s"], [8.5, 15.0, 21.0, 28.0], atol=0.05)
    assert np.allclose(gaps["pass_time_s"], [4.0, 8.5, 15.0, 21.0], atol=0.02)
    assert gaps["crossing_id"].tolist() == [crossing_id] * 4


@pytest.mark.parametrize("seed", [0, 1])
def test_gap_features_match_hand_calculation(seed: int) -> None:
    _check_against_hand(_gaps(base_scene(seed=seed)))


def test_mirrored_scene_gives_the_same_features() -> None:
    base = _gaps(base_scene(seed=3))
    mirror = _gaps(base_scene(seed=3, mirror_y=True))
    _check_against_hand(mirror)
    for col in FEATURES:
        assert np.allclose(base[col], mirror[col], atol=TOL[col] / 2), col
    assert base["accepted"].tolist() == mirror["accepted"].tolist()


def test_crossing_row_matches_hand_calculation() -> None:
    for mirror in (False, True):
        out, _ = extract(base_scene(seed=4, mirror_y=mirror).tables())
        cr = out["crossings"]
        assert len(cr) == 1
        c = cr.iloc[0]
        assert c["direction"] == (1 if mirror else -1)
        assert abs(c["start_s"] - scripted.T_CROSS) < 0.1
        assert abs(c["end_s"] - scripted.T_OFF) < 0.3  # the guards' onset: lags a little
        assert abs(c["wait_time_s"] - (scripted.T_CROSS - scripted.T_ARRIVE)) < 0.5
        assert abs(c["sidewalk_speed_before_mps"] - scripted.WALK) < 0.1
        assert abs(c["sidewalk_speed_after_mps"] - scripted.WALK) < 0.1
        assert abs(c["crossing_speed_mps"] - scripted.CROSS_V) < 0.1
        assert abs(c["start_speed_mps"] - scripted.CROSS_V) < 0.15
        # Yannis et al.: stepping onto the road (y = 3.5) to the next vehicle passing (t = 28)
        entry = scripted.T_CROSS + (scripted.KERB_Y - scripted.HALF) / scripted.CROSS_V
        assert abs(c["road_entry_s"] - entry) < 0.05
        assert abs(c["accepted_gap_s"] - (28.0 - entry)) < 0.1
        assert c["gap_vehicle_id"] == "v4" and not c["vehicle_stopped"]


def test_actions_follow_the_script() -> None:
    out, _ = extract(base_scene(seed=5).tables())
    a = out["actions"]
    t = a["t_s"].to_numpy()

    def share(lo: float, hi: float, action: str) -> float:
        m = (t > lo) & (t < hi)
        return float((a["action"].to_numpy()[m] == action).mean())

    assert share(0.5, 9.8, "approach") == 1.0
    assert share(10.6, 21.9, "wait") == 1.0
    assert share(22.4, 26.6, "cross") == 1.0
    assert share(27.2, 36.0, "walkaway") == 1.0
    # causal velocities: walking at 1.4 m/s along x, crossing at 1.6 m/s along -y
    walking = (t > 2) & (t < 9)
    assert abs(a["vx_mps"][walking].mean() - 1.4) < 0.02
    crossing = (t > 23) & (t < 26)
    assert abs(a["vy_mps"][crossing].mean() + 1.6) < 0.02


def _cut(scene: scripted.Scene, t_cut: float) -> scripted.Scene:
    def before(df: pd.DataFrame) -> pd.DataFrame:
        return df[df["t_s"] <= t_cut]
    return scripted.Scene(before(scene.pedestrians), before(scene.vehicles),
                          before(scene.gaze), scene.sessions)


def test_no_future_data_in_gap_features() -> None:
    scene = base_scene(seed=6)
    full = _gaps(scene)
    assert len(full) == 4
    for _, gap in full.iterrows():
        cut = _gaps(_cut(scene, gap["gap_start_s"]))
        row = cut[np.isclose(cut["gap_start_s"], gap["gap_start_s"])]
        assert len(row) == 1, (gap["gap_start_s"], cut["gap_start_s"].tolist())
        for col in [*FEATURES, "action_at_start", "next_vehicle_id", "ped_x_m", "ped_y_m"]:
            assert row[col].iloc[0] == gap[col] or (
                pd.isna(row[col].iloc[0]) and pd.isna(gap[col])), col


def test_session_without_gaze_gives_nan_and_is_reported() -> None:
    out, rep = extract(base_scene(seed=7, gaze=False).tables())
    assert out["gaps"]["gaze_ratio"].isna().all()
    assert rep["sessions_without_gaze"] == ["s1"]
    assert rep["sessions"][0]["gaps_gaze_ratio_nan"] == 4
    # the other features do not depend on gaze
    assert len(out["gaps"]) == 4


def test_several_pedestrians_both_sides_no_vehicle_session() -> None:
    a = base_scene(seed=8, pedestrian_id="north")
    b = base_scene(seed=9, mirror_y=True, pedestrian_id="south")
    # a third pedestrian walking the other way: the base scene reflected in x (approaching
    # from downstream); vehicles still drive towards +x, so its gap starts differ
    c = base_scene(seed=10, pedestrian_id="west")
    c_peds = c.pedestrians.assign(x_m=-c.pedestrians["x_m"])
    peds = pd.concat([a.pedestrians, b.pedestrians, c_peds], ignore_index=True)
    quiet = base_scene(seed=11, session_id="s2")
    tables = {
        "pedestrians": pd.concat([peds, quiet.pedestrians], ignore_index=True),
        "vehicles": a.vehicles,  # none in s2
        "gaze": pd.concat([a.gaze, quiet.gaze], ignore_index=True),
        "sessions": pd.concat([a.sessions, quiet.sessions], ignore_index=True),
    }
    out, rep = extract(tables)
    gaps, cr = out["gaps"], out["crossings"]
    by = {s["session_id"]: s for s in rep["sessions"]}
    assert by["s1"]["pedestrians"] == 3 and by["s2"]["vehicles"] == 0
    assert by["s2"]["gaps_evaluated"] == 0 and by["s2"]["crossings"] == 1
    ids = cr[cr["session_id"] == "s1"].set_index("pedestrian_id")["crossing_id"]
    assert sorted(ids) == [1, 2, 3]  # numbered per session
    for pid in ("north", "south"):
        _check_against_hand(gaps[gaps["pedestrian_id"] == pid].reset_index(drop=True),
                            int(ids[pid]))
    west = gaps[gaps["pedestrian_id"] == "west"]
    assert west["accepted"].sum() == 1 and (west["ped_x_m"].abs() < 3).all()
    assert set(cr["direction"][cr["session_id"] == "s1"]) == {-1, 1}
    assert cr.groupby(["session_id", "pedestrian_id"]).size().tolist() == [1, 1, 1, 1]
    quiet_c = cr[cr["session_id"] == "s2"].iloc[0]
    assert np.isnan(quiet_c["accepted_gap_s"]) and pd.isna(quiet_c["vehicle_stopped"])
    act = out["actions"]
    west_a = act[act["pedestrian_id"] == "west"]
    t = west_a["t_s"].to_numpy()
    assert (west_a["action"].to_numpy()[(t > 1) & (t < 9.5)] == "approach").all()
    assert (west_a["action"].to_numpy()[(t > 27.5) & (t < 36)] == "walkaway").all()


def test_stopped_vehicle_is_flagged_not_infinite() -> None:
    scene = base_scene(seed=12)
    v = scene.vehicles
    # v4 stops 5 m before the crosswalk from t = 22 until t = 27.5, then drives on
    m = v["vehicle_id"] == "v4"
    t = v.loc[m, "t_s"].to_numpy()
    x_stop = -5.5
    x = np.where(t < 22.0, x_stop - 15.6 * (22.0 - t),
                 np.where(t < 27.5, x_stop, x_stop + 15.6 * (t - 27.5)))
    speed = np.where((t >= 22.0) & (t < 27.5), 0.0, 15.6)
    v = v.copy()
    v.loc[m, "x_m"] = x
    v.loc[m, "speed_mps"] = speed
    scene.vehicles = v
    out, _ = extract(scene.tables())
    c = out["crossings"].iloc[0]
    assert c["vehicle_stopped"] and c["gap_vehicle_id"] == "v4"
    assert np.isfinite(c["accepted_gap_s"])
    entry = scripted.T_CROSS + (scripted.KERB_Y - scripted.HALF) / scripted.CROSS_V
    # it drives off at 27.5 from 5 m behind x = -0.5 and catches up with the pedestrian,
    # who walks away at 1.4 m/s from x = -0.5 since T_OFF
    catch = (5.0 + scripted.WALK * (27.5 - scripted.T_OFF)) / (15.6 - scripted.WALK)
    assert abs(c["accepted_gap_s"] - (27.5 + catch - entry)) < 0.1
