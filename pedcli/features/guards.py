"""The paper's guard conditions g1..g4 (section IV) with thresholds, vectorised.

The paper's guards, on the continuous state X = (x, y, v_x, v_y) in the crosswalk frame:

- g1 approach:  v_x != 0 and sign(x) * v_x < 0   (moving along the sidewalk towards the crosswalk)
- g2 wait:      v_x = 0 and v_y = 0               (standing)
- g3 cross:     v_y != 0                          (moving across the road)
- g4 walk away: v_x != 0 and sign(x) * v_x > 0   (moving along the sidewalk away from it)

Measured velocities are never exactly zero, so "= 0" and "!= 0" become speed thresholds, and
the position gives the context the bare guards leave out:

1. **wait** (g2) when the speed |v| is below ``wait_speed_mps``. With hysteresis (``prev``
   given and equal to wait) the pedestrian stays in wait until |v| exceeds ``move_speed_mps``.
   Standing further than ``wait_zone_m`` from the crosswalk is not the automaton's wait (which
   always precedes a crossing): with ``prev`` given, the previous state is kept there.
2. **cross** (g3) when moving and either on the road (|y| < road half width) or, within
   ``kerb_band_m`` of the road edge on the sidewalk, moving mostly across the road
   (|v_y| >= ``cross_speed_mps`` and |v_y| >= |v_x|): stepping off the kerb and onto the far one.
3. otherwise **approach** (g1) when sign(x) * v_x < 0 and **walk away** (g4) when it is > 0.
   Within ``crosswalk_deadband_m`` of the crosswalk centre line sign(x) is meaningless, so
   there the previous state decides when ``prev`` is given (after cross or walk away: walk
   away; after approach: approach), and sign(x) * v_x otherwise.

Codes are indices into :data:`pedcli.tables.ACTIONS`: 0 approach, 1 wait, 2 cross,
3 walk away. The predictor (hybrid automaton) calls :func:`guard_state` on its predicted
states with ``prev`` set to the previous predicted codes; :mod:`pedcli.features.actions`
applies the same rules along measured tracks (adding a minimum duration).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from pedcli.tables import ACTIONS

APPROACH: int = 0
WAIT: int = 1
CROSS: int = 2
WALKAWAY: int = 3
CODES: dict[str, int] = {name: i for i, name in enumerate(ACTIONS)}

CodeArray = npt.NDArray[np.int8]


@dataclass(frozen=True)
class GuardThresholds:
    """Thresholds that turn the paper's "= 0" / "!= 0" into measurable conditions.

    Attributes (units in the names):
        wait_speed_mps: speed below which a pedestrian is standing (g2). Tracker noise on
            the causal velocity is a few cm/s; walking is >= 0.8 m/s.
        move_speed_mps: with hysteresis, the speed a waiting pedestrian must exceed to leave
            wait (>= ``wait_speed_mps``).
        cross_speed_mps: |v_y| that counts as "v_y != 0" (g3) next to the road.
        kerb_band_m: width of the sidewalk strip beside the road in which lateral motion is
            crossing (leaving the kerb, reaching the far kerb).
        crosswalk_deadband_m: |x| below which sign(x) is undefined (approach vs walk away is
            then taken from the previous state); half the 3 m crosswalk width, since
            pedestrians wait anywhere on the crosswalk's width.
        wait_zone_m: standing counts as wait only with |x| below this; a pedestrian standing
            further along the sidewalk (e.g. turning round at the ball box) keeps its
            previous state when ``prev`` is given (the automaton has no state for it).
    """

    wait_speed_mps: float = 0.3
    move_speed_mps: float = 0.35
    cross_speed_mps: float = 0.4
    kerb_band_m: float = 0.75
    crosswalk_deadband_m: float = 1.5
    wait_zone_m: float = 6.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


DEFAULT_THRESHOLDS = GuardThresholds()


def classify(
    x_m: npt.ArrayLike, y_m: npt.ArrayLike, vx_mps: npt.ArrayLike, vy_mps: npt.ArrayLike,
    stationary: npt.ArrayLike, road_half_width_m: npt.ArrayLike,
    thresholds: GuardThresholds = DEFAULT_THRESHOLDS,
    away_hint: npt.ArrayLike | None = None,
) -> CodeArray:
    """Action codes given an already decided ``stationary`` flag (rules 1-3 above).

    ``away_hint`` (bool, optional): inside the crosswalk deadband, True means walk away and
    False approach; where absent the sign of x * v_x decides. All arguments broadcast.
    """
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    vx = np.asarray(vx_mps, dtype=np.float64)
    vy = np.asarray(vy_mps, dtype=np.float64)
    half = np.asarray(road_half_width_m, dtype=np.float64)
    still = np.asarray(stationary, dtype=bool)
    ay = np.abs(y)
    on_road = ay < half
    lateral = (np.abs(vy) >= thresholds.cross_speed_mps) & (np.abs(vy) >= np.abs(vx))
    crossing = on_road | (lateral & (ay < half + thresholds.kerb_band_m))
    sx = np.where(x >= 0.0, 1.0, -1.0)
    away = sx * vx > 0.0
    if away_hint is not None:
        in_band = np.abs(x) < thresholds.crosswalk_deadband_m
        away = np.where(in_band, np.asarray(away_hint, dtype=bool), away)
    out = np.where(away, WALKAWAY, APPROACH)
    out = np.where(crossing, CROSS, out)
    out = np.where(still, WAIT, out)
    return np.asarray(out, dtype=np.int8)


def guard_state(
    x_m: npt.ArrayLike, y_m: npt.ArrayLike, vx_mps: npt.ArrayLike, vy_mps: npt.ArrayLike,
    road_half_width_m: npt.ArrayLike,
    thresholds: GuardThresholds = DEFAULT_THRESHOLDS,
    prev: npt.ArrayLike | None = None,
) -> CodeArray:
    """The discrete state (action code) whose guard the continuous state satisfies.

    Args:
        x_m, y_m: positions in the crosswalk frame (m), any broadcastable shapes.
        vx_mps, vy_mps: velocities (m/s), estimated causally.
        road_half_width_m: lanes * lane_width / 2 (m), scalar or per element.
        thresholds: :class:`GuardThresholds`.
        prev: previous action codes (same shape), or None. When given, a waiting pedestrian
            stays in wait until the speed exceeds ``move_speed_mps`` (hysteresis), and inside
            the crosswalk deadband approach/walk away follows the previous state.

    Returns:
        ``np.int8`` array of codes (0 approach, 1 wait, 2 cross, 3 walk away), broadcast shape.
    """
    vx = np.asarray(vx_mps, dtype=np.float64)
    vy = np.asarray(vy_mps, dtype=np.float64)
    speed = np.hypot(vx, vy)
    away_hint = None
    if prev is None:
        stationary = speed < thresholds.wait_speed_mps
    else:
        p = np.asarray(prev)
        limit = np.where(p == WAIT, thresholds.move_speed_mps, thresholds.wait_speed_mps)
        stationary = speed < limit
        x = np.asarray(x_m, dtype=np.float64)
        sx = np.where(x >= 0.0, 1.0, -1.0)
        away_hint = np.where(p == APPROACH, False,
                             np.where((p == CROSS) | (p == WALKAWAY), True, sx * vx > 0.0))
    out = classify(x_m, y_m, vx, vy, stationary, road_half_width_m, thresholds, away_hint)
    if prev is not None:
        far = stationary & (np.abs(np.asarray(x_m, dtype=np.float64)) >= thresholds.wait_zone_m)
        out = np.where(far, np.asarray(prev), out).astype(np.int8)
    return out


def code_names(codes: npt.ArrayLike) -> npt.NDArray[np.object_]:
    """Action names for an array of codes."""
    return np.asarray(ACTIONS, dtype=object)[np.asarray(codes, dtype=np.int64)]
