"""Action labels along measured tracks: guards g1..g4 + hysteresis + a minimum duration.

Per pedestrian track (sorted by time), causally:

1. velocities from :func:`pedcli.features.kinematics.causal_velocity` (trailing window);
2. standing / moving with a Schmitt trigger: standing once |v| < ``wait_speed_mps``, moving
   again once |v| > ``move_speed_mps`` (the guard's hysteresis, :mod:`pedcli.features.guards`);
3. the guard rules of :func:`pedcli.features.guards.classify`; inside the crosswalk deadband
   approach / walk away follows the last state outside it (cross counting as walk away);
   standing beyond ``wait_zone_m`` keeps the previous state;
4. a minimum duration: the label switches to a new state only after the guards have given
   that state for ``min_duration_s`` (so tracker noise cannot make it flicker). This delays
   every switch by ``min_duration_s`` and never uses a later sample.

Besides the causal labels, :func:`label_track` returns for every sample the *onset* time of
its label's run: the time the guards first gave that state (``min_duration_s`` before the
switch). Onsets are known at the switch, so features may use them; crossings use them as
start and end times.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from pedcli.features.guards import (
    APPROACH,
    CROSS,
    WAIT,
    WALKAWAY,
    GuardThresholds,
    classify,
)

FloatArray = npt.NDArray[np.float64]
CodeArray = npt.NDArray[np.int8]


@dataclass(frozen=True)
class LabelParams:
    """Minimum duration of a state before the label switches (s)."""

    min_duration_s: float = 0.05

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def schmitt_stationary(speed_mps: FloatArray, low: float, high: float) -> npt.NDArray[np.bool_]:
    """Standing flag with hysteresis: True below ``low``, False above ``high``, else held."""
    s = np.asarray(speed_mps, dtype=np.float64)
    state = pd.Series(np.where(s < low, 1.0, np.where(s > high, 0.0, np.nan)))
    first = 1.0 if len(s) and s[0] < (low + high) / 2 else 0.0
    return state.ffill().fillna(first).to_numpy() > 0.5


def raw_labels(
    x_m: FloatArray, y_m: FloatArray, vx_mps: FloatArray, vy_mps: FloatArray,
    road_half_width_m: float, thresholds: GuardThresholds,
) -> CodeArray:
    """Guard codes per sample (steps 2-3 above), before the minimum duration."""
    speed = np.hypot(vx_mps, vy_mps)
    still = schmitt_stationary(speed, thresholds.wait_speed_mps, thresholds.move_speed_mps)
    plain = classify(x_m, y_m, vx_mps, vy_mps, still, road_half_width_m, thresholds)
    # direction inside the deadband: the last moving state outside it (cross -> walk away)
    in_band = np.abs(np.asarray(x_m)) < thresholds.crosswalk_deadband_m
    known = (plain == CROSS) | ((~in_band) & ((plain == APPROACH) | (plain == WALKAWAY)))
    last = pd.Series(np.where(known, plain, np.nan)).ffill().to_numpy()
    hint = np.where(np.isnan(last), plain == WALKAWAY, (last == CROSS) | (last == WALKAWAY))
    out = classify(x_m, y_m, vx_mps, vy_mps, still, road_half_width_m, thresholds,
                   away_hint=hint)
    # standing far from the crosswalk keeps the previous state (wait before any other)
    far = still & (np.abs(np.asarray(x_m)) >= thresholds.wait_zone_m)
    held = pd.Series(np.where(far, np.nan, out)).ffill().fillna(WAIT).to_numpy()
    return held.astype(np.int8)


def min_duration_filter(
    t_s: FloatArray, raw: CodeArray, min_duration_s: float,
) -> tuple[CodeArray, FloatArray]:
    """Apply the minimum duration to raw codes of one track (causal).

    Returns (labels, onset_s): the label of each sample, and the time its label's run began
    in the raw codes (for the first run, the first sample's time).
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = len(raw)
    labels = np.empty(n, dtype=np.int8)
    onset = np.empty(n, dtype=np.float64)
    if n == 0:
        return labels, onset
    change = np.flatnonzero(np.diff(raw) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [n]])
    cur = int(raw[0])
    cur_onset = float(t[0])
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        code = int(raw[a])
        if code == cur:
            labels[a:b] = cur
            onset[a:b] = cur_onset
            continue
        ta = t[a]
        confirmed = np.flatnonzero(t[a:b] - ta >= min_duration_s)
        if len(confirmed) == 0:  # too short: keep the current state
            labels[a:b] = cur
            onset[a:b] = cur_onset
            continue
        c = a + int(confirmed[0])
        labels[a:c] = cur
        onset[a:c] = cur_onset
        cur, cur_onset = code, float(ta)
        labels[c:b] = cur
        onset[c:b] = cur_onset
    return labels, onset


def label_track(
    t_s: FloatArray, x_m: FloatArray, y_m: FloatArray, vx_mps: FloatArray, vy_mps: FloatArray,
    road_half_width_m: float, thresholds: GuardThresholds, params: LabelParams,
) -> tuple[CodeArray, FloatArray]:
    """Causal action codes and run onsets (s) for one track sorted by time."""
    raw = raw_labels(np.asarray(x_m), np.asarray(y_m), np.asarray(vx_mps), np.asarray(vy_mps),
                     road_half_width_m, thresholds)
    return min_duration_filter(np.asarray(t_s), raw, params.min_duration_s)

