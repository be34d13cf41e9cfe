"""Hand-computed scenes: the gap running at zone entry, crossing ids per session, headings."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.features.gaps import trailing_heading
from pedcli.features.stage import extract
from tests.features import scripted
from tests.features.scripted import (
    WALK_ON_CROSS,
    WALK_ON_ENTRY,
    WALK_ON_OFF,
    base_scene,
    walk_on_scene,
)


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


# --- a round trip: the walk-on crossing, a walk away to x = turn_x, the walk back --------------
# After the first crossing (y 3.8 -> -3.8, t 10 -> 14.75) the pedestrian walks away along +x
# at 1.4 m/s to x = turn_x, turns at once and walks back to x = 0.5 on the far kerb, crosses
# straight back (1.6 m/s) and walks away along -x. v0 passes x = 0 at t = 15.5 (the pedestrian
# walking away: that start is not evaluated); v1 passes long after the second crossing.
def _round_trip_position(turn_x: float) -> tuple[list[float], list[float], list[float]]:
    t_turn = WALK_ON_OFF + (turn_x - scripted.WAIT_X) / scripted.WALK
    t_back = t_turn + (turn_x - 0.5) / scripted.WALK
    t_off2 = t_back + 2 * scripted.KERB_Y / scripted.CROSS_V
    tk = [0.0, WALK_ON_CROSS, WALK_ON_OFF, t_turn, t_back, t_off2, t_off2 + 10.0]
    xk = [-14.5, scripted.WAIT_X, scripted.WAIT_X, turn_x, 0.5, 0.5, 0.5 - 14.0]
    yk = [scripted.KERB_Y, scripted.KERB_Y, -scripted.KERB_Y, -scripted.KERB_Y,
          -scripted.KERB_Y, scripted.KERB_Y, scripted.KERB_Y]
    return tk, xk, yk


def _round_trip_scene(turn_x: float) -> scripted.Scene:
    rng = np.random.default_rng(3)
    tk, xk, yk = _round_trip_position(turn_x)
    t_end = tk[-1]
    tp = scripted.sample_times(t_end, 60.0, rng, 0.004, 0.05)
    peds = pd.DataFrame({"session_id": "s1", "pedestrian_id": "trip", "t_s": tp,
                         "x_m": np.interp(tp, tk, xk) + rng.normal(0, 0.01, len(tp)),
                         "y_m": np.interp(tp, tk, yk) + rng.normal(0, 0.01, len(tp))})
    veh = pd.concat([scripted.vehicle_rows("s1", "v0", 15.5, 10.0, t_end),
                     scripted.vehicle_rows("s1", "v1", t_end - 1.0, 10.0, t_end)],
                    ignore_index=True)
    gz = pd.DataFrame({"session_id": "s1", "t_s": np.arange(0.0, t_end, 1 / 90.0),
                       "target_kind": "sidewalk", "target_id": None})
    return scripted.Scene(peds, veh, gz, pd.DataFrame([scripted.session_row("s1")]))


def test_an_approach_that_starts_inside_the_zone_is_no_zone_entry() -> None:
    # the turn at x = 2 (inside |x| < 3): walk away -> approach there is no entry, so the gap
    # v0 opened while the pedestrian walked away is not evaluated (before: evaluated at the
    # turn and accepted); the only entry is the first approach's, walking in from x = -14.5
    out, report = extract(_round_trip_scene(2.0).tables())
    gaps = out["gaps"]
    assert len(out["crossings"]) == 2
    assert (gaps["opening_vehicle_id"] == "v0").sum() == 0, gaps
    assert gaps["evaluated_at"].tolist() == ["zone_entry"]
    assert abs(gaps["gap_start_s"].iloc[0] - WALK_ON_ENTRY) < 0.05
    assert report["sessions"][0]["gaps_evaluated_at_zone_entry"] == 1


def test_an_approach_that_enters_the_zone_from_outside_is_a_zone_entry() -> None:
    # the turn at x = 6 (outside): walking back, the pedestrian enters the zone at x = 3, with
    # v0's gap running: evaluated there and accepted by the second crossing
    turn_x = 6.0
    tk, _, _ = _round_trip_position(turn_x)
    t_entry = tk[3] + (turn_x - 3.0) / scripted.WALK
    out, report = extract(_round_trip_scene(turn_x).tables())
    gaps = out["gaps"]
    assert len(out["crossings"]) == 2
    g = gaps[gaps["opening_vehicle_id"] == "v0"]
    assert len(g) == 1, gaps
    assert g["evaluated_at"].iloc[0] == "zone_entry" and bool(g["accepted"].iloc[0])
    assert abs(g["gap_start_s"].iloc[0] - t_entry) < 0.1
    assert abs(g["cw_distance_m"].iloc[0] - np.hypot(3.0, scripted.KERB_Y - scripted.HALF)) < 0.1
    assert report["sessions"][0]["gaps_evaluated_at_zone_entry"] == 2


def test_a_pedestrian_arriving_inside_the_zone_is_a_zone_entry_before_its_first_crossing() -> None:
    # the track begins at x = 1 walking away from the crosswalk (+x, walk away) for 1 s, turns
    # inside the zone (x = 2.4) and walks back to x = 0.5, crossing at once: before any
    # crossing the turn is the pedestrian arriving (as on the DUT clips), so the gap v0 opened
    # at t = 0.5 is evaluated there and accepted
    tk = [0.0, 1.0, 1.0 + 1.9 / scripted.WALK]
    t_cross_end = tk[-1] + 2 * scripted.KERB_Y / scripted.CROSS_V
    tk += [t_cross_end, t_cross_end + 8.0]
    xk = [1.0, 1.0 + scripted.WALK, 0.5, 0.5, 0.5 + 8.0 * scripted.WALK]
    yk = [scripted.KERB_Y, scripted.KERB_Y, scripted.KERB_Y, -scripted.KERB_Y,
          -scripted.KERB_Y]
    rng = np.random.default_rng(4)
    tp = scripted.sample_times(tk[-1], 60.0, rng, 0.004, 0.05)
    peds = pd.DataFrame({"session_id": "s1", "pedestrian_id": "arr", "t_s": tp,
                         "x_m": np.interp(tp, tk, xk) + rng.normal(0, 0.01, len(tp)),
                         "y_m": np.interp(tp, tk, yk) + rng.normal(0, 0.01, len(tp))})
    veh = pd.concat([scripted.vehicle_rows("s1", "v0", 0.5, 10.0, tk[-1]),
                     scripted.vehicle_rows("s1", "v1", tk[-1] - 0.5, 10.0, tk[-1])],
                    ignore_index=True)
    gz = pd.DataFrame({"session_id": "s1", "t_s": np.arange(0.0, tk[-1], 1 / 90.0),
                       "target_kind": "sidewalk", "target_id": None})
    scene = scripted.Scene(peds, veh, gz, pd.DataFrame([scripted.session_row("s1")]))
    out, _ = extract(scene.tables())
    g = out["gaps"][out["gaps"]["opening_vehicle_id"] == "v0"]
    assert len(g) == 1, out["gaps"]
    assert g["evaluated_at"].iloc[0] == "zone_entry" and bool(g["accepted"].iloc[0])
    assert 1.0 <= g["gap_start_s"].iloc[0] <= 2.0
