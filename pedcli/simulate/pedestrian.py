"""The pedestrian: per-participant traits and the walking legs of the ball task.

The ball task (paper, section III): three round trips between two ball boxes on opposite
sidewalks, i.e. six crossings per condition. Each crossing is

1. ``approach``: walk along the sidewalk from a ball box towards the crosswalk, drifting to
   the kerb over the last ``approach_drift_m`` before the wait point, and stop there;
2. ``wait``: stand until a gap is accepted and the crossing delay has passed (zero duration
   when the gap was accepted while approaching and the delay is over on arrival);
3. ``cross``: walk across the road (slightly diagonally towards the destination) to just
   beyond the far kerb;
4. ``walkaway``: walk along the far sidewalk away from the crosswalk to the other ball box,
   where the next crossing's approach starts.

Each leg is a polyline walked with a trapezoidal speed profile (acceleration
``accel_mps2``, deceleration ``decel_mps2``). The cruise speed of a leg is solved so that the
leg's *mean* speed (path length / duration) equals the leg's sampled target speed, so the
measured sidewalk and crossing speeds match the targets rather than the cruise speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pedcli.simulate.scenario import GEOMETRY, Geometry


@dataclass(frozen=True)
class Traits:
    """One participant's walking and gaze traits (drawn once per participant)."""

    sidewalk_speed_mps: float  # personal mean sidewalk speed
    crossing_speed_mps: float  # personal mean crossing speed
    walk_offset_m: float  # distance from the kerb while walking along the sidewalk
    wait_offset_m: float  # mean distance from the kerb while waiting
    gaze_vehicle_share: float  # share of fixations on vehicles while waiting
    intercept_z: float  # participant intercept of the latent decision model, N(0, 1)


def draw_traits(rng: np.random.Generator, params: dict[str, Any]) -> Traits:
    """Draw a participant's traits from the population parameters ``params['pedestrian']``
    (the decision intercept standardised: each condition scales it by its own spread)."""
    p = params["pedestrian"]
    side = float(np.clip(rng.normal(p["sidewalk_speed_mean_mps"],
                                    p["sidewalk_speed_between_sd_mps"]),
                         *p["sidewalk_speed_between_clip_mps"]))
    delta = float(rng.normal(p["crossing_minus_sidewalk_mean_mps"],
                             p["crossing_minus_sidewalk_between_sd_mps"]))
    cross = float(np.clip(side + delta, *p["crossing_speed_between_clip_mps"]))
    return Traits(
        sidewalk_speed_mps=side,
        crossing_speed_mps=cross,
        walk_offset_m=float(rng.uniform(*p["walk_offset_range_m"])),
        wait_offset_m=float(np.clip(rng.normal(*p["wait_offset_between_m"]),
                                    *p["wait_offset_clip_m"])),
        gaze_vehicle_share=float(rng.beta(*p["gaze_vehicle_share_beta"])),
        intercept_z=float(rng.normal()),
    )


def cruise_for_mean(length_m: float, mean_mps: float, v0: float, stop: bool,
                    accel: float, decel: float, creep: tuple[float, float] | None = None
                    ) -> float:
    """Cruise speed whose trapezoidal profile over ``length_m`` has mean speed ``mean_mps``.

    The profile starts at ``v0``, accelerates at ``accel`` (or brakes at ``decel``) to the
    cruise speed, and, when ``stop``, brakes at ``decel`` to rest at the end (with ``creep``
    = (speed, final deceleration): brakes at ``decel`` down to that speed, keeps it and stops
    at the final deceleration, see :meth:`Leg.step`). Falls back to ``mean_mps`` when the leg
    is too short for the profile.
    """
    target_t = length_m / mean_mps

    def stop_time(vc: float) -> float:
        if creep is None:
            return vc / decel
        vk, ds = min(creep[0], vc), creep[1]
        # brake vc -> vk at decel, creep at vk from vk^2/(2 decel) to vk^2/(2 ds) before the
        # end, stop at ds: the same distance vc^2/(2 decel) as without the creep
        return (vc - 0.5 * vk) / decel + 0.5 * vk / ds

    def duration(vc: float) -> float:
        if vc >= v0:
            t1, d1 = (vc - v0) / accel, (vc * vc - v0 * v0) / (2 * accel)
        else:
            t1, d1 = (v0 - vc) / decel, (v0 * v0 - vc * vc) / (2 * decel)
        t3, d3 = (stop_time(vc), vc * vc / (2 * decel)) if stop else (0.0, 0.0)
        d2 = length_m - d1 - d3
        if d2 >= 0:
            return t1 + d2 / vc + t3
        # triangular profile: the peak speed is below vc
        if stop:
            vp = math.sqrt(max((2 * accel * decel * length_m + decel * v0 * v0)
                               / (accel + decel), v0 * v0))
            return (vp - v0) / accel + vp / decel
        vp = math.sqrt(v0 * v0 + 2 * accel * length_m)
        return (vp - v0) / accel

    lo, hi = mean_mps, 1.6 * mean_mps
    if duration(lo) <= target_t:
        return mean_mps
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if duration(mid) < target_t:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


class Leg:
    """A polyline walked with a trapezoidal speed profile (crosswalk frame, m, m/s)."""

    def __init__(self, kind: str, points: list[tuple[float, float]], v0: float,
                 mean_speed_mps: float, stop_at_end: bool, accel: float, decel: float,
                 creep: tuple[float, float] | None = None) -> None:
        self.kind = kind
        self.px = [p[0] for p in points]
        self.py = [p[1] for p in points]
        self.cum = [0.0]
        for i in range(1, len(points)):
            self.cum.append(self.cum[-1] + math.hypot(self.px[i] - self.px[i - 1],
                                                      self.py[i] - self.py[i - 1]))
        self.length = self.cum[-1]
        self.accel, self.decel = accel, decel
        # (speed, final deceleration) of the slow last stretch of a stop; None: no creep
        if creep is not None and (creep[0] <= 0 or creep[1] <= decel):
            creep = None
        self.creep = creep
        self.stop_at_end = stop_at_end
        self.v_cruise = cruise_for_mean(self.length, mean_speed_mps, v0, stop_at_end,
                                        accel, decel, creep)
        self.s = 0.0
        self.v = v0
        self.done = False

    def remaining(self) -> float:
        return self.length - self.s

    def position(self) -> tuple[float, float]:
        return self.position_at(self.s)

    def position_at(self, s: float) -> tuple[float, float]:
        """The point ``s`` metres along the leg (clamped to its ends)."""
        for i in range(1, len(self.cum)):
            if s <= self.cum[i] or i == len(self.cum) - 1:
                seg = self.cum[i] - self.cum[i - 1]
                f = 0.0 if seg <= 0 else min(max((s - self.cum[i - 1]) / seg, 0.0), 1.0)
                return (self.px[i - 1] + f * (self.px[i] - self.px[i - 1]),
                        self.py[i - 1] + f * (self.py[i] - self.py[i - 1]))
        return self.px[-1], self.py[-1]

    def step(self, dt: float) -> None:
        """Advance the walker by ``dt`` seconds along the leg."""
        v_des = self.v_cruise
        rem = self.remaining()
        brake = self.decel
        if self.stop_at_end:
            v_stop = math.sqrt(2.0 * self.decel * max(rem, 0.0))
            if self.creep is not None:
                # keep the creep speed until the final deceleration's stopping distance
                vk, ds = self.creep
                v_stop = max(v_stop, min(vk, math.sqrt(2.0 * ds * max(rem, 0.0))))
                if v_stop < vk:
                    brake = ds
            v_des = min(v_des, v_stop)
        if v_des >= self.v:
            v_new = min(v_des, self.v + self.accel * dt)
        else:
            v_new = max(v_des, self.v - brake * dt)
        ds = 0.5 * (self.v + v_new) * dt
        if self.stop_at_end and ds >= rem - 1e-3 and v_new < 0.05:
            ds, v_new = rem, 0.0
        if ds >= rem:
            ds = rem
            self.done = True
        self.s += ds
        self.v = v_new if not (self.done and self.stop_at_end) else 0.0


def approach_leg(start: tuple[float, float], side: int, direction: int, traits: Traits,
                 target_mean_mps: float, wait: tuple[float, float],
                 profile: tuple[float, float], geometry: Geometry = GEOMETRY,
                 drift_m: float = 3.5, creep: tuple[float, float] | None = None) -> Leg:
    """Approach from ``start`` on sidewalk ``side`` (-1: y<0, +1: y>0) moving along
    ``direction`` (+1: +x) to the wait point ``wait`` = (x, distance from the kerb), with
    ``profile`` = (acceleration, deceleration) (m/s^2), moving in from the walking line to
    the waiting distance over the last ``drift_m`` along the kerb (straight from ``start``
    when the approach is shorter); ``creep`` = (speed, final deceleration): the arrival
    brakes at the deceleration down to that speed and stops at the final one."""
    x_wait, wait_offset_m = wait
    h = geometry.half_width_m
    y_walk = side * (h + traits.walk_offset_m)
    y_wait = side * (h + wait_offset_m)
    x_bend = x_wait - direction * drift_m
    pts = [start, (x_bend, y_walk), (x_wait, y_wait)]
    if (x_bend - start[0]) * direction <= 0:
        pts = [start, (x_wait, y_wait)]
    return Leg("approach", pts, 0.0, target_mean_mps, True, *profile, creep=creep)


def cross_leg(start: tuple[float, float], side: int, drift_m: float, far_offset_m: float,
              v0: float, target_mean_mps: float, profile: tuple[float, float],
              geometry: Geometry = GEOMETRY) -> Leg:
    """Cross from ``start`` on ``side`` to the far sidewalk, ending ``far_offset_m`` beyond
    the far kerb, ``drift_m`` along x from the start (``profile``: accel, decel)."""
    h = geometry.half_width_m
    end = (start[0] + drift_m, -side * (h + far_offset_m))
    return Leg("cross", [start, end], v0, target_mean_mps, False, *profile)


def walkaway_leg(start: tuple[float, float], side: int, direction: int, traits: Traits,
                 v0: float, target_mean_mps: float, profile: tuple[float, float],
                 geometry: Geometry = GEOMETRY) -> Leg:
    """Walk away on ``side`` along ``direction`` to the ball box at x = direction * ball
    distance, moving out to the walking offset over the first 2.5 m (``profile``: accel,
    decel)."""
    h = geometry.half_width_m
    y_walk = side * (h + traits.walk_offset_m)
    x_ball = direction * geometry.ball_distance_m
    pts = [start, (start[0] + direction * 2.5, y_walk), (x_ball, y_walk)]
    return Leg("walkaway", pts, v0, target_mean_mps, True, *profile)
