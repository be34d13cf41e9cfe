"""Geometry of the simulated study: the road, crosswalk, kerbs, ball positions, world frame.

Everything inside the simulator runs in the crosswalk frame of docs/design.md (x along the road in
the direction of travel, y across, origin at the crosswalk centre on the road centre line,
metres). Only the logs are written in the world frame, which is offset and rotated from it
(:data:`WORLD_ORIGIN_XY_M`, :data:`WORLD_ROAD_HEADING_RAD`), as a VR scene's frame would be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedcli.frames import crosswalk_to_world
from pedcli.scene import Scene

FloatArray = npt.NDArray[np.float64]

CONDITIONS = ("defensive", "normal", "aggressive")

# The VR scene's world frame (an arbitrary Unity-like frame; assumption).
WORLD_ORIGIN_XY_M = (112.4, -30.0)
WORLD_ROAD_HEADING_RAD = 2.0944  # 120 degrees


@dataclass(frozen=True)
class Geometry:
    """Road and task layout in the crosswalk frame (metres).

    Paper: one-way road with two lanes (lane width 3.5 m is the issue's), sidewalks both
    sides, unsignalised mid-block crosswalk. Assumptions: crosswalk 3 m wide, vehicles spawn
    150 m upstream (paper) and leave 80 m downstream. Table I's wait area, where defensive
    and normal vehicles slow, is the kerb strip ``wait_area_depth_m`` (2 m) deep along
    |x| < ``wait_area_half_length_m`` (3 m).

    ``sidewalk_width_m`` is not read by the simulation: how far from the kerb the pedestrian
    walks and waits is the ``pedestrian`` block's (walking 1.0-2.4 m, waiting 0.05-2.0 m).
    ``decision_zone_m`` and ``ball_distance_m`` are defaults only: a session takes them from
    the ``task`` block of the parameter file (11 m; 10.36 m, the ball boxes upstream on the
    y<0 side and downstream on the y>0 side), see docs/simulator.md, Scene.
    """

    lanes: int = 2
    lane_width_m: float = 3.5
    crosswalk_width_m: float = 3.0
    sidewalk_width_m: float = 4.0
    decision_zone_m: float = 3.0
    ball_distance_m: float = 12.0
    spawn_x_m: float = -150.0
    despawn_x_m: float = 80.0
    wait_area_depth_m: float = 2.0  # the kerb strip Table I calls wait area ...
    wait_area_half_length_m: float = 3.0  # ... along |x| < this (the paper's zone D)

    @property
    def half_width_m(self) -> float:
        """Road centre line to kerb (m)."""
        return self.lanes * self.lane_width_m / 2.0

    def lane_center_y(self, lane: int) -> float:
        """Lane 1 is the right-hand lane (y < 0), lane 2 the left-hand one (y > 0)."""
        return (lane - 1.5) * self.lane_width_m


GEOMETRY = Geometry()


def make_scene(participant_id: str, condition: str, geometry: Geometry = GEOMETRY) -> Scene:
    """The session's scene (world-frame crosswalk pose) for the log."""
    return Scene(
        session_id=f"{participant_id}-{condition}", participant_id=participant_id,
        condition=condition, origin_x_m=WORLD_ORIGIN_XY_M[0], origin_y_m=WORLD_ORIGIN_XY_M[1],
        road_heading_rad=WORLD_ROAD_HEADING_RAD, crosswalk_width_m=geometry.crosswalk_width_m,
        lanes=geometry.lanes, lane_width_m=geometry.lane_width_m, one_way=True,
        decision_zone_m=geometry.decision_zone_m,
    )


def to_world(x_m: FloatArray, y_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Crosswalk-frame positions (n,) to the world frame of the logs (n,)."""
    return crosswalk_to_world(x_m, y_m, WORLD_ORIGIN_XY_M, WORLD_ROAD_HEADING_RAD)
