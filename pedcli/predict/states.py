"""Discrete states q1..q4 and the guards g1..g4 on the filtered velocity.

Codes: 0 approach (q1), 1 wait (q2), 2 cross (q3), 3 walkaway (q4), in the order of
:data:`pedcli.tables.ACTIONS`. The paper's guards (section IV) are written with exact zeros
(``v_x != 0``); on tracked data they need thresholds:

- g2 wait: speed ``hypot(vx, vy) < wait_speed_mps``;
- g3 cross: otherwise, when the motion is mostly across the road, ``|vy| >= |vx|``;
- g1 approach: otherwise, ``sign(x) * vx < 0`` (moving along the sidewalk towards x = 0);
- g4 walkaway: otherwise (``sign(x) * vx >= 0``, moving away from the crosswalk).
"""

from __future__ import annotations

import numpy as np

from pedcli.tables import ACTIONS

APPROACH, WAIT, CROSS, WALKAWAY = 0, 1, 2, 3
STATE_NAMES = np.array(ACTIONS, dtype=object)

WAIT_SPEED_MPS = 0.3


def guard_states(x: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                 wait_speed_mps: float = WAIT_SPEED_MPS) -> np.ndarray:
    """Discrete state code for each filtered state (any equal shapes) -> int8 array."""
    x = np.asarray(x, dtype=np.float64)
    vx = np.asarray(vx, dtype=np.float64)
    vy = np.asarray(vy, dtype=np.float64)
    speed = np.hypot(vx, vy)
    q = np.where(np.sign(x) * vx < 0, APPROACH, WALKAWAY)
    q = np.where(np.abs(vy) >= np.abs(vx), CROSS, q)
    q = np.where(speed < wait_speed_mps, WAIT, q)
    return q.astype(np.int8)
