"""Automated vehicles: Table I driving behaviours with bounded-acceleration kinematics.

Each vehicle is a point at its front bumper (``x`` in the crosswalk frame, metres) on a
lane centre line, with speed ``v`` (m/s). Every step it picks a *reaction* from the
pedestrian's position relative to it (Table I) when the pedestrian is ahead of it within the
reaction distance, and otherwise drives at full speed:

- ``full``/``slow``: accelerate or brake at the behaviour's maximum acceleration to the
  full (15.6 m/s) or slow speed;
- ``stop``: brake to stand ``stopped distance`` short of the pedestrian's x, following the
  profile v <= sqrt(2 b (x_stop - x)) with b = 0.8 x maximum acceleration (so a defensive
  vehicle starts braking about 50 m out, at its reaction distance); braking is capped at the
  maximum acceleration, so an aggressive vehicle (10 m reaction distance, 8 m/s^2) cannot
  stop in time for a pedestrian who steps in front of it at full speed: such passes are
  counted as conflicts.

Queueing: a vehicle never drives faster than Gipps' safe speed behind the vehicle ahead in
its lane (reaction time 0.2 s: automated vehicles; both braking at max(maximum
acceleration, 6 m/s^2); standstill gap 2 m, car length 4.5 m), braking up to that for it.
A follower thus keeps its own Table I reaction until it comes close: the real table's next
vehicle at a waiting pedestrian's gap start follows the slowed one about 3 s behind on the
same profile, 12-16 m back at 4.6-7 m/s. A final clamp keeps it at least
0.5 m behind its leader, so vehicles queue behind a stopped vehicle and never pass through
it (clamps are counted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pedcli.simulate.scenario import GEOMETRY, Geometry

FULL_SPEED_MPS = 15.6
CAR_LENGTH_M = 4.5
STANDSTILL_GAP_M = 2.0
GIPPS_TAU_S = 0.2
FOLLOW_BRAKE_MIN_MPS2 = 6.0
STOP_PROFILE_FRACTION = 0.8


@dataclass(frozen=True)
class Behaviour:
    """One row of Table I. Reactions per pedestrian position: 'full', 'slow' or 'stop'."""

    name: str
    reaction_distance_m: float
    stopped_distance_m: float
    max_accel_mps2: float
    slow_speed_mps: float | None
    sidewalk: str
    wait_area: str
    same_lane: str
    other_lane: str
    full_speed_mps: float = FULL_SPEED_MPS


BEHAVIOURS: dict[str, Behaviour] = {
    "defensive": Behaviour("defensive", 50.0, 3.0, 3.0, 4.0, "full", "slow", "stop", "stop"),
    "normal": Behaviour("normal", 30.0, 2.0, 5.0, 7.0, "full", "slow", "stop", "slow"),
    "aggressive": Behaviour("aggressive", 10.0, 1.0, 8.0, None, "full", "full", "stop", "full"),
}


def pedestrian_zone(x: float, y: float, geometry: Geometry = GEOMETRY) -> str:
    """Where the pedestrian is for Table I: 'road1', 'road2', 'wait' or 'sidewalk'."""
    h = geometry.half_width_m
    ay = abs(y)
    if ay < h:
        return "road1" if y < 0 else "road2"
    if abs(x) < geometry.wait_area_half_length_m and ay - h <= geometry.wait_area_depth_m:
        return "wait"
    return "sidewalk"


@dataclass(slots=True)
class Vehicle:
    """One vehicle's state: id, lane (1 right, 2 left), front x (m), speed (m/s)."""

    vid: str
    lane: int
    x: float
    v: float
    spawn_t: float
    v_full: float = FULL_SPEED_MPS  # this vehicle's full speed (m/s)


@dataclass
class FleetStats:
    """Counters of rare events, reported with each session."""

    conflicts: int = 0  # vehicle front passed the pedestrian while the pedestrian was in its lane
    queue_clamps: int = 0  # no-overlap clamp applied behind a leader
    blocked_spawns: int = 0  # spawn point occupied by a queue when a vehicle was due


@dataclass
class Fleet:
    """All vehicles of one session and the spawn process (3 s or 5 s gaps, random lane)."""

    behaviour: Behaviour
    geometry: Geometry = GEOMETRY
    vehicles: list[Vehicle] = field(default_factory=list)
    stats: FleetStats = field(default_factory=FleetStats)
    n_spawned: int = 0

    def spawn(self, t: float, lane: int, v_full: float | None = None) -> Vehicle:
        """Add a vehicle at the spawn point at its full speed ``v_full`` (default: the
        behaviour's), capped by a queue ahead."""
        self.n_spawned += 1
        v_full = self.behaviour.full_speed_mps if v_full is None else v_full
        v0 = v_full
        x0 = self.geometry.spawn_x_m
        ahead = [w for w in self.vehicles if w.lane == lane]
        if ahead:
            last = min(ahead, key=lambda w: w.x)
            if last.x - CAR_LENGTH_M - x0 < STANDSTILL_GAP_M + v0 * GIPPS_TAU_S:
                self.stats.blocked_spawns += 1
                v0 = min(v0, last.v)
        veh = Vehicle(f"v{self.n_spawned:04d}", lane, x0, v0, t, v_full)
        self.vehicles.append(veh)
        return veh

    def _reaction(self, veh: Vehicle, zone: str) -> str:
        b = self.behaviour
        if zone == "sidewalk":
            return b.sidewalk
        if zone == "wait":
            return b.wait_area
        ped_lane = 1 if zone == "road1" else 2
        return b.same_lane if ped_lane == veh.lane else b.other_lane

    def step(self, dt: float, ped_x: float, ped_y: float) -> None:
        """Advance every vehicle by ``dt`` seconds given the pedestrian's position."""
        b = self.behaviour
        amax = b.max_accel_mps2
        follow_brake = max(amax, FOLLOW_BRAKE_MIN_MPS2)
        zone = pedestrian_zone(ped_x, ped_y, self.geometry)
        ped_on_road = zone in ("road1", "road2")
        ped_lane = 1 if zone == "road1" else 2
        # front-to-back per lane, so a leader's new state is known
        order = sorted(self.vehicles, key=lambda w: (w.lane, -w.x))
        leader: Vehicle | None = None
        for veh in order:
            if leader is not None and leader.lane != veh.lane:
                leader = None
            v, x = veh.v, veh.x
            dxp = ped_x - x
            reaction = "full"
            if 0.0 < dxp <= b.reaction_distance_m:
                reaction = self._reaction(veh, zone)
            if reaction == "stop":
                ds = dxp - b.stopped_distance_m
                v_target = math.sqrt(2.0 * STOP_PROFILE_FRACTION * amax * ds) if ds > 0 else 0.0
                v_target = min(v_target, veh.v_full)
            elif reaction == "slow" and b.slow_speed_mps is not None:
                v_target = b.slow_speed_mps
            else:
                v_target = veh.v_full
            a = min(max((v_target - v) / dt, -amax), amax)
            if leader is not None:
                gap = leader.x - CAR_LENGTH_M - x
                bb = follow_brake
                arg = (bb * GIPPS_TAU_S) ** 2 + bb * (2.0 * (gap - STANDSTILL_GAP_M)
                                                     - v * GIPPS_TAU_S) + leader.v ** 2
                v_safe = max(0.0, -bb * GIPPS_TAU_S + math.sqrt(arg)) if arg > 0 else 0.0
                a_f = min(max((v_safe - v) / dt, -follow_brake), amax)
                a = min(a, a_f)
            v_new = max(0.0, v + a * dt)
            x_new = x + 0.5 * (v + v_new) * dt
            if leader is not None and x_new > leader.x - CAR_LENGTH_M - 0.5:
                x_new = max(x, leader.x - CAR_LENGTH_M - 0.5)
                v_new = min(v_new, leader.v)
                self.stats.queue_clamps += 1
            if ped_on_road and ped_lane == veh.lane and x < ped_x <= x_new:
                self.stats.conflicts += 1
            veh.x, veh.v = x_new, v_new
            leader = veh
        self.vehicles = [w for w in self.vehicles if w.x <= self.geometry.despawn_x_m]
