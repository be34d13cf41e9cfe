"""Walking speeds from the labelled tracks, measured as the paper's authors measured them.

The authors (``main_discrete_state.m``) resampled positions every 0.1 s, smoothed them with an
equal-weight moving average of 11 samples, took finite differences of the smoothed positions
and smoothed those with a moving average of 5 samples; a state's speed is the mean of
|velocity| over its samples; 0.10 m/s separates walking from standing. Here, per pedestrian
track of ``actions.parquet``:

1. x and y linearly interpolated onto a 0.1 s grid over the track's span (``RESAMPLE_DT_S``);
2. centred moving average of ``POSITION_WINDOW`` = 11 samples (1.1 s);
3. central finite differences (:func:`numpy.gradient`);
4. centred moving average of ``VELOCITY_WINDOW`` = 5 samples (0.5 s) of each component;
   only full windows are kept (the first and last 0.7 s of a track have no speed).
   The windows are centred, not causal: this is a descriptive statistic of whole crossings,
   not a feature used for prediction.
5. Each grid sample takes the action label of the last labelled sample at or before it.

Per crossing of ``crossings.parquet``:

* ``crossing_speed_mps``: mean speed over the grid samples from the crossing's start (the
  start of motion) to ``road_exit_s`` (the far kerb): the whole cross state;
* ``sidewalk_speed_before_mps`` / ``_after_mps``: mean speed over the walking samples (speed
  above ``WALKING_SPEED_MPS``) labelled approach between the previous crossing's end and this
  crossing's start / labelled walkaway between this crossing's end and the next one's start.

No sample in a window gives an empty (NaN) value, counted by the speed summary.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

RESAMPLE_DT_S = 0.1
POSITION_WINDOW = 11
VELOCITY_WINDOW = 5
WALKING_SPEED_MPS = 0.10
SPEED_COLUMNS = ("sidewalk_speed_before_mps", "sidewalk_speed_after_mps", "crossing_speed_mps")
METHOD = (
    f"positions interpolated onto a {RESAMPLE_DT_S} s grid, centred moving average of "
    f"{POSITION_WINDOW} samples ({POSITION_WINDOW * RESAMPLE_DT_S:.1f} s), central finite "
    f"differences, centred moving average of {VELOCITY_WINDOW} samples "
    f"({VELOCITY_WINDOW * RESAMPLE_DT_S:.1f} s) of the velocity (full windows only; centred, "
    "not causal: a descriptive statistic); speed = |velocity|. crossing: mean speed from the "
    "crossing start (start of motion) to road_exit_s (the far kerb); sidewalk: mean speed over "
    f"the approach samples before and the walkaway samples after the crossing faster than "
    f"{WALKING_SPEED_MPS} m/s (walking; the authors' threshold). As in the authors' "
    "main_discrete_state.m (11- and 5-sample windows at 0.1 s)")


def _moving_average(a: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over full windows only, shape (len(a) - window + 1,)."""
    return np.convolve(a, np.ones(window) / window, mode="valid")


def track_speed(t_s: np.ndarray, x_m: np.ndarray, y_m: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Grid times (s) and smoothed speeds (m/s) of one track (steps 1-4), equal shapes."""
    if t_s.size < 2:
        return np.zeros(0), np.zeros(0)
    grid = t_s[0] + RESAMPLE_DT_S * np.arange(int((t_s[-1] - t_s[0]) / RESAMPLE_DT_S) + 1)
    if grid.size < POSITION_WINDOW + VELOCITY_WINDOW + 1:
        return np.zeros(0), np.zeros(0)
    vel = []
    for c in (x_m, y_m):
        pos = _moving_average(np.interp(grid, t_s, c), POSITION_WINDOW)
        vel.append(_moving_average(np.gradient(pos, RESAMPLE_DT_S), VELOCITY_WINDOW))
    lag = (POSITION_WINDOW - 1) // 2 + (VELOCITY_WINDOW - 1) // 2
    return grid[lag:lag + vel[0].size], np.hypot(vel[0], vel[1])


def _mean(speed: np.ndarray, mask: np.ndarray) -> float:
    return float(speed[mask].mean()) if mask.any() else float("nan")


def _track_rows(track: pd.DataFrame, crossings: pd.DataFrame) -> list[list[float]]:
    t = track["t_s"].to_numpy(dtype=float)
    grid, speed = track_speed(t, track["x_m"].to_numpy(dtype=float),
                              track["y_m"].to_numpy(dtype=float))
    labels = track["action"].to_numpy()
    label = labels[np.clip(np.searchsorted(t, grid, side="right") - 1, 0, None)] \
        if grid.size else labels[:0]
    walking = speed > WALKING_SPEED_MPS
    starts = crossings["start_s"].to_numpy(dtype=float)
    ends = crossings["end_s"].to_numpy(dtype=float)
    exits = crossings["road_exit_s"].to_numpy(dtype=float)
    rows = []
    for i in range(len(crossings)):
        prev_end = ends[i - 1] if i else -np.inf
        next_start = starts[i + 1] if i + 1 < len(crossings) else np.inf
        before = walking & (label == "approach") & (grid > prev_end) & (grid < starts[i])
        after = walking & (label == "walkaway") & (grid >= ends[i]) & (grid < next_start)
        cross = (grid >= starts[i]) & (grid <= exits[i])
        rows.append([_mean(speed, before), _mean(speed, after), _mean(speed, cross)])
    return rows


def crossing_speeds(actions: pd.DataFrame, crossings: pd.DataFrame) -> pd.DataFrame:
    """The crossings table with its three speed columns measured as described above (m/s)."""
    out = crossings.copy()
    vals = np.full((len(crossings), len(SPEED_COLUMNS)), np.nan)
    keys = ["session_id", "pedestrian_id"]
    tracks = {k: g for k, g in actions.groupby(keys, sort=False)}
    for key, grp in crossings.groupby(keys, sort=False):
        track = tracks.get(key)
        if track is None:
            continue
        order = grp.sort_values("start_s")
        rows = _track_rows(track.sort_values("t_s", kind="stable"), order)
        vals[crossings.index.get_indexer(order.index)] = rows
    for j, col in enumerate(SPEED_COLUMNS):
        out[col] = vals[:, j]
    return out
