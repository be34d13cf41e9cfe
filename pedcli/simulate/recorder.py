"""Recordings of one simulated session on the simulation grid (t >= 0), before the sensors.

The pedestrian's true position and every vehicle's front x and speed are recorded once per
simulation step; :mod:`pedcli.simulate.logbuild` samples the sensor streams from them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pedcli.simulate.vehicles import Vehicle

FloatArray = npt.NDArray[np.float64]


@dataclass
class VehicleTrack:
    """Every vehicle sample on the grid: arrays (m,) of time (s), vehicle index, x (m), speed
    (m/s); ``names`` and ``lanes`` per vehicle index, in order of first appearance."""

    t: FloatArray
    index: npt.NDArray[np.int64]
    x: FloatArray
    v: FloatArray
    names: list[str]
    lanes: list[int]


@dataclass
class Recorder:
    """Appends the pedestrian's position and the vehicles' states at each recorded step."""

    ped_t: list[float] = field(default_factory=list)
    ped_x: list[float] = field(default_factory=list)
    ped_y: list[float] = field(default_factory=list)
    veh_t: list[float] = field(default_factory=list)
    veh_index: list[int] = field(default_factory=list)
    veh_x: list[float] = field(default_factory=list)
    veh_v: list[float] = field(default_factory=list)
    veh_names: list[str] = field(default_factory=list)
    veh_lanes: list[int] = field(default_factory=list)
    _seen: dict[str, int] = field(default_factory=dict)

    @property
    def started(self) -> bool:
        return bool(self.ped_t)

    def record(self, t: float, pos: tuple[float, float], vehicles: list[Vehicle]) -> None:
        """Record the pedestrian at ``pos`` (crosswalk frame, m) and ``vehicles`` at ``t``."""
        self.ped_t.append(t)
        self.ped_x.append(pos[0])
        self.ped_y.append(pos[1])
        for w in vehicles:
            j = self._seen.get(w.vid)
            if j is None:
                j = len(self.veh_names)
                self._seen[w.vid] = j
                self.veh_names.append(w.vid)
                self.veh_lanes.append(w.lane)
            self.veh_t.append(t)
            self.veh_index.append(j)
            self.veh_x.append(w.x)
            self.veh_v.append(w.v)

    def pedestrian(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The pedestrian's track: time (s), x, y (m), arrays (n,)."""
        return np.asarray(self.ped_t), np.asarray(self.ped_x), np.asarray(self.ped_y)

    def vehicles(self) -> VehicleTrack:
        return VehicleTrack(np.asarray(self.veh_t), np.asarray(self.veh_index, dtype=np.int64),
                            np.asarray(self.veh_x), np.asarray(self.veh_v),
                            self.veh_names, self.veh_lanes)
