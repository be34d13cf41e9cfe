"""Movement while waiting: sway around the wait point and occasional small steps.

Nobody stands exactly still. While waiting the pedestrian's position is the wait point plus

- a **sway**: a smooth random motion whose velocity is an Ornstein-Uhlenbeck process
  (sd ``sway_speed_sd_mps``, time constant ``sway_tau_s``) pulled back to the wait point
  with time constant ``sway_return_s`` (a few centimetres, speeds of a few cm/s);
- **steps**: at rate ``step_rate_hz`` a small step of ``step_length_range_m`` at
  ``step_speed_range_mps``, towards the kerb with probability ``step_kerb_prob`` (creeping
  up; never closer than ``kerb_min_m`` to the kerb), otherwise along the kerb.

A pedestrian who has decided to take the coming gap creeps towards the kerb before it opens
(:meth:`Sway.creep`, a rolling start). All parameters are in the ``pedestrian.waiting``
block of the parameter file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Sway:
    """Offset (m, crosswalk frame) from the wait point and its speed (m/s)."""

    rng: np.random.Generator
    params: dict[str, Any]
    side: int  # sidewalk: -1 (y < 0) or +1
    kerb_room_m: float  # distance from the wait point to the kerb minus the minimum
    dx: float = 0.0
    dy: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    speed: float = 0.0
    _step: list[float] = field(default_factory=list)  # remaining length, ux, uy, speed

    def advance(self, dt: float) -> None:
        """Move the offset on by ``dt`` seconds."""
        p = self.params
        a = math.exp(-dt / float(p["sway_tau_s"]))
        sd = float(p["sway_speed_sd_mps"]) * math.sqrt(1.0 - a * a)
        ret = dt / float(p["sway_return_s"])
        self.vx = a * self.vx + sd * float(self.rng.normal()) - ret * self.dx
        self.vy = a * self.vy + sd * float(self.rng.normal()) - ret * self.dy
        sx, sy = self.vx * dt, self.vy * dt
        if not self._step and self.rng.random() < float(p["step_rate_hz"]) * dt:
            self._start_step()
        if self._step:
            rem, ux, uy, v = self._step
            ds = min(rem, v * dt)
            sx, sy = sx + ux * ds, sy + uy * ds
            self._step = [rem - ds, ux, uy, v] if rem - ds > 1e-9 else []
        self.dx, self.dy = self.dx + sx, self.dy + sy
        self.speed = math.hypot(sx, sy) / dt

    def creep(self) -> None:
        """Start moving up to the kerb (``creep_length_range_m`` at ``creep_speed_range_mps``)."""
        p = self.params
        room = self.kerb_room_m + self.side * self.dy
        length = min(float(self.rng.uniform(*p["creep_length_range_m"])), max(room, 0.0))
        v = float(self.rng.uniform(*p["creep_speed_range_mps"]))
        self._step = [length, 0.0, -float(self.side), v] if length > 1e-3 else []

    def _start_step(self) -> None:
        p = self.params
        length = float(self.rng.uniform(*p["step_length_range_m"]))
        v = float(self.rng.uniform(*p["step_speed_range_mps"]))
        if self.rng.random() < float(p["step_kerb_prob"]):
            room = self.kerb_room_m + self.side * self.dy  # towards the road is -side
            length = min(length, max(room, 0.0))
            ux, uy = 0.0, -float(self.side)
        else:
            ux, uy = (1.0 if self.rng.random() < 0.5 else -1.0), 0.0
        if length > 1e-3:
            self._step = [length, ux, uy, v]
