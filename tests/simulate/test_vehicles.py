"""Car-following of the simulated vehicles, from the Fleet: IIDM with Table I's reactions in the
defensive condition, Gipps' safe speed in the normal and aggressive ones."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from pedcli.simulate.scenario import GEOMETRY
from pedcli.simulate.vehicles import (
    BEHAVIOURS,
    CAR_FOLLOWING,
    CAR_LENGTH_M,
    STANDSTILL_GAP_M,
    Fleet,
    iidm_accel,
)

DT = 0.05
FAR = 1.0e5  # a pedestrian this far downstream: no vehicle reacts to them
LONG_ROAD = replace(GEOMETRY, despawn_x_m=FAR / 2)


def _run(fleet: Fleet, seconds: float, ped: tuple[float, float] = (FAR, 0.0)) -> None:
    for _ in range(round(seconds / DT)):
        fleet.step(DT, *ped)


def test_follower_converges_to_the_fitted_desired_gap() -> None:
    """Behind a leader at a constant 10 m/s a faster vehicle settles at IIDM's equilibrium
    gap s0 + v T (bumper to bumper) at the leader's speed."""
    fleet = Fleet(BEHAVIOURS["defensive"], LONG_ROAD)
    lead = fleet.spawn(0.0, 1, v_full=10.0)
    _run(fleet, 4.0)
    foll = fleet.spawn(4.0, 1, v_full=15.69)
    _run(fleet, 90.0)
    gap = lead.x - CAR_LENGTH_M - foll.x
    want = CAR_FOLLOWING.min_gap_m + 10.0 * CAR_FOLLOWING.time_gap_s
    assert foll.v == pytest.approx(10.0, abs=0.02)
    assert gap == pytest.approx(want, abs=0.1)
    assert fleet.stats.queue_clamps == 0


def test_free_flow_at_the_spawn_spacing_keeps_full_speed() -> None:
    """IIDM, unlike IDM, does not slow a vehicle at its free speed that is further behind its
    leader than the desired gap: the real AV speeds of free vehicles sit at 15.69 m/s."""
    fleet = Fleet(BEHAVIOURS["defensive"], LONG_ROAD)
    for k in range(8):
        fleet.spawn(3.0 * k, 1 + k % 2, v_full=15.69)
        _run(fleet, 3.0)
    _run(fleet, 20.0)
    assert all(w.v == pytest.approx(15.69, abs=1e-9) for w in fleet.vehicles)


def test_iidm_branches() -> None:
    cf = CAR_FOLLOWING
    # far behind, freely accelerating: the free acceleration is kept (almost)
    assert iidm_accel(1.0, 10.0, 500.0, 0.0, 3.0, cf) == pytest.approx(1.0, abs=1e-6)
    # braking freely with a far leader: Table I's braking unchanged
    assert iidm_accel(-3.0, 10.0, 500.0, 0.0, 3.0, cf) == -3.0
    # closer than the desired gap: braking added, stronger when closing in
    a_close = iidm_accel(0.0, 10.0, 5.0, 0.0, 3.0, cf)
    assert a_close < -3.0
    assert iidm_accel(0.0, 10.0, 5.0, 3.0, 3.0, cf) < a_close


def test_only_the_defensive_condition_follows_with_iidm() -> None:
    assert BEHAVIOURS["defensive"].following == CAR_FOLLOWING
    assert BEHAVIOURS["normal"].following is None and BEHAVIOURS["aggressive"].following is None
    # a fleet may be given its own car-following
    assert Fleet(BEHAVIOURS["normal"], following=CAR_FOLLOWING).car_following == CAR_FOLLOWING
    assert Fleet(BEHAVIOURS["normal"]).car_following is None


def _passes(fleet: Fleet, seconds: float, seed: int, px: float = 0.2, py: float = -4.3,
            on_step: Callable[[Fleet], None] | None = None) -> list[tuple[float, float]]:
    """The simulator's spawn process behind a pedestrian standing at (px, py): the next
    vehicle's distance and speed at every vehicle pass (``on_step`` sees every step)."""
    rng = np.random.default_rng(seed)
    t, nxt = -30.0, -30.0
    rows: list[tuple[float, float]] = []
    prev: dict[str, float] = {}
    while t < seconds:
        while nxt <= t:
            fleet.spawn(nxt, int(rng.integers(1, 3)), float(rng.normal(15.69, 0.089)))
            nxt += 3.0 if rng.random() < 0.775 else 5.0
        fleet.step(DT, px, py)
        t += DT
        if on_step is not None:
            on_step(fleet)
        for w in fleet.vehicles:
            x0 = prev.get(w.vid)
            if x0 is not None and x0 < px <= w.x and t > 0:
                up = [u for u in fleet.vehicles if u.x < px]
                if up:
                    n = max(up, key=lambda u: u.x)
                    rows.append((px - n.x, n.v))
        prev = {w.vid: w.x for w in fleet.vehicles}
    return rows


def test_normal_followers_are_not_held_back_by_a_leader_slowing_to_7_mps() -> None:
    """The real normal condition's next vehicle at a vehicle pass, within 40 m: 27.6 m at
    14.8 m/s (p01-p07), i.e. 3 s behind a leader that slowed to 7 m/s inside 30 m, the
    follower is still at full speed. The defensive IIDM would brake it to about 9 m/s."""
    free = np.array(_passes(Fleet(BEHAVIOURS["normal"]), 600.0, seed=0))
    free = free[free[:, 0] < 40.0]
    held = np.array(_passes(Fleet(BEHAVIOURS["normal"], following=CAR_FOLLOWING), 600.0,
                            seed=0))
    held = held[held[:, 0] < 40.0]
    assert len(free) > 100
    assert free[:, 1].mean() > 14.5 and 26.0 < free[:, 0].mean() < 28.5
    assert held[:, 1].mean() < 12.0


def _platoon(out: dict[int, list[float]], speeds: dict[int, list[float]],
             rows: list[tuple[float, float]]) -> None:
    """Next-vehicle distance at successive passes after a 5 s spawn gap (the VR table's
    platoon moments of docs/simulator.md, Vehicles)."""
    idx = None
    for dist, _v in rows:
        if 20 < dist < 36:
            idx = 0
        elif idx is not None and dist < 20:
            idx += 1
            out.setdefault(idx, []).append(dist)
            speeds.setdefault(idx, []).append(_v)
        else:
            idx = None


def test_platoon_behind_a_waiting_pedestrian_lags_then_settles() -> None:
    """A defensive platoon of 3 s spawn gaps behind a pedestrian in the wait area: the first
    follower is held back by its slowed leader (real table 14.96 m) and the later ones
    settle toward one spawn gap on the braking profile (real 12.4 m). Without car-following
    every follower would sit at the same 12.0 m."""
    fleet = Fleet(BEHAVIOURS["defensive"])
    min_gap = [np.inf]

    def gaps(f: Fleet) -> None:
        for lane in (1, 2):
            xs = sorted(w.x for w in f.vehicles if w.lane == lane)
            if len(xs) > 1:
                min_gap[0] = min(min_gap[0], float(np.min(np.diff(xs))) - CAR_LENGTH_M)

    rows = _passes(fleet, 900.0, seed=3, on_step=gaps)
    out: dict[int, list[float]] = {}
    speeds: dict[int, list[float]] = {}
    _platoon(out, speeds, rows)
    first, settled = np.mean(out[1]), np.mean(out[4] + out[5])
    # on the braking profile: further out is faster (real 6.70 and 4.89 m/s)
    assert np.mean(speeds[1]) > np.mean(speeds[4] + speeds[5]) + 0.4
    assert len(out[1]) > 20 and len(out[4] + out[5]) > 20
    assert first > 13.5
    assert first > settled + 0.8
    assert 11.8 < settled < 13.5
    assert min_gap[0] > CAR_FOLLOWING.min_gap_m - 0.5
    assert fleet.stats.queue_clamps == 0


@pytest.mark.parametrize("condition", ["defensive", "normal"])
def test_queue_behind_a_pedestrian_in_the_lane_without_collision(condition: str) -> None:
    """Vehicles stopping for a pedestrian standing in lane 1 queue behind each other at no
    less than the minimum gap, without the no-overlap clamp; the other lane keeps Table I's
    other-lane reaction (normal: slow to 7 m/s, not stop), as cross-lane following is off
    while the pedestrian is on the road."""
    b = BEHAVIOURS[condition]
    fleet = Fleet(b)
    s0 = STANDSTILL_GAP_M if b.following is None else b.following.min_gap_m
    ped = (0.0, GEOMETRY.lane_center_y(1))
    min_gap = np.inf
    lane2_min: dict[str, float] = {}
    for k in range(24):  # 12 a lane: the lane-1 queue stays clear of the spawn point
        fleet.spawn(3.0 * k, 1 + k % 2, v_full=15.69)
        for _ in range(int(3.0 / DT)):
            fleet.step(DT, *ped)
            xs = sorted(w.x for w in fleet.vehicles if w.lane == 1)
            if len(xs) > 1:
                min_gap = min(min_gap, float(np.min(np.diff(xs))) - CAR_LENGTH_M)
            for w in fleet.vehicles:
                if w.lane == 2 and -b.reaction_distance_m < w.x < ped[0]:
                    lane2_min[w.vid] = min(lane2_min.get(w.vid, np.inf), w.v)
    _run(fleet, 60.0, ped)
    assert fleet.stats.queue_clamps == 0
    assert min_gap > s0 - 0.3
    stopped = [w for w in fleet.vehicles if w.lane == 1 and w.x < ped[0]]
    assert len(stopped) >= 5 and max(w.v for w in stopped) < 0.05
    if condition == "normal":
        passed = [v for v in lane2_min.values() if v < 15.0]
        assert passed and min(passed) > 7.0 - 0.1
    else:  # defensive: other lane -> stop
        assert lane2_min and min(lane2_min.values()) < 0.05
