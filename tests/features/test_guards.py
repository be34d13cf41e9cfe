"""The guards g1..g4 with thresholds, one case per rule."""

from __future__ import annotations

import numpy as np

from pedcli.features.guards import (
    APPROACH,
    CODES,
    CROSS,
    WAIT,
    WALKAWAY,
    GuardThresholds,
    code_names,
    guard_state,
)
from pedcli.tables import ACTIONS

HALF = 3.5  # two 3.5 m lanes


def test_codes_follow_tables_actions() -> None:
    assert [CODES[a] for a in ACTIONS] == [APPROACH, WAIT, CROSS, WALKAWAY] == [0, 1, 2, 3]
    assert list(code_names([0, 1, 2, 3])) == list(ACTIONS)


def test_each_guard_on_both_sides_of_the_crosswalk() -> None:
    # x, y, vx, vy -> expected
    cases = [
        (-10.0, 4.5, 1.4, 0.0, APPROACH),    # upstream, walking towards x = 0
        (10.0, 4.5, -1.4, 0.0, APPROACH),    # downstream, walking towards x = 0
        (-10.0, -4.5, 1.4, 0.0, APPROACH),   # other side of the road
        (-10.0, 4.5, -1.4, 0.0, WALKAWAY),
        (10.0, -4.5, 1.4, 0.0, WALKAWAY),
        (0.2, 4.0, 0.05, -0.1, WAIT),        # standing at the kerb (tracker noise)
        (0.2, 1.0, 0.0, 0.0, WAIT),          # standing on the road
        (0.0, 2.0, 0.0, -1.6, CROSS),        # on the road
        (0.0, -2.0, 0.1, 1.6, CROSS),
        (0.0, 1.0, 0.9, 0.9, CROSS),         # on the road any motion is crossing
        (0.1, 3.9, 0.0, -1.0, CROSS),        # stepping off the kerb (inside the kerb band)
        (0.1, -3.9, 0.0, -1.0, CROSS),       # stepping onto the far kerb
        (1.0, 6.0, 0.3, 1.0, WALKAWAY),      # lateral motion far from the road is not crossing
        (-1.0, 4.0, 1.2, 0.5, APPROACH),     # mostly along x in the kerb band
    ]
    x, y, vx, vy, want = (np.array(c) for c in zip(*cases, strict=True))
    got = guard_state(x, y, vx, vy, HALF)
    assert got.dtype == np.int8
    assert got.tolist() == want.tolist()


def test_hysteresis_keeps_wait_until_move_speed() -> None:
    th = GuardThresholds(wait_speed_mps=0.3, move_speed_mps=0.5)
    speed = np.array([0.2, 0.4, 0.6])
    kw = dict(x_m=-5.0, y_m=4.5, vx_mps=speed, vy_mps=0.0, road_half_width_m=HALF,
              thresholds=th)
    assert guard_state(**kw).tolist() == [WAIT, APPROACH, APPROACH]
    assert guard_state(**kw, prev=np.full(3, WAIT)).tolist() == [WAIT, WAIT, APPROACH]
    assert guard_state(**kw, prev=np.full(3, APPROACH)).tolist() == [WAIT, APPROACH, APPROACH]


def test_deadband_follows_previous_state() -> None:
    # just past the crosswalk centre line after crossing: sign(x) says approach
    x, y, vx, vy = -0.2, -4.5, 1.4, 0.0
    assert guard_state(x, y, vx, vy, HALF) == APPROACH
    assert guard_state(x, y, vx, vy, HALF, prev=CROSS) == WALKAWAY
    assert guard_state(x, y, vx, vy, HALF, prev=WALKAWAY) == WALKAWAY
    # arriving: an approaching pedestrian overshooting x = 0 stays approaching
    assert guard_state(0.2, 4.5, 1.0, 0.0, HALF, prev=APPROACH) == APPROACH
    # outside the deadband the sign rules
    assert guard_state(-2.0, -4.5, 1.4, 0.0, HALF, prev=CROSS) == APPROACH


def test_broadcasts_over_shapes() -> None:
    x = np.zeros((4, 3))
    got = guard_state(x, 2.0, 0.0, np.linspace(-2, 2, 3), HALF)
    assert got.shape == (4, 3)
    assert (got[:, 1] == WAIT).all() and (got[:, [0, 2]] == CROSS).all()
