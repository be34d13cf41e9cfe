"""A causal wait time from the released VR gap table's cumulative wait (``wait_time_s``).

The authors accumulate the wait of a crossing gap by gap (``main_vehicleGapsRecalculate.m``):
the gap in which the wait starts adds its end minus the wait start, every later gap adds its
own duration (end - start, which the released table gives as ``actual_gap_s``), and the gap
in which the crossing starts adds the crossing start minus its start. The value written on a
gap is the sum up to and including that gap, i.e. the wait **at the gap's end** (for the
accepted gap, at the crossing start): it uses time after the gap start, so it is not causal.

The causal value is the sum over the gaps before, which :func:`causal_wait_time` recovers
from the released columns alone (checked on every row of the shared p01-p10 table by
``tests/features/test_wait.py``):

- **rejected gap**: ``max(wait_time_s - actual_gap_s, 0)``. After the gap in which the wait
  starts, the increment equals ``actual_gap_s`` exactly; in that gap the wait is shorter than
  the gap (the wait began inside it, so nothing was accumulated at its start: 0).
- **accepted gap** whose previous gap of the crossing is in the table (it ends 0.1 s, one
  sample, before this one starts): the previous gap's released wait (the wait at its end).
- **accepted gap** whose previous gap is missing (the sheet's undocumented crossing-decision
  code 1, left out of the released table, marks the gap in which the pedestrian started
  walking when reaching the road fell in the next one; the authors then copy that wait to the
  accepted gap): the released wait itself, which stopped growing at the crossing start, before
  this gap began.
- **accepted gap with no earlier gap of its crossing in the table** (never the case in the
  shared table, where every crossing starts with a rejected approach gap): the part that may
  have accrued inside the gap is at most ``on_road_offset_s``, so the lower bound
  ``max(wait_time_s - on_road_offset_s, 0)`` is used (it never counts time after the gap
  start).

The authors' sum misses one 0.1 s sample per gap boundary; the causal value keeps their
accumulation (it is their wait, only stopped at the gap start).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.errors import InputError

CAUSAL_WAIT_COLUMNS = ("session_id", "participant_id", "crossing_id", "gap_start_s",
                       "wait_time_s", "accepted", "actual_gap_s")
# a gap of the crossing is missing before this one when this one starts later than the
# previous gap's end plus this (s): contiguous gaps are 0.1 s apart in the released table,
# a missing gap leaves at least 2.7 s (p01-p10)
MISSING_GAP_SLACK_S = 1.0


def causal_wait_time(df: pd.DataFrame) -> pd.Series:
    """The wait accumulated up to each gap's start (s), shape (len(df),), aligned to df.index.

    ``df`` is a gaps table in the released layout (see the module docstring for the rule);
    rows may come in any order or be a subset. ``on_road_offset_s`` is needed only for an
    accepted gap with no earlier gap of its crossing. Raises :class:`InputError` naming the
    missing columns.
    """
    missing = [c for c in CAUSAL_WAIT_COLUMNS if c not in df.columns]
    if missing:
        raise InputError("a causal wait time needs the released table's column(s) "
                         f"{', '.join(missing)}")
    key = ["participant_id", "session_id", "crossing_id"]
    d = df.sort_values([*key, "gap_start_s"], kind="stable")
    wait = d["wait_time_s"].to_numpy(np.float64)
    actual = d["actual_gap_s"].to_numpy(np.float64)
    start = d["gap_start_s"].to_numpy(np.float64)
    accepted = d["accepted"].astype(bool).to_numpy()
    group = d.groupby(key, sort=False, dropna=False).ngroup().to_numpy()
    has_prev = np.r_[False, group[1:] == group[:-1]]
    prev_wait = np.r_[np.nan, wait[:-1]]
    prev_end = np.r_[np.nan, start[:-1] + actual[:-1]]
    contiguous = has_prev & (start - prev_end <= MISSING_GAP_SLACK_S)
    out = np.maximum(wait - actual, 0.0)
    out = np.where(accepted & contiguous, prev_wait, out)
    out = np.where(accepted & has_prev & ~contiguous, wait, out)
    alone = accepted & ~has_prev
    if alone.any():
        if "on_road_offset_s" not in d.columns:
            raise InputError("a causal wait time for an accepted gap that is the first of its "
                             "crossing needs the column on_road_offset_s")
        road = d["on_road_offset_s"].to_numpy(np.float64)
        out = np.where(alone, np.maximum(wait - road, 0.0), out)
    return pd.Series(out, index=d.index, name="wait_time_s").reindex(df.index)
