"""The pedestrian's position features of Table II, defined once (features, predict, simulate).

In the crosswalk frame (x along the road, 0 on the crosswalk centre line; y across it, 0 on
the road centre line; the road is |y| < ``half_road_m``), as the released VR gap table holds
them (``main_GapData_v1.m``; docs/features.md has the evidence):

- ``curb_distance_m`` = |y| - half_road_m: to the edge of the road on the pedestrian's own
  side (positive on the sidewalk, negative on the road), the authors' lane-dependent kerb
  (their fixed-kerb distance less the road width for the far side).
- ``cw_distance_m`` = hypot(x, curb_distance_m): straight-line distance to the point where the
  crosswalk centre line meets that kerb (the paper's Table II says "longitudinal distance";
  the released table's values are this distance: it is never below |curb_distance_m|).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def curb_distance(y_m: npt.ArrayLike, half_road_m: npt.ArrayLike) -> FloatArray:
    """|y| - half road width (m), element-wise (broadcasting)."""
    return np.abs(np.asarray(y_m, dtype=np.float64)) - np.asarray(half_road_m, dtype=np.float64)


def cw_distance(x_m: npt.ArrayLike, y_m: npt.ArrayLike, half_road_m: npt.ArrayLike
                ) -> FloatArray:
    """Distance (m) to the crosswalk's kerb point on the pedestrian's side, element-wise."""
    return np.hypot(np.asarray(x_m, dtype=np.float64), curb_distance(y_m, half_road_m))
