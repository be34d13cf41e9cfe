"""Hand-computed scenes: the gap running at zone entry, crossing ids per session, headings."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.features.gaps import trailing_heading
from pedcli.features.stage import extract
from tests.features import scripted
from tests.features.scripted import WALK_ON_CROSS, WALK_ON_ENTRY, base_scene, walk_on_scene


def test_walk_on_crosser_accepts_the_gap_running_at_zone_entry() -> None:
    # v0 (10 m/s, passing x = 0 at t = 2) passes the walker at x = -13.6 (t = 0.64), far
    # from the crosswalk: that gap's start is not evaluated. v1 (10 m/s, x = 0 at t = 20)
    # passes the walker only after the crossing. At the entry (x = -3, t = 8.214) v1 is at
    # 10 * (8.214 - 20) = -117.86, 114.86 m behind the walker.
    out, report = extract(walk_on_scene([(2.0, 10.0), (20.0, 10.0)]).tables())
    gaps = out["gaps"]
    assert len(gaps) == 1, gaps
    g = gaps.iloc[0]
    assert g["evaluated_at"] == "zone_entry" and bool(g["accepted"])
    assert abs(g["gap_start_s"] - WALK_ON_ENTRY) < 0.05
    assert abs(g["pass_time_s"] - 5.5 / 8.6) < 0.05
    assert g["opening_vehicle_id"] == "v0" and g["closing_vehicle_id"] == "v1"
    assert abs(g["av_distance_m"] - (10.0 * (20.0 - WALK_ON_ENTRY) - 3.0)) < 1.0
    assert abs(g["av_speed_mps"] - 10.0) < 1e-9
    assert g["wait_time_s"] == 0.0 and g["gaze_ratio"] == 0.0
    assert abs(g["ped_speed_mps"] - scripted.WALK) < 0.1
    assert abs(g["curb_distance_m"] - (scripted.KERB_Y - scripted.HALF)) < 0.05
    assert abs(g["cw_distance_m"] - np.hypot(3.0, scripted.KERB_Y - scripted.HALF)) < 0.05
    # the crossing starts as the walker turns onto the road at t = 10 (guards' onset)
    assert abs(g["crossing_delay_s"] - (WALK_ON_CROSS - WALK_ON_ENTRY)) < 0.3
    assert g["crossing_id"] == 1 and out["crossings"]["crossing_id"].tolist() == [1]
    s = report["sessions"][0]
    assert s["gaps_evaluated_at_zone_entry"] == 1 and s["gaps_accepted_at_zone_entry"] == 1
    assert s["crossings_without_accepted_gap"] == 0


def test_zone_entry_before_any_vehicle_passed_has_no_opening_vehicle() -> None:
    out, _ = extract(walk_on_scene([(20.0, 10.0)]).tables())
    g = out["gaps"]
    assert g["evaluated_at"].tolist() == ["zone_entry"] and g["accepted"].tolist() == [True]
    assert g["opening_vehicle_id"].isna().all() and g["pass_time_s"].isna().all()
    assert g["closing_vehicle_id"].tolist() == ["v0"]


def test_no_vehicle_at_all_gives_no_gap_and_is_counted() -> None:
    scene = walk_on_scene([(20.0, 10.0)])
    scene.vehicles = scene.vehicles.iloc[0:0]
    out, report = extract(scene.tables())
    assert len(out["gaps"]) == 0 and len(out["crossings"]) == 1
    assert report["sessions"][0]["zone_entries_without_traffic"] == 1
    assert report["sessions"][0]["crossings_without_accepted_gap"] == 1


def test_gap_after_the_last_vehicle_is_kept_without_av_features() -> None:
    # v0 passes the walker (10 (t - 3) = -14.5 + 1.4 t: t = 1.80) before the entry;
    # none follows: the running gap is evaluated with NaN AV distance and speed
    out, report = extract(walk_on_scene([(3.0, 10.0)]).tables())
    g = out["gaps"]
    assert g["evaluated_at"].tolist() == ["zone_entry"] and g["accepted"].tolist() == [True]
    assert g["av_distance_m"].isna().all() and g["gap_end_s"].isna().all()
    assert report["sessions"][0]["gaps_without_next_vehicle"] == 1


def test_a_gap_evaluated_at_its_start_is_not_evaluated_again_at_entry() -> None:
    # base scene: one entry (t = 8.214) during the gap opened at 4 (not evaluated then);
    # the waiting pedestrian never leaves the evaluated states, so no other entry row
    gaps = extract(base_scene(seed=2).tables())[0]["gaps"]
    assert gaps["evaluated_at"].value_counts().to_dict() == {"gap_start": 3, "zone_entry": 1}
    assert gaps["opening_vehicle_id"].is_unique


def test_crossing_ids_are_numbered_per_session_by_start_time() -> None:
    # the waiting pedestrian "a" crosses at t = 22, the walker "w" at t = 10: w's crossing is 1
    base = base_scene(seed=1, pedestrian_id="a")
    walker = walk_on_scene([(20.0, 10.0)], seed=1, pedestrian_id="w")
    tables = base.tables()
    tables["pedestrians"] = pd.concat([base.pedestrians, walker.pedestrians],
                                      ignore_index=True)
    out, report = extract(tables)
    cr = out["crossings"].set_index("pedestrian_id")["crossing_id"]
    assert cr.to_dict() == {"a": 2, "w": 1}
    g = out["gaps"]
    assert set(g.loc[g["pedestrian_id"] == "a", "crossing_id"]) == {2}
    w = g[g["pedestrian_id"] == "w"]
    assert set(w.loc[w["gap_start_s"] < WALK_ON_CROSS, "crossing_id"]) == {1}
    assert w.loc[w["gap_start_s"] > WALK_ON_CROSS + 5, "crossing_id"].isna().all()
    assert report["sessions"][0]["crossings_without_accepted_gap"] == 0


def test_heading_ignores_a_noisy_frame_of_a_slow_car() -> None:
    # a car creeping at 0.5 m/s along -x at 25 Hz (2 cm a frame) with one frame jumping back
    t = np.arange(0.0, 3.0, 0.04)
    x = 10.0 - 0.5 * t
    x[40] += 0.05
    h = trailing_heading(t, x, 1.0)
    assert x[40] - x[39] > 0  # one frame's step points +x there
    assert h[0] == 1.0 and (h[1:] == -1.0).all()  # no displacement yet at the first sample
    stopped = np.r_[x[:30], np.full(20, x[29])]
    assert (trailing_heading(t[:50], stopped, 1.0)[30:] == -1.0).all()  # standing: held
