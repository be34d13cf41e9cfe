"""The study protocol, checked from the logs of simulated sessions (crosswalk frame)."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.simulate.decision import load_params
from pedcli.simulate.study import SessionResult, SessionSpec, simulate_session
from pedcli.simulate.vehicles import BEHAVIOURS
from tests.simulate.conftest import SEED, action_at, crossing_starts, crosswalk_frame

FULL, FULL_SD = load_params()["task"]["full_speed_mps"]  # each vehicle's full speed ~ N(.,.)
SLOWEST_FULL = FULL - 5 * FULL_SD
DEFENSIVE_AMAX = BEHAVIOURS["defensive"].max_accel_mps2  # stops follow v <= sqrt(1.6 a d)


def _vehicle_tracks(res: SessionResult) -> dict[str, tuple[np.ndarray, ...]]:
    v = res.log.vehicles
    x, _ = crosswalk_frame(res, v)
    out = {}
    for vid, idx in v.groupby("vehicle_id").indices.items():
        out[vid] = (v["t_s"].to_numpy()[idx], x[idx], v["speed_mps"].to_numpy()[idx],
                    v["lane"].to_numpy()[idx])
    return out


def _ped(res: SessionResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = res.log.pedestrians
    x, y = crosswalk_frame(res, p)
    return p["t_s"].to_numpy(), x, y


def test_six_crossings_in_order(small_study):
    """approach -> (wait) -> cross -> walk away six times; an aborted attempt (the
    pedestrian steps onto the road and back) is cross -> wait (standing on the road) ->
    cross (stepping back) -> wait, before the crossing's completed cross."""
    n_aborts = 0
    for res in small_study.values():
        acts = res.log.truth_actions["action"].tolist()
        assert len(crossing_starts(res)) == 6
        i = 0
        while i < len(acts):
            a = acts[i]
            if a == "cross":
                assert acts[i - 1] in ("approach", "wait")
                if acts[i + 1] == "wait":  # an aborted attempt
                    assert acts[i + 2:i + 4] == ["cross", "wait"]
                    n_aborts += 1
                    i += 4
                    continue
                assert acts[i + 1] == "walkaway"
            if a == "wait":
                assert acts[i - 1] == "approach"
            i += 1
    assert n_aborts == sum(r.summary["aborts"] for r in small_study.values())


def test_spawn_gaps_are_3_or_5_s(small_study):
    for res in small_study.values():
        spawns = []
        for t, x, v, _lane in _vehicle_tracks(res).values():
            if x[0] < -148.0:  # first seen at the spawn point (not a warm-up vehicle)
                spawns.append(t[0] - (x[0] + 150.0) / max(v[0], 0.1))
        spawns = np.sort(spawns)
        d = np.diff(spawns)
        assert len(d) > 20
        near3 = np.abs(d - 3.0) < 0.06
        near5 = np.abs(d - 5.0) < 0.06
        assert np.all(near3 | near5), d[~(near3 | near5)]
        assert near3.any() and near5.any()


def test_spawn_speed_and_both_lanes(small_study):
    for res in small_study.values():
        tracks = _vehicle_tracks(res)
        first = [(x[0], v[0], lane[0]) for _t, x, v, lane in tracks.values() if x[0] < -148]
        speeds = np.asarray([v for _x, v, _l in first])
        assert (np.abs(speeds - FULL) < 5 * FULL_SD).all()
        assert len(speeds) < 10 or 0.4 * FULL_SD < speeds.std() < 2.0 * FULL_SD
        assert {lane for _x, _v, lane in first} == {1, 2}


def _speeds_near_waiting_ped(res: SessionResult, dist_m: float) -> list[float]:
    """Minimum speed of each vehicle within ``dist_m`` upstream of the pedestrian, for the
    vehicles whose whole approach from ``dist_m`` until passing happened while the
    pedestrian waited in Table I's wait area (so the vehicle had its full reaction distance
    to react; a pedestrian waiting beyond |x| < 3 m is on the sidewalk for Table I)."""
    from pedcli.simulate.vehicles import pedestrian_zone  # Table I's zones

    tp, xp, yp = _ped(res)
    out = []
    for t, x, v, _lane in _vehicle_tracks(res).values():
        xpi = np.interp(t, tp, xp)
        ypi = np.interp(t, tp, yp)
        act = action_at(res, t)
        d = xpi - x
        sel = (d > 0.0) & (d < dist_m)
        in_wait = all(pedestrian_zone(float(a), float(b)) == "wait"
                      for a, b in zip(xpi[sel], ypi[sel], strict=True))
        if sel.sum() > 5 and (act[sel] == "wait").all() and in_wait \
                and d[sel].max() > dist_m - 2.0 and d[sel].min() < 1.0:
            out.append(float(v[sel].min()))
    return out


def _more_sessions(condition: str) -> list[SessionResult]:
    """The ``condition`` sessions of participants 3-12 (seed SEED): pooled where the small
    study's two participants may not wait long enough (0.3 s each)."""
    return [simulate_session(SessionSpec(p, condition, SEED)) for p in range(3, 13)]


def _longest_wait_s(res: SessionResult) -> float:
    ev = res.log.truth_actions
    t = ev["t_s"].to_numpy()
    return max([t[j + 1] - t[j] for j in range(len(ev) - 1) if ev["action"].iloc[j] == "wait"],
               default=0.0)


def test_defensive_slows_near_waiting_pedestrian_aggressive_does_not(small_study):
    # pooled over both participants: a participant may not wait long enough in a condition
    dfn, nrm, agg = ([v for p in (1, 2) for v in _speeds_near_waiting_ped(
        small_study[(p, cond)], dist)] for cond, dist in
        (("defensive", 50.0), ("normal", 30.0), ("aggressive", 50.0)))
    # aggressive vehicles pass 50 m in 3.2 s and normal ones 30 m in about 3 s: few waits
    # span a whole approach, so more participants' sessions are pooled too
    agg += [v for r in _more_sessions("aggressive") for v in _speeds_near_waiting_ped(r, 50.0)]
    nrm += [v for r in _more_sessions("normal") for v in _speeds_near_waiting_ped(r, 30.0)]
    assert dfn and nrm and agg
    assert max(dfn) <= 4.0 + 0.3  # slow speed 4 m/s (Table I)
    assert max(nrm) <= 7.0 + 0.5  # slow speed 7 m/s
    assert min(agg) >= SLOWEST_FULL  # full speed past a waiting pedestrian


def test_defensive_reaction_starts_within_50_m(small_study):
    """A defensive vehicle is still at full speed beyond 50 m and brakes inside 50 m."""
    braked = 0
    # pooled over both participants: how long one participant waits is the draw's
    for res in (small_study[(1, "defensive")], small_study[(2, "defensive")]):
        tp, xp, _ = _ped(res)
        for t, x, v, _lane in _vehicle_tracks(res).values():
            xpi = np.interp(t, tp, xp)
            act = action_at(res, t)
            d = xpi - x
            far = (act == "wait") & (d > 52.0) & (d < 80.0)
            # far upstream of a waiting pedestrian it drives at full speed unless queueing
            if far.any() and v[far].min() < SLOWEST_FULL:
                continue
            near = (act == "wait") & (d > 0) & (d < 50.0)
            if near.sum() > 5 and v[near].min() < 10.0:
                braked += 1
    assert braked >= 3


def test_stop_for_pedestrian_in_lane_keeps_stopped_distance(small_study):
    stopped = 0
    # defensive vehicles stop 3 m short of a pedestrian on the road (participants 3-6 pooled:
    # a crossing in front of a vehicle close enough to stop is not in every session)
    sessions = [small_study[(p, "defensive")] for p in (1, 2)]
    sessions += [simulate_session(SessionSpec(p, "defensive", SEED)) for p in range(3, 7)]
    for res in sessions:
        tp, xp, yp = _ped(res)
        for t, x, v, _lane in _vehicle_tracks(res).values():
            xpi = np.interp(t, tp, xp)
            ypi = np.interp(t, tp, yp)
            on_road = np.abs(ypi) < 3.5
            sel = on_road & (v < 0.05) & (xpi - x > 0) & (xpi - x < 30)
            if not sel.any():
                continue
            first = np.flatnonzero(sel)[0]
            # where it was when the pedestrian stepped onto the road: a vehicle (slowed to
            # 4 m/s for a waiting pedestrian) that was already closer than its stopping
            # distance plus the 3 m cannot keep them (it stops as soon as it can)
            entry = first
            while entry > 0 and on_road[entry - 1]:
                entry -= 1
            room = v[entry] ** 2 / (1.6 * DEFENSIVE_AMAX) + 3.0
            if xpi[entry] - x[entry] < room:
                continue
            stopped += 1
            # the first vehicle of a queue comes to rest about 3 m from the pedestrian
            # (afterwards a pedestrian crossing diagonally may walk towards it)
            assert xpi[first] - x[first] > 3.0 - 0.5
    assert stopped >= 1


def test_no_vehicle_passes_through_another(small_study):
    for res in small_study.values():
        v = res.log.vehicles
        x, _ = crosswalk_frame(res, v)
        df = v.assign(xc=x)
        for (_t, _lane), grp in df.groupby(["t_s", "lane"]):
            if len(grp) > 1:
                xs = np.sort(grp["xc"].to_numpy())
                assert np.diff(xs).min() > 4.5 + 0.4


def test_gap_starts_are_vehicle_passes(small_study):
    """At each truth gap start a vehicle's front is at the pedestrian's x."""
    for res in small_study.values():
        tp, xp, _ = _ped(res)
        tracks = _vehicle_tracks(res)
        for gs in res.log.truth_gaps["gap_start_s"]:
            xpi = np.interp(gs, tp, xp)
            best = min(abs(np.interp(gs, t, x) - xpi) for t, x, _v, _l in tracks.values()
                       if t[0] <= gs <= t[-1])
            assert best < 0.6


def test_every_crossing_has_one_accepted_gap(small_study):
    for res in small_study.values():
        g = res.log.truth_gaps
        cross_t = crossing_starts(res)
        acc = g.loc[g["accepted"], "gap_start_s"].to_numpy()
        assert len(acc) == len(cross_t)
        starts = g["gap_start_s"].to_numpy()
        for a in acc:
            c = cross_t[cross_t >= a].min()
            nxt = starts[starts > a]
            assert len(nxt) == 0 or c < nxt.min()  # crossing began before the next gap


def test_gaps_evaluated_only_in_wait_or_decision_zone(small_study):
    for res in small_study.values():
        g = res.log.truth_gaps
        act = action_at(res, g["gap_start_s"].to_numpy())
        assert set(act) <= {"wait", "approach"}
        appr = act == "approach"
        # cw_distance_m is the distance to the crosswalk's kerb point: hypot(x, curb)
        along = np.sqrt(g["cw_distance_m"] ** 2 - g["curb_distance_m"] ** 2)
        assert (along[appr] < res.log.scene.decision_zone_m + 1e-6).all()
        assert (g.loc[appr, "wait_time_s"] == 0).all()


def test_waiting_pedestrians_sway_and_step_slowly(small_study):
    """Nobody stands exactly still: true waiting speeds at gap starts are small but not zero
    (the sway's speed, Rayleigh-distributed with median about 1.18 x its per-axis sd)."""
    import pandas as pd

    sway = load_params()["pedestrian"]["waiting"]["sway_speed_sd_mps"]
    more = [*_more_sessions("normal"), *_more_sessions("defensive")]  # enough long waits
    g = pd.concat([r.log.truth_gaps for r in [*small_study.values(), *more]])
    # rejected gaps: an accepting pedestrian may already be setting off (a rolling start)
    v = g.loc[(g["wait_time_s"] > 1.01) & ~g["accepted"], "ped_speed_mps"].to_numpy()
    assert len(v) > 20
    assert (v > 0).all()
    assert 0.5 * sway < np.median(v) < 0.1
    assert np.quantile(v, 0.99) < 0.6  # sway and small steps, no walking


def test_truth_features_are_sane(small_study):
    import pandas as pd

    all_gaps = pd.concat([r.log.truth_gaps for r in small_study.values()])
    # the accepted gaps are the likelier ones
    acc = all_gaps["accepted"].to_numpy(dtype=bool)
    assert all_gaps["p_accept"][acc].mean() > all_gaps["p_accept"][~acc].mean() + 0.2
    for res in small_study.values():
        g = res.log.truth_gaps
        assert (g["av_distance_m"] > 0).all()
        assert g["av_speed_mps"].between(0, FULL + 5 * FULL_SD).all()
        assert g["gaze_ratio"].between(0, 1).all()
        assert g["p_accept"].between(0, 1).all()


def test_sensor_rates_jitter_drops_and_noise(small_study):
    for res in small_study.values():
        s = res.summary
        assert 30 <= s["tracker_rate_hz"] <= 90
        assert 60 <= s["eye_rate_hz"] <= 120
        dt = np.diff(res.log.pedestrians["t_s"].to_numpy())
        period = 1.0 / s["tracker_rate_hz"]
        assert np.all(dt > 0)
        assert np.median(dt) == pytest.approx(period, rel=0.05)
        assert dt.std() > 1e-4  # jitter
        assert (dt > 1.5 * period).sum() > 0  # dropped samples
        gdt = np.diff(res.log.gaze["t_s"].to_numpy())
        assert np.median(gdt) == pytest.approx(1.0 / s["eye_rate_hz"], rel=0.05)
    # tracker resolution: logged positions (world frame) lie on its grid; while waiting most
    # consecutive positions repeat (the sway and the sub-millimetre noise stay within a cell
    # between two samples), and the others differ by about one cell
    sens = load_params()["sensors"]
    res_m = sens["tracker_resolution_m"]
    assert sens["tracker_noise_sd_m"] < 0.1 * res_m
    res = max(small_study.values(), key=_longest_wait_s)  # the small study's longest wait
    p = res.log.pedestrians
    for col in ("x", "y"):
        cells = p[col].to_numpy() / res_m
        assert np.abs(cells - np.round(cells)).max() < 1e-6
    tp, _xp, _yp = _ped(res)
    act = action_at(res, tp)
    ev = res.log.truth_actions
    waits = ev.index[ev["action"] == "wait"]
    i = max(waits, key=lambda j: ev["t_s"][j + 1] - ev["t_s"][j])
    t0, t1 = ev["t_s"][i] + 0.5, ev["t_s"][i + 1] - 0.1
    sel = ((tp > t0) & (tp < t1) & (act == "wait")).nonzero()[0]
    assert len(sel) > 10
    wx, wy = p["x"].to_numpy()[sel], p["y"].to_numpy()[sel]
    moved = np.hypot(np.diff(wx), np.diff(wy))
    assert (moved == 0).mean() > 0.5
    assert moved.max() < 2.5 * res_m


def test_gaze_looks_at_vehicles_more_while_waiting(small_study):
    share = {"wait": [], "walkaway": []}
    for res in small_study.values():
        gz = res.log.gaze
        act = action_at(res, gz["t_s"].to_numpy())
        veh = (gz["target_kind"] == "vehicle").to_numpy()
        for a in share:
            if (act == a).any():  # a session may never wait (every gap accepted walking up)
                share[a].append(veh[act == a].mean())
        assert set(gz["target_kind"]) <= {"vehicle", "road", "sidewalk", "other", "none"}
        ids = gz.loc[gz["target_kind"] == "vehicle", "target_id"]
        assert ids.notna().all() and set(ids) <= set(res.log.vehicles["vehicle_id"])
    # walking away the share is everyone's (sensors.gaze.vehicle_share_fixed), waiting it is
    # the participant's (mean 0.69)
    fixed = load_params()["sensors"]["gaze"]["vehicle_share_fixed"]["walkaway"]
    assert np.mean(share["walkaway"]) == pytest.approx(fixed, abs=0.05)
    assert np.mean(share["wait"]) > np.mean(share["walkaway"]) + 0.1


def test_world_frame_is_not_the_crosswalk_frame(small_study):
    res = small_study[(1, "normal")]
    sc = res.log.scene
    assert sc.origin_xy_m != (0.0, 0.0) and sc.road_heading_rad % (np.pi / 2) != 0
    _, _, y = _ped(res)
    assert np.abs(y).min() > 0 and np.abs(y).max() < 3.5 + 4.0  # on sidewalks and road


def _last_pass_before(tracks: dict[str, tuple[np.ndarray, ...]], t0: float, tp: np.ndarray,
                      xp: np.ndarray) -> float:
    """Time (s) of the last vehicle pass of the pedestrian's x before ``t0`` (-inf: none)."""
    last = -np.inf
    for t, x, _v, _l in tracks.values():
        m = t < t0
        if m.sum() < 2:
            continue
        d = x[m] - np.interp(t[m], tp, xp)
        k = np.flatnonzero((d[:-1] < 0) & (d[1:] >= 0))
        if len(k):
            last = max(last, float(t[m][k[-1] + 1]))
    return last


def test_set_off_from_the_ball_box_is_not_timed_to_a_vehicle_pass(small_study):
    """After the pause at the ball box the pedestrian sets off whenever the pause is over
    (the real first gap of a crossing is the first pass after the set-off, met under way):
    the approach starts fall anywhere in the pass cycle, not just after a pass."""
    since, until = [], []
    for res in small_study.values():
        tp, xp, _ = _ped(res)
        tracks = _vehicle_tracks(res)
        ev = res.log.truth_actions
        for t0 in ev.loc[ev["action"] == "approach", "t_s"].to_numpy()[1:]:
            since.append(t0 - _last_pass_before(tracks, t0, tp, xp))
            until.append(_last_pass_before(tracks, t0 + 1.0, tp, xp) - t0)
    since_a, until_a = np.asarray(since), np.asarray(until)
    # no vehicle passes while pedcli's labels catch up with the set-off (set_off_clear_s)
    lo, hi = load_params()["pedestrian"]["set_off_clear_s"]
    assert not ((until_a > lo + 0.1) & (until_a < hi - 0.1)).any()
    assert len(since_a) == 30 and np.isfinite(since_a).all()
    # a pass-timed set-off would put them all within a step (0.1 s, at 10 Hz) of a pass
    assert (since_a > 0.5).mean() > 0.6
    assert np.median(since_a) > 0.8


def test_approach_drifts_to_the_kerb_over_the_fitted_stretch():
    """The approach moves in from the walking line to the waiting distance over the last
    ``approach_drift_m`` before the wait point, straight (a linear kerb distance there)."""
    from pedcli.simulate import pedestrian as ped

    traits = ped.Traits(1.4, 1.2, 2.0, 0.6, 0.7, 0.0)
    drift = float(load_params()["pedestrian"]["approach_drift_m"])
    leg = ped.approach_leg((-10.4, -5.5), -1, 1, traits, 1.4, (-0.2, 0.6), (1.8, 0.6),
                           drift_m=drift)
    assert leg.px[1] == pytest.approx(-0.2 - drift)
    xs, curbs = [], []
    while not leg.done:
        leg.step(0.05)
        x, y = leg.position()
        xs.append(x)
        curbs.append(abs(y) - 3.5)
    x_a, c_a = np.asarray(xs), np.asarray(curbs)
    far = x_a < -0.2 - drift
    assert np.allclose(c_a[far], 2.0)
    inside = ~far
    expect = 0.6 + (2.0 - 0.6) * (-0.2 - x_a[inside]) / drift
    assert np.allclose(c_a[inside], expect, atol=1e-6)
    assert c_a[-1] == pytest.approx(0.6)


def test_approach_follows_the_fitted_speed_profile():
    """The approach speeds up at ``approach_accel_mps2``, brakes at ``approach_decel_mps2``
    to ``approach_kerb_speed_mps``, keeps it until the final deceleration's stopping
    distance, stops at the wait point, and its mean speed is still the leg's target; the
    walker's approach legs are built with these values."""
    from pedcli.simulate import pedestrian as ped
    from pedcli.simulate.scenario import GEOMETRY
    from pedcli.simulate.walker import Walker

    pp = load_params()["pedestrian"]
    a_up, b, vk, ds = (float(pp[k]) for k in ("approach_accel_mps2", "approach_decel_mps2",
                                              "approach_kerb_speed_mps",
                                              "decel_mps2"))
    traits = ped.Traits(1.4, 1.2, 1.5, 0.6, 0.7, 0.0)
    leg = ped.approach_leg((-10.4, -5.0), -1, 1, traits, 1.4, (-0.2, 0.6), (a_up, b),
                           drift_m=7.35, creep=(vk, ds))
    t, rows = 0.0, []
    while not leg.done:
        leg.step(0.01)
        t += 0.01
        rows.append((leg.remaining(), leg.v))
    rem, v = np.asarray(rows).T
    assert leg.length / t == pytest.approx(1.4, rel=0.02)
    assert v[49] == pytest.approx(a_up * 0.5, rel=1e-6)  # speeding up from rest
    walker = Walker(ped.Traits(1.4, 1.2, 1.5, 0.6, 0.7, 0.0), load_params()["pedestrian"],
                    np.random.default_rng(0), GEOMETRY, 2, 0.5)
    assert (walker.leg.accel, walker.leg.decel, walker.leg.creep) == (a_up, b, (vk, ds))
    after_peak = np.arange(v.size) > int(np.argmax(v))
    braking = after_peak & (rem > vk * vk / (2 * b) + 0.05) & (v < v.max() - 0.05)
    assert braking.sum() > 20
    assert np.allclose(v[braking], np.sqrt(2 * b * rem[braking]), atol=0.05)
    creeping = (rem < vk * vk / (2 * b) - 0.02) & (rem > vk * vk / (2 * ds) + 0.02)
    assert creeping.any() and np.allclose(v[creeping], vk, atol=0.02)
    assert v[-1] == 0.0 and rem[-1] == pytest.approx(0.0, abs=1e-6)
    # without the creep the same leg brakes all the way at b (the slow last stretch is new)
    plain = ped.approach_leg((-10.4, -5.0), -1, 1, traits, 1.4, (-0.2, 0.6), (a_up, b),
                             drift_m=7.35)
    while plain.remaining() > 0.15:
        plain.step(0.01)
    assert plain.v < 0.75 * vk  # the creep leg is at min(vk, sqrt(2 ds 0.15)) there


def test_steer_to_kerb_heads_for_the_steer_distance_from_where_the_walker_is():
    """Deciding to take the coming gap while approaching, the walker heads straight from its
    position for the wait point's x at ``approach_steer_curb_m`` from the kerb, keeping its
    speed and cruise speed; never further out than the wait point it had."""
    from pedcli.simulate import pedestrian as ped
    from pedcli.simulate.scenario import GEOMETRY
    from pedcli.simulate.walker import Walker

    pp = dict(load_params()["pedestrian"], approach_steer_curb_m=0.3)
    walker = Walker(ped.Traits(1.4, 1.2, 2.0, 1.6, 0.7, 0.0), pp, np.random.default_rng(3),
                    GEOMETRY, 2, 0.5)
    walker.wait_offset_m = 1.2
    for _ in range(100):
        walker.leg.step(0.05)
    before, v, cruise = walker.leg.position(), walker.leg.v, walker.leg.v_cruise
    x_end = walker.leg.px[-1]
    walker.steer_to_kerb()
    leg = walker.leg
    assert leg.position() == pytest.approx(before)
    assert (leg.v, leg.v_cruise) == (v, cruise)
    assert leg.px[-1] == x_end
    assert abs(leg.py[-1]) - GEOMETRY.half_width_m == pytest.approx(0.3)
    assert walker.wait_offset_m == pytest.approx(0.3)
    walker.pp = dict(pp, approach_steer_curb_m=3.0)  # further out than the wait point: kept
    walker.steer_to_kerb()
    assert abs(walker.leg.py[-1]) - GEOMETRY.half_width_m == pytest.approx(0.3)


def test_steer_to_kerb_turns_no_steeper_than_the_slope_limit():
    """Near the wait point the steer stops short of ``approach_steer_curb_m``: the kerb
    distance falls by at most ``approach_steer_max_slope`` per metre along the kerb (walking
    towards the road faster than along it, next to the kerb, is a crossing in pedcli's
    labels)."""
    from pedcli.simulate import pedestrian as ped
    from pedcli.simulate.scenario import GEOMETRY
    from pedcli.simulate.walker import Walker

    pp = dict(load_params()["pedestrian"], approach_steer_curb_m=0.1,
              approach_steer_max_slope=0.5)
    walker = Walker(ped.Traits(1.4, 1.2, 2.0, 1.6, 0.7, 0.0), pp, np.random.default_rng(3),
                    GEOMETRY, 2, 0.5)
    walker.wait_offset_m = 1.2
    while walker.leg.remaining() > 1.0:
        walker.leg.step(0.05)
    x, y = walker.leg.position()
    curb_now = abs(y) - GEOMETRY.half_width_m
    along = abs(walker.leg.px[-1] - x)
    walker.steer_to_kerb()
    curb_end = abs(walker.leg.py[-1]) - GEOMETRY.half_width_m
    assert curb_end == pytest.approx(max(0.1, curb_now - 0.5 * along))
    assert curb_end > 0.1 and (curb_now - curb_end) <= 0.5 * along + 1e-9


def test_approaching_pedestrians_who_take_the_gap_are_nearer_the_kerb():
    """Approaching pedestrians decide on the coming gap before it opens and those who take it
    head for the kerb, so the accepted approach gaps start nearer the kerb than without the
    steer (the real table's walk-ons at the same distance along the kerb: docs/simulator.md,
    Pedestrian)."""
    base = load_params()

    def walk_on_curbs(steer_m: float) -> np.ndarray:
        params = {**base, "pedestrian": {**base["pedestrian"], "approach_steer_curb_m": steer_m}}
        out = []
        for p in (1, 2, 3):
            for c in ("defensive", "normal", "aggressive"):
                res = simulate_session(SessionSpec(p, c, SEED), params)
                g = res.log.truth_gaps
                acc = g[g["accepted"] & (g["wait_time_s"] == 0) & (g["cw_distance_m"] < 4.0)]
                out.extend(acc["curb_distance_m"].tolist())
        return np.asarray(out)

    steered, plain = walk_on_curbs(0.1), walk_on_curbs(4.0)
    assert len(steered) >= 5 and len(plain) >= 5
    assert np.median(steered) < np.median(plain) - 0.15
