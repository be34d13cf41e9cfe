import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from pedcli.frames import crosswalk_to_world, world_to_crosswalk

coord = st.floats(-1e4, 1e4, allow_nan=False)
heading = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)


@given(coord, coord, coord, coord, heading)
def test_round_trip_world_crosswalk_world(x, y, ox, oy, h):
    cx, cy = world_to_crosswalk([x], [y], (ox, oy), h)
    wx, wy = crosswalk_to_world(cx, cy, (ox, oy), h)
    assert abs(wx[0] - x) < 1e-6 and abs(wy[0] - y) < 1e-6


@given(coord, coord, coord, coord, heading)
def test_transform_preserves_distance_to_origin(x, y, ox, oy, h):
    cx, cy = world_to_crosswalk([x], [y], (ox, oy), h)
    assert math.isclose(math.hypot(cx[0], cy[0]), math.hypot(x - ox, y - oy),
                        rel_tol=1e-9, abs_tol=1e-6)


def test_hand_computed_30_degrees():
    # Road heading 30 deg: a point 10 m along the road from the origin.
    h = math.radians(30)
    wx, wy = 112.4 + 10 * math.cos(h), -30.0 + 10 * math.sin(h)
    cx, cy = world_to_crosswalk([wx], [wy], (112.4, -30.0), h)
    np.testing.assert_allclose([cx[0], cy[0]], [10.0, 0.0], atol=1e-9)
    # 2 m to the left of the direction of travel is +y
    wx2, wy2 = 112.4 - 2 * math.sin(h), -30.0 + 2 * math.cos(h)
    cx2, cy2 = world_to_crosswalk([wx2], [wy2], (112.4, -30.0), h)
    np.testing.assert_allclose([cx2[0], cy2[0]], [0.0, 2.0], atol=1e-9)
