"""The hybrid automaton: guards, reset maps, gap starts on predicted states, sampling."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pedcli.predict.hybrid import HybridParams, crossing_draws, hash_uniform, predict_hybrid
from pedcli.predict.origins import concat_batches
from pedcli.predict.states import APPROACH, CROSS, WAIT, WALKAWAY, guard_states
from pedcli.tables import GAP_FEATURES
from tests.predict.helpers import RecordingModel, batch

HP = HybridParams(dt_s=0.1, n_steps=100, n_samples=0)
F = {n: i for i, n in enumerate(GAP_FEATURES)}


def test_guards_each_state():
    x = np.array([-5.0, 5.0, -5.0, 5.0, 0.0, 1.0])
    vx = np.array([1.4, -1.4, -1.4, 1.4, 0.05, 0.2])
    vy = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 1.5])
    assert guard_states(x, vx, vy).tolist() == [APPROACH, APPROACH, WALKAWAY, WALKAWAY,
                                                WAIT, CROSS]


# a vehicle in conflict at the kerb: 60 m upstream at 15.6 m/s, passes x = 0 at t = 3.85 s
CONFLICT = {"veh_x": (-60.0,), "veh_vx": (15.6,)}


def test_approach_reaching_the_crosswalk_waits_with_zero_velocity():
    b = batch((-2.0, -4.5, 1.0, 0.0), APPROACH, **CONFLICT)
    r = predict_hybrid(b, RecordingModel(), HP)
    q = r.state[0, 0]
    xy = r.xy_m[0, 0]
    k = int(np.argmax(q == WAIT))
    assert k == 19  # x crosses 0 at step 20 (t = 2.0 s)
    assert (q[:k] == APPROACH).all() and (q[k:39] == WAIT).all()
    np.testing.assert_allclose(xy[k:39, 0], 0.0)
    np.testing.assert_allclose(xy[k:39, 1], -4.5)


def test_wait_to_cross_after_accepted_gap_start_with_the_reset():
    # a vehicle 15.6 m upstream passes x = 0 at t = 1.0 s; a second one is 60 m behind it
    m = RecordingModel(p=0.9)
    b = batch((0.0, -3.8, 0.0, 0.0), WAIT, veh_x=(-15.6, -75.6), veh_vx=(15.6, 15.6),
              wait_time=2.0, gaze=0.4, ped_speed=0.1)
    r = predict_hybrid(b, m, HP)
    # one batched classifier call; the second gap start (after the acceptance) is seen in
    # pass 1 but does not count: the decision holds
    assert m.calls == 1 and r.n_gap_evaluations == 1 and r.n_accepted == 1
    f = m.seen[0]
    assert f[F["av_distance_m"]] == pytest.approx(60.0, abs=0.2)
    assert f[F["av_speed_mps"]] == pytest.approx(15.6)
    assert f[F["wait_time_s"]] == pytest.approx(3.0, abs=0.11)
    assert f[F["gaze_ratio"]] == pytest.approx(0.4)
    assert f[F["curb_distance_m"]] == pytest.approx(0.3)
    assert f[F["cw_distance_m"]] == pytest.approx(0.0)
    assert f[F["ped_speed_mps"]] == pytest.approx(0.0, abs=0.11)
    q = r.state[0, 0]
    # most likely t_cross = loc + 1/rate = 1.0 s after the gap start at t = 1.0 s
    k = int(np.argmax(q == CROSS))
    assert (k + 1) * 0.1 == pytest.approx(2.0)
    vy = np.diff(r.xy_m[0, 0, :, 1]) / 0.1
    assert vy[k + 1] == pytest.approx(1.6)  # v_start mean, towards the far side (+y)
    k_end = int(np.argmax(q == WALKAWAY))
    assert k_end > k + 1
    assert np.allclose(np.diff(r.xy_m[0, 0, k:k_end, 0]), 0.0, atol=1e-12)


def test_rejected_gap_keeps_waiting_and_next_gap_is_evaluated():
    m = RecordingModel(p=0.2)
    b = batch((0.0, -3.8, 0.0, 0.0), WAIT, veh_x=(-15.6, -60.0), veh_vx=(15.6, 15.6))
    r = predict_hybrid(b, m, HP)
    assert (r.state[0, 0] == WAIT).all()
    assert len(m.seen) == 2  # both vehicles pass within 10 s
    assert m.seen[1][F["av_distance_m"]] != m.seen[1][F["av_distance_m"]]  # none behind: NaN


def test_no_evaluation_outside_the_decision_zone_or_when_walking_away():
    for st, q0 in [((-6.0, -4.5, 0.0, 0.0), WAIT), ((1.0, -4.5, 1.0, 0.0), WALKAWAY)]:
        m = RecordingModel()
        predict_hybrid(batch(st, q0, veh_x=(-15.6,), veh_vx=(15.6,)), m, HP)
        assert m.seen == []


def test_gap_start_on_predicted_position_of_an_approaching_pedestrian():
    # pedestrian at x=-2.5 approaching at 1 m/s; vehicle passes the *moving* pedestrian
    # x_v = -20 + 15.6 t = -2.5 + t  ->  t = 17.5 / 14.6 = 1.1986 s (step 12)
    m = RecordingModel(p=0.1)
    b = batch((-2.5, -4.5, 1.0, 0.0), APPROACH, veh_x=(-20.0,), veh_vx=(15.6,))
    predict_hybrid(b, m, HP)
    assert len(m.seen) == 1
    assert m.seen[0][F["cw_distance_m"]] == pytest.approx(2.5 - 1.2, abs=1e-9)
    assert m.seen[0][F["wait_time_s"]] == 0.0


def test_accepted_while_approaching_gives_an_instantaneous_wait():
    m = RecordingModel(p=0.9, t_cross_loc_s=0.0, t_cross_rate_per_s=10.0)  # mean 0.1 s
    b = batch((-2.5, -3.8, 1.0, 0.0), APPROACH, veh_x=(-20.0,), veh_vx=(15.6,))
    r = predict_hybrid(b, m, HP)
    q = r.state[0, 0]
    k_wait = int(np.argmax(q != APPROACH))
    assert q[k_wait] == CROSS  # the wait at the kerb lasted no step
    assert r.xy_m[0, 0, k_wait, 0] == 0.0


def test_cross_reaching_the_far_kerb_walks_away_at_sidewalk_speed():
    b = batch((0.2, 2.0, 0.0, 1.5), CROSS, side=-1.0, walk_dir=-1.0, sidewalk_speed=1.3)
    r = predict_hybrid(b, RecordingModel(), HP)
    q = r.state[0, 0]
    k = int(np.argmax(q == WALKAWAY))
    assert r.xy_m[0, 0, k, 1] >= 3.5 > r.xy_m[0, 0, k - 1, 1]
    v = np.diff(r.xy_m[0, 0, k:, :], axis=0) / 0.1
    np.testing.assert_allclose(v[:, 0], -1.3)  # |x| < 0.5: the approach direction
    np.testing.assert_allclose(v[:, 1], 0.0, atol=1e-12)
    # more than 0.5 m from the crosswalk line: away from it
    b = batch((-1.0, 2.0, 0.0, 1.5), CROSS, walk_dir=1.0, sidewalk_speed=1.3)
    r = predict_hybrid(b, RecordingModel(), HP)
    assert np.diff(r.xy_m[0, 0, -5:, 0]).mean() == pytest.approx(-0.13)


def test_samples_draw_decisions_delays_and_speeds():
    hp = HybridParams(dt_s=0.1, n_steps=100, n_samples=400)
    m = RecordingModel(p=0.6)
    b = batch((0.0, -3.8, 0.0, 0.0), WAIT, veh_x=(-15.6,), veh_vx=(15.6,))
    r = predict_hybrid(b, m, hp)
    crossed = (r.state[0] == CROSS).any(axis=1)
    assert crossed[0]  # most likely: P = 0.6 > 0.5
    share = crossed[1:].mean()
    assert 0.5 < share < 0.7  # Bernoulli(0.6)
    t, v = crossing_draws(m, np.full(4000, 7, dtype=np.uint64),
                          np.arange(4000, dtype=np.uint64), hp)
    assert t[0] == pytest.approx(1.0) and v[0] == pytest.approx(1.6)
    assert t[1:].mean() == pytest.approx(1.0, abs=0.05) and t[1:].min() >= 0.5
    assert v[1:].std() == pytest.approx(0.2, abs=0.02)


def test_futures_do_not_depend_on_the_batch():
    m = RecordingModel(p=0.5)
    hp = HybridParams(dt_s=0.1, n_steps=60, n_samples=8)
    a = batch((0.0, -3.8, 0.0, 0.0), WAIT, veh_x=(-15.6,), veh_vx=(15.6,), key=11,
              n_steps=60)
    b = batch((-2.0, -4.5, 1.0, 0.0), APPROACH, veh_x=(-30.0, -90.0), veh_vx=(15.6, 15.6),
              key=12, n_steps=60)
    both = predict_hybrid(concat_batches([b, a], 60, 2), m, hp)
    alone = predict_hybrid(a, m, hp)
    np.testing.assert_array_equal(both.xy_m[1], alone.xy_m[0])
    np.testing.assert_array_equal(both.state[1], alone.state[0])


def test_hash_uniform_is_uniform_and_deterministic():
    u = hash_uniform(np.full(20000, 3, dtype=np.uint64), np.arange(20000, dtype=np.uint64), 5)
    assert u.min() > 0 and u.max() < 1 and abs(u.mean() - 0.5) < 0.01
    np.testing.assert_array_equal(u, hash_uniform(np.full(20000, 3, dtype=np.uint64),
                                                  np.arange(20000, dtype=np.uint64), 5))


def test_approach_drifting_to_the_kerb_stops_at_the_road_edge():
    b = batch((-2.0, -4.5, 1.0, 0.8), APPROACH, **CONFLICT)
    r = predict_hybrid(b, RecordingModel(p=0.1), HP)
    q = r.state[0, 0]
    k = int(np.argmax(q == WAIT))
    assert r.xy_m[0, 0, k, 1] >= -3.5 > r.xy_m[0, 0, k - 1, 1]
    assert r.xy_m[0, 0, k, 0] < 0  # before the crosswalk line
    np.testing.assert_allclose(r.xy_m[0, 0, k:], np.broadcast_to(r.xy_m[0, 0, k], (100 - k, 2)))


def test_current_gap_is_evaluated_at_the_origin_with_the_posterior():
    from pedcli.predict.hybrid import current_gap_posterior

    m = RecordingModel(p=0.9)  # t_cross = 0.5 + Exp(rate 2)
    feats = [50.0, 15.0, 3.0, 0.5, 0.3, 0.1, 0.0]
    # 0.2 s after the gap start: still inside the shift, posterior = P; cross after 0.3 + 0.5
    b = batch((0.0, -3.8, 0.0, 0.0), WAIT, cur_gap=feats, cur_elapsed=0.2)
    r = predict_hybrid(b, m, HP)
    assert m.seen[0] == feats and r.n_gap_evaluations == 1
    k = int(np.argmax(r.state[0, 0] == CROSS))
    assert (k + 1) * 0.1 == pytest.approx(0.3 + 0.5, abs=1e-9)
    # 3 s after the gap start without crossing: P(accept) falls to 0.9*e^-5 / (...) < 0.5
    post = current_gap_posterior(np.array([0.9]), np.array([3.0]), m)[0]
    assert post == pytest.approx(0.9 * np.exp(-5) / (0.9 * np.exp(-5) + 0.1))
    r = predict_hybrid(batch((0.0, -3.8, 0.0, 0.0), WAIT, cur_gap=feats, cur_elapsed=3.0),
                       RecordingModel(p=0.9), HP)
    assert (r.state[0, 0] == WAIT).all()


def test_no_vehicle_in_conflict_walks_on_across_the_road_at_the_own_speed():
    # nobody on the road: the wait at the kerb is instantaneous, at the arrival speed 1.0 m/s
    b = batch((-2.0, -4.5, 1.0, 0.0), APPROACH)
    m = RecordingModel()
    r = predict_hybrid(b, m, HP)
    q = r.state[0, 0]
    assert m.seen == [] and not (q == WAIT).any()
    k = int(np.argmax(q == CROSS))
    assert k == 19 and (q[:k] == APPROACH).all()
    xy = r.xy_m[0, 0]
    np.testing.assert_allclose(xy[k:k + 20, 0], 0.0)
    np.testing.assert_allclose(np.diff(xy[k:k + 20, 1]) / 0.1, 1.0)  # towards -side = +y
    # the same pedestrian with kerb_conflict off stops (the paper's unconditional wait)
    r = predict_hybrid(b, m, HybridParams(dt_s=0.1, n_steps=100, n_samples=0,
                                          kerb_conflict=False))
    assert (r.state[0, 0, 19:] == WAIT).all()


@pytest.mark.parametrize(("veh_x", "veh_vx", "waits"), [
    ((-60.0,), (15.6,), True),    # fast, 1.8 s from the crossing line on arrival: conflict
    ((-150.0,), (15.6,), False),  # 7.6 s away on arrival (clear of the road after 5.4 s)
    ((5.0,), (15.6,), False),     # already past the pedestrian
    ((-2.6,), (1.0,), True),      # creeping, 0.6 m away on arrival: cannot stop any more
    ((-6.0,), (1.0,), False),     # creeping, 4 m away: stops in 0.92 m, so it yields
    ((-2.6,), (0.0,), False),     # standing vehicle
    ((62.0,), (-15.6,), True),    # travelling -x, 2.0 s away on arrival: conflict
    ((-64.0,), (-15.6,), False),  # travelling -x and already past
])
def test_kerb_arrival_stops_only_for_a_vehicle_in_conflict(veh_x, veh_vx, waits):
    b = batch((-2.0, -4.5, 1.0, 0.0), APPROACH, veh_x=veh_x, veh_vx=veh_vx)
    r = predict_hybrid(b, RecordingModel(p=0.1), HP)
    assert r.state[0, 0, 19] == (WAIT if waits else CROSS)


def test_vehicle_in_conflict_and_clearance_time():
    from pedcli.predict.hybrid import KerbArrival, clearance_time_s, vehicle_in_conflict

    m = RecordingModel()  # t_cross = 0.5 + 1/2 s, v_start 1.6 m/s
    clear = clearance_time_s(m, np.array([3.5, 6.4]), HP)
    np.testing.assert_allclose(clear, [1.0 + 7.0 / 1.6, 1.0 + 12.8 / 1.6])
    m0 = RecordingModel(t_cross_rate_per_s=None, t_cross_loc_s=None, v_start_mean_mps=None)
    assert clearance_time_s(m0, np.array([6.4]), HP)[0] == pytest.approx(12.8 / 1.68)
    vx = np.array([[-40.0, np.nan], [np.nan, np.nan], [-40.0, 30.0], [40.0, np.nan]])
    vv = np.array([[10.0, np.nan], [np.nan, np.nan], [20.0, -10.0], [-10.0, np.nan]])
    vy = np.full((4, 2), np.nan)  # lateral position unknown: the vehicle takes the whole road

    def arrival(clear, n=4, y=0.0):
        return KerbArrival(np.zeros(n), np.full(n, y), np.full(n, 1.2), np.full(n, -1.0),
                           np.full(n, clear))

    no_yield = replace(HP, yield_reaction_s=None, yield_decel_mps2=None)
    # 4 s away / nothing / 2 s away and 3 s away (-x) / 4 s away (-x)
    assert vehicle_in_conflict(arrival(3.0), vx, vv, vy, no_yield).tolist() == [
        False, False, True, False]
    assert vehicle_in_conflict(arrival(4.5), vx, vv, vy, no_yield).tolist() == [
        True, False, True, True]
    # a vehicle that can stop within its distance yields: 10 m/s stops in 25 + 14.7 m
    aashto = replace(HP, yield_reaction_s=2.5, yield_decel_mps2=3.4)
    one = np.full((1, 1), np.nan)
    assert not vehicle_in_conflict(arrival(9.0, 1), np.array([[-45.0]]), np.array([[10.0]]),
                                   one, aashto)[0]
    assert vehicle_in_conflict(arrival(9.0, 1), np.array([[-35.0]]), np.array([[10.0]]), one,
                               aashto)[0]


def test_conflict_needs_the_pedestrian_in_the_vehicle_path_while_it_passes():
    from pedcli.predict.hybrid import KerbArrival, vehicle_in_conflict

    hp = replace(HP, yield_reaction_s=None, yield_decel_mps2=None)
    # at the kerb y = 6.4 walking -y at 1.2 m/s; a car 2 m upstream at 1.4 m/s
    ped = KerbArrival(np.zeros(1), np.array([6.4]), np.array([1.2]), np.array([-1.0]),
                      np.array([10.0]))
    car_x, car_v = np.array([[-2.0]]), np.array([[1.4]])
    # far lane (y = -2): its rear passes (2 + 2.9 + 0.3) / 1.4 = 3.7 s, before the pedestrian
    # gets there ((8.4 - 1.35) / 1.2 = 5.9 s): no conflict
    assert not vehicle_in_conflict(ped, car_x, car_v, np.array([[-2.0]]), hp)[0]
    # near lane (y = 4): the pedestrian is in its path from 0.9 s to 3.1 s: conflict
    assert vehicle_in_conflict(ped, car_x, car_v, np.array([[4.0]]), hp)[0]
    # behind the pedestrian's path (y = 8, the sidewalk it came from): never
    assert not vehicle_in_conflict(ped, car_x, car_v, np.array([[8.5]]), hp)[0]
    # the default yield rule: 1.4 m/s stops within 1.05 + 0.33 m < 2 m, so it yields
    assert not vehicle_in_conflict(ped, car_x, car_v, np.array([[4.0]]), HP)[0]


def test_crossing_pedestrian_who_came_across_the_sidewalk_keeps_the_heading():
    # came straight at the road (or was never seen on a sidewalk): no turn at the far kerb
    b = batch((0.2, 2.0, 0.3, 1.5), CROSS, side=-1.0, walk_dir=-1.0, leave_across=True)
    r = predict_hybrid(b, RecordingModel(), HP)
    q = r.state[0, 0]
    k = int(np.argmax(q == WALKAWAY))
    assert r.xy_m[0, 0, k, 1] >= 3.5 > r.xy_m[0, 0, k - 1, 1]
    v = np.diff(r.xy_m[0, 0], axis=0) / 0.1
    np.testing.assert_allclose(v, np.broadcast_to([0.3, 1.5], v.shape))  # constant velocity


def test_mirrored_scene_gives_mirrored_futures():
    # traffic in -x instead of +x: x -> -x for pedestrians and vehicles, walk-away mirrored


    m = RecordingModel(p=0.7)
    hp = HybridParams(dt_s=0.1, n_steps=80, n_samples=4)
    b = concat_batches([
        batch((-2.0, -4.5, 1.0, 0.3), APPROACH, veh_x=(-40.0, -90.0), veh_vx=(15.6, 15.6),
              key=3, n_steps=80),
        batch((0.5, -3.8, 0.0, 0.0), WAIT, veh_x=(-15.6, -60.0), veh_vx=(15.6, 15.6), key=4,
              wait_time=2.0, n_steps=80),
        batch((-2.0, -4.5, 1.0, 0.0), APPROACH, veh_x=(-3.0,), veh_vx=(1.0,), key=5, n_steps=80),
        batch((0.8, 1.0, 0.1, 1.5), CROSS, walk_dir=-1.0, key=6, n_steps=80),
    ], 80, 2)
    st = b.state0.copy()
    st[:, [0, 2]] *= -1
    mb = replace(b, state0=st, veh_x_m=-b.veh_x_m, veh_vx_mps=-b.veh_vx_mps,
                 walk_dir=-b.walk_dir)
    r, rm = predict_hybrid(b, m, hp), predict_hybrid(mb, m, hp)
    assert r.n_gap_evaluations == rm.n_gap_evaluations > 0
    np.testing.assert_array_equal(rm.state, r.state)
    np.testing.assert_allclose(rm.xy_m[..., 0], -r.xy_m[..., 0], atol=1e-12)
    np.testing.assert_allclose(rm.xy_m[..., 1], r.xy_m[..., 1], atol=1e-12)
    assert {WAIT, CROSS, WALKAWAY} <= set(np.unique(r.state).tolist())


def test_wait_origin_without_a_transition_equals_the_filter_extrapolation():
    # standing by the label's hysteresis, but the filter still has 0.2 m/s: no gap, no
    # vehicle, so the future is the constant-velocity one (the paper's zero velocity with
    # wait_zero_velocity)
    from pedcli.predict.cv import predict_cv

    b = batch((-4.0, -4.5, 0.2, 0.1), WAIT, wait_time=1.0)
    r = predict_hybrid(b, RecordingModel(), HP)
    assert (r.state[0, 0] == WAIT).all()
    np.testing.assert_allclose(r.xy_m[0, 0], predict_cv(b, HP.n_steps, HP.dt_s)[0], atol=1e-9)
    still = predict_hybrid(b, RecordingModel(), replace(HP, wait_zero_velocity=True))
    np.testing.assert_allclose(still.xy_m[0, 0], np.broadcast_to([-4.0, -4.5], (100, 2)))
