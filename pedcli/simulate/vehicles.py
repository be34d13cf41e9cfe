"""Automated vehicles: Table I driving behaviours with bounded-acceleration kinematics.

Each vehicle is a point at its front bumper (``x`` in the crosswalk frame, metres) on a
lane centre line, with speed ``v`` (m/s). Every step it picks a *reaction* from the
pedestrian's position relative to it (Table I) when the pedestrian is ahead of it within the
reaction distance, and otherwise drives at full speed:

- ``full``/``slow``: accelerate or brake at the behaviour's maximum acceleration to the
  full (15.6 m/s) or slow speed; a defensive vehicle brakes to its slow speed on the profile
  v <= sqrt(v_slow^2 + 2 b (d - d_slow)) fitted to the real table (``slow_profile``, up to
  :data:`PROFILE_BRAKE_MARGIN` x b to keep to it);
- ``stop``: brake to stand ``stopped distance`` short of the pedestrian's x, following the
  profile v <= sqrt(2 b (x_stop - x)) with b = 0.8 x maximum acceleration (so a defensive
  vehicle starts braking about 50 m out, at its reaction distance); braking is capped at the
  maximum acceleration, so an aggressive vehicle (10 m reaction distance, 8 m/s^2) cannot
  stop in time for a pedestrian who steps in front of it at full speed: such passes are
  counted as conflicts.

Car-following, per condition, each fitted to that condition's next-vehicle moments in the
real table (p01-p07; docs/simulator.md, Vehicles):

- defensive: the improved intelligent driver model (IIDM, Treiber & Kesting 2013) with the
  reaction's acceleration as its free-road term (:func:`iidm_accel`; its maximum
  acceleration is Table I's), braking at most max(maximum acceleration, 6 m/s^2). The
  vehicle followed is the nearest one ahead in either lane while the pedestrian is off the
  road (on the sidewalk or in the wait area, where Table I's reactions do not depend on the
  lane), and the nearest one ahead in its own lane while the pedestrian is on the road (so
  Table I's same-lane / other-lane reactions stay as they are). T, s0 and b are least
  squares on the defensive platoon moments. Interactions read the states at the start of
  the step (a parallel update).
- normal, aggressive: Gipps' safe speed behind the vehicle ahead in the lane (reaction time
  0.2 s: automated vehicles; both braking at max(maximum acceleration, 6 m/s^2); standstill
  gap 2 m, car length 4.5 m), which never binds at a spawn spacing: the real normal
  condition's next vehicle 3 s behind a leader slowing to 7 m/s is at full speed (27.6 m at
  14.8 m/s), where the defensive IIDM would brake it to about 9 m/s.

A final clamp keeps a vehicle at least 0.5 m behind the vehicle ahead in its lane, so
vehicles never pass through each other (clamps are counted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pedcli.simulate.scenario import GEOMETRY, Geometry

FULL_SPEED_MPS = 15.6
CAR_LENGTH_M = 4.5
FOLLOW_BRAKE_MIN_MPS2 = 6.0
STANDSTILL_GAP_M = 2.0  # Gipps' standstill gap (normal, aggressive)
GIPPS_TAU_S = 0.2  # Gipps' reaction time (normal, aggressive; automated vehicles)
STOP_PROFILE_FRACTION = 0.8


@dataclass(frozen=True)
class CarFollowing:
    """Parameters of the improved intelligent driver model (IIDM) behind a leader.

    ``time_gap_s`` (T), ``min_gap_m`` (s0) and ``comfort_brake_mps2`` (b) are IIDM's; its
    maximum acceleration a is the behaviour's Table I maximum acceleration.
    """

    time_gap_s: float
    min_gap_m: float
    comfort_brake_mps2: float
    across_lanes: bool = False  # follow the nearest vehicle ahead in either lane


#: least squares on the p01-p07 platoon moments (docs/simulator.md, Vehicles)
CAR_FOLLOWING = CarFollowing(time_gap_s=1.01, min_gap_m=2.82, comfort_brake_mps2=2.07,
                             across_lanes=True)


def iidm_accel(a_free: float, v: float, gap_m: float, dv: float, amax: float,
               cf: CarFollowing) -> float:
    """IIDM acceleration (m/s^2) with Table I's free-road acceleration ``a_free``.

    ``gap_m``: bumper-to-bumper distance to the leader, ``dv``: own speed minus the
    leader's. Treiber & Kesting (2013, Traffic Flow Dynamics, 11.3.7): with the desired gap
    s* = s0 + max(0, v T + v dv / (2 sqrt(a b))) and z = s* / s, a vehicle accelerating
    freely (a_free > 0) gets a_free (1 - z^(2 a / a_free)) when z < 1 and a (1 - z^2) when
    z >= 1; one braking freely (a_free <= 0, toward Table I's slow or stop speed) gets
    a_free, plus a (1 - z^2) when z >= 1. So a vehicle at its free speed more than s* behind
    its leader keeps that speed (IDM would slow it), and the interaction adds to Table I's
    reaction only when the leader is closer than the desired gap.
    """
    s_star = cf.min_gap_m + max(0.0, v * cf.time_gap_s
                                + v * dv / (2.0 * math.sqrt(amax * cf.comfort_brake_mps2)))
    z = s_star / max(gap_m, 1e-3)
    if a_free > 0.0:
        if z >= 1.0:
            return amax * (1.0 - z * z)
        return a_free * (1.0 - z ** (2.0 * amax / a_free))
    if z >= 1.0:
        return a_free + amax * (1.0 - z * z)
    return a_free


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
    #: (deceleration m/s^2, distance before the pedestrian where the slow speed is reached,
    #: m) of the 'slow' braking profile; None: brake at the maximum acceleration
    slow_profile: tuple[float, float] | None = None
    #: IIDM car-following behind the vehicle ahead; None: Gipps' safe speed behind the
    #: vehicle ahead in the lane (reaction time :data:`GIPPS_TAU_S`), which never binds at a
    #: spawn spacing (the normal condition's followers are free in the real table)
    following: CarFollowing | None = None


#: Defensive 'slow' braking profile, least squares on p01-p07 (docs/simulator.md, Vehicles).
DEFENSIVE_SLOW_PROFILE = (3.339, 11.004)
#: A vehicle on a slow profile may brake up to this times the profile's deceleration, so that
#: it keeps to the profile (entering it between two steps) instead of trailing it.
PROFILE_BRAKE_MARGIN = 1.2

BEHAVIOURS: dict[str, Behaviour] = {
    "defensive": Behaviour("defensive", 50.0, 3.0, 3.0, 4.0, "full", "slow", "stop", "stop",
                           slow_profile=DEFENSIVE_SLOW_PROFILE, following=CAR_FOLLOWING),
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
    #: car-following of this fleet; None: the behaviour's (:attr:`Behaviour.following`)
    following: CarFollowing | None = None

    @property
    def car_following(self) -> CarFollowing | None:
        """The IIDM parameters in use, or None for Gipps' safe speed."""
        return self.following if self.following is not None else self.behaviour.following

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
            cf = self.car_following
            s0, tau = (STANDSTILL_GAP_M, GIPPS_TAU_S) if cf is None else (cf.min_gap_m,
                                                                          cf.time_gap_s)
            if last.x - CAR_LENGTH_M - x0 < s0 + v0 * tau:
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
        cf = self.car_following
        # front to back, so the no-overlap clamp knows the leader's new position
        order = sorted(self.vehicles, key=lambda w: (-w.x, w.lane))
        lane_leader: dict[int, Vehicle] = {}
        ahead: Vehicle | None = None
        before = {w.vid: (w.x, w.v) for w in self.vehicles}  # the interaction reads these
        for veh in order:
            leader = lane_leader.get(veh.lane)
            followed = ahead if cf is not None and cf.across_lanes and not ped_on_road \
                else leader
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
            brake = amax
            if reaction == "slow" and b.slow_profile is not None and b.slow_speed_mps is not None:
                dec, d_slow = b.slow_profile
                # the profile's speed where the vehicle will be at the end of the step
                room = max(dxp - v * dt - d_slow, 0.0)
                v_target = min(veh.v_full, math.sqrt(b.slow_speed_mps ** 2 + 2.0 * dec * room))
                brake = max(amax, PROFILE_BRAKE_MARGIN * dec)
            a = min(max((v_target - v) / dt, -brake), amax)
            if cf is None and leader is not None:
                # Gipps' safe speed behind the leader's new state (a sequential update)
                gap = leader.x - CAR_LENGTH_M - x
                bb = follow_brake
                arg = (bb * GIPPS_TAU_S) ** 2 + bb * (2.0 * (gap - STANDSTILL_GAP_M)
                                                     - v * GIPPS_TAU_S) + leader.v ** 2
                v_safe = max(0.0, -bb * GIPPS_TAU_S + math.sqrt(arg)) if arg > 0 else 0.0
                a_f = min(max((v_safe - v) / dt, -follow_brake), amax)
                a = min(a, a_f)
            elif cf is not None and followed is not None:
                x_ahead, v_ahead = before[followed.vid]
                a = iidm_accel(a, v, x_ahead - CAR_LENGTH_M - x, v - v_ahead, amax, cf)
                a = min(max(a, -follow_brake), amax)
            v_new = max(0.0, v + a * dt)
            x_new = x + 0.5 * (v + v_new) * dt
            if leader is not None and x_new > leader.x - CAR_LENGTH_M - 0.5:
                x_new = max(x, leader.x - CAR_LENGTH_M - 0.5)
                v_new = min(v_new, leader.v)
                self.stats.queue_clamps += 1
            if ped_on_road and ped_lane == veh.lane and x < ped_x <= x_new:
                self.stats.conflicts += 1
            veh.x, veh.v = x_new, v_new
            lane_leader[veh.lane] = veh
            ahead = veh
        self.vehicles = [w for w in self.vehicles if w.x <= self.geometry.despawn_x_m]
