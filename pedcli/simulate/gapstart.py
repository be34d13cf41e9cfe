"""Gap starts within one simulation step: vehicle passes, the next vehicle, a safe start.

A gap starts when a vehicle's front x passes the pedestrian's x (x_vehicle - x_ped goes from
< 0 to >= 0); the instant is interpolated linearly within the step, and so are the
positions of the pedestrian and of the other vehicles at that instant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pedcli.simulate.scenario import Geometry
from pedcli.simulate.vehicles import Behaviour, Vehicle


@dataclass(frozen=True)
class Step:
    """One simulation step from ``t`` to ``t + dt`` (s): the pedestrian's position before and
    after (crosswalk frame, m), each vehicle's x before (by id), and the vehicles after."""

    t: float
    dt: float
    prev_pos: tuple[float, float]
    pos: tuple[float, float]
    prev_x: dict[str, float]
    vehicles: list[Vehicle]

    def fraction(self, t_pass: float) -> float:
        return (t_pass - self.t) / self.dt

    def ped_at(self, f: float) -> tuple[float, float]:
        """Pedestrian position at fraction ``f`` of the step."""
        return (self.prev_pos[0] + f * (self.pos[0] - self.prev_pos[0]),
                self.prev_pos[1] + f * (self.pos[1] - self.prev_pos[1]))

    def others_at(self, f: float, exclude: Vehicle) -> list[tuple[float, Vehicle]]:
        """(x at fraction ``f``, vehicle) of the vehicles present before the step, except
        ``exclude``."""
        return [(self.prev_x[w.vid] + f * (w.x - self.prev_x[w.vid]), w)
                for w in self.vehicles if w is not exclude and w.vid in self.prev_x]


def vehicle_passes(step: Step) -> list[tuple[float, Vehicle]]:
    """(pass time (s), vehicle) of every vehicle passing the pedestrian's x in the step, in
    time order."""
    passes: list[tuple[float, Vehicle]] = []
    for w in step.vehicles:
        x0 = step.prev_x.get(w.vid)
        if x0 is None:
            continue
        d0 = x0 - step.prev_pos[0]
        d1 = w.x - step.pos[0]
        if d0 < 0 <= d1:
            f = -d0 / (d1 - d0) if d1 != d0 else 1.0
            passes.append((step.t + f * step.dt, w))
    passes.sort(key=lambda pw: pw[0])
    return passes


def next_vehicle(step: Step, f: float, xp: float,
                 passing: Vehicle) -> tuple[float, Vehicle] | None:
    """The next approaching vehicle at fraction ``f``: the nearest one whose front is behind
    the pedestrian's x ``xp`` (either lane), as (its x, vehicle); None when there is none."""
    best: tuple[float, Vehicle] | None = None
    for xv, w in step.others_at(f, passing):
        if xv < xp and (best is None or xv > best[0]):
            best = (xv, w)
    return best


def time_to_reach(dist: float, v: float, amax: float, vmax: float) -> float:
    """Time (s) to drive ``dist`` from speed ``v`` accelerating at ``amax`` up to ``vmax``."""
    if dist <= 0:
        return 0.0
    t_acc = max(vmax - v, 0.0) / amax
    d_acc = v * t_acc + 0.5 * amax * t_acc * t_acc
    if d_acc >= dist:
        return (-v + math.sqrt(v * v + 2 * amax * dist)) / amax
    return t_acc + (dist - d_acc) / vmax


def safe_start_time(step: Step, f: float, ped: tuple[float, float], passing: Vehicle,
                    behaviour: Behaviour, crossing_speed_mps: float, geo: Geometry) -> float:
    """Latest start (s after the pass) that clears each approaching vehicle's lane, walking at
    ``crossing_speed_mps``, before it could arrive at full acceleration (1e9: no vehicle)."""
    xp, yp = ped
    t_safe = 1e9
    for xv, w in step.others_at(f, passing):
        if xv >= xp:
            continue
        far_edge = abs(geo.lane_center_y(w.lane) - yp) + geo.lane_width_m / 2.0
        t_w = (time_to_reach(xp - xv, w.v, behaviour.max_accel_mps2, w.v_full)
               - far_edge / crossing_speed_mps)
        t_safe = min(t_safe, t_w)
    return t_safe


def approaching_ids(vehicles: list[Vehicle], xp: float) -> list[str]:
    """Ids of the vehicles behind the pedestrian's x ``xp``, nearest first."""
    up = [w for w in vehicles if w.x < xp]
    up.sort(key=lambda w: xp - w.x)
    return [w.vid for w in up]
