"""The crosswalk frame and the world <-> crosswalk transform.

Crosswalk frame (docs/design.md): origin on the crosswalk centre line at the road centre line;
x along the road, positive in the direction of vehicle travel (``road_heading_rad`` in the
world frame); y across the road (x rotated +90 degrees). Units: metres.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def world_to_crosswalk(
    x_world_m: npt.ArrayLike, y_world_m: npt.ArrayLike,
    origin_xy_m: tuple[float, float], road_heading_rad: float,
) -> tuple[FloatArray, FloatArray]:
    """Map world positions (shape (n,)) to crosswalk-frame positions (shape (n,))."""
    dx = np.asarray(x_world_m, dtype=np.float64) - origin_xy_m[0]
    dy = np.asarray(y_world_m, dtype=np.float64) - origin_xy_m[1]
    c, s = np.cos(road_heading_rad), np.sin(road_heading_rad)
    return c * dx + s * dy, -s * dx + c * dy


def crosswalk_to_world(
    x_m: npt.ArrayLike, y_m: npt.ArrayLike,
    origin_xy_m: tuple[float, float], road_heading_rad: float,
) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`world_to_crosswalk`."""
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    c, s = np.cos(road_heading_rad), np.sin(road_heading_rad)
    return origin_xy_m[0] + c * x - s * y, origin_xy_m[1] + s * x + c * y
