"""Causal wait from the released table's cumulative wait: hand-built crossings, and the
relation it rests on checked on every row of the shared VR table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.errors import InputError
from pedcli.features.wait import MISSING_GAP_SLACK_S, causal_wait_time


def _crossing(rows: list[tuple[float, float, float, bool]], crossing: int = 1) -> pd.DataFrame:
    """(gap_start_s, actual_gap_s, released wait_time_s, accepted) rows of one crossing."""
    return pd.DataFrame({
        "session_id": "p01-s1", "participant_id": "p01", "crossing_id": crossing,
        "gap_start_s": [r[0] for r in rows], "actual_gap_s": [r[1] for r in rows],
        "wait_time_s": [r[2] for r in rows], "accepted": [r[3] for r in rows],
        "on_road_offset_s": 1.0})


def test_hand_built_crossing_gives_the_wait_at_each_gap_start() -> None:
    # approach gap 10.0-13.0 (no wait); the wait starts at 14.0, inside the gap 13.1-16.0
    # (released: 16.0 - 14.0 = 2.0); the next gap 16.1-19.0 adds its 2.9 s (released 4.9);
    # the crossing starts at 20.0 in the gap opening at 19.1 (released 4.9 + 0.9 = 5.8)
    df = _crossing([(10.0, 3.0, 0.0, False), (13.1, 2.9, 2.0, False),
                    (16.1, 2.9, 4.9, False), (19.1, 4.0, 5.8, True)])
    got = causal_wait_time(df)
    assert np.allclose(got, [0.0, 0.0, 2.0, 4.9])
    assert (got <= df["wait_time_s"]).all()


def test_accepted_gap_after_a_missing_gap_keeps_its_released_wait() -> None:
    # the gap 16.1-19.0 (crossing started at 18.0 in it) is not in the table: the accepted
    # gap opening at 19.1 carries the wait at the crossing start, 4.9 - 2.9 + 1.9 = 3.9
    df = _crossing([(10.0, 3.0, 0.0, False), (13.1, 2.9, 2.0, False),
                    (19.1, 4.0, 3.9, True)])
    assert MISSING_GAP_SLACK_S < 19.1 - (13.1 + 2.9)
    assert np.allclose(causal_wait_time(df), [0.0, 0.0, 3.9])


def test_rows_in_any_order_and_several_crossings() -> None:
    a = _crossing([(10.0, 3.0, 0.0, False), (13.1, 2.9, 2.0, False),
                   (16.1, 4.0, 2.5, True)], crossing=1)
    b = _crossing([(40.0, 3.0, 1.0, False), (43.1, 4.0, 1.5, True)], crossing=2)
    df = pd.concat([a, b], ignore_index=True).iloc[[4, 0, 3, 2, 1]]
    got = causal_wait_time(df)
    assert got.index.tolist() == [4, 0, 3, 2, 1]
    assert np.allclose(got, [1.0, 0.0, 0.0, 2.0, 0.0])


def test_accepted_first_gap_uses_the_lower_bound_and_needs_on_road_offset() -> None:
    df = _crossing([(10.0, 5.0, 2.5, True)])
    assert np.allclose(causal_wait_time(df), [1.5])  # 2.5 - on_road_offset_s 1.0
    with pytest.raises(InputError, match="on_road_offset_s"):
        causal_wait_time(df.drop(columns=["on_road_offset_s"]))


def test_missing_columns_are_named() -> None:
    df = _crossing([(10.0, 3.0, 0.0, False)]).drop(columns=["actual_gap_s"])
    with pytest.raises(InputError, match="actual_gap_s"):
        causal_wait_time(df)


def test_released_table_accumulates_each_gap_to_its_end(shared_data: Path) -> None:
    """The rule's premise on every row of vavi p01-p10: after the wait-start gap each
    rejected gap adds exactly its own duration; gaps are contiguous (0.1 s apart) unless
    a row was left out before the accepted gap; so the causal wait of a rejected gap is the
    previous gap's released wait, and every causal wait is at most the released one."""
    d = pd.read_csv(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    key = ["participant_id", "session_id", "crossing_id"]
    d = d.sort_values([*key, "gap_start_s"]).reset_index(drop=True)
    g = d.groupby(key)
    prev_wait = g["wait_time_s"].shift()
    slack = (d["gap_start_s"] - g["gap_start_s"].shift() - g["actual_gap_s"].shift()).round(6)
    assert set(slack[slack <= MISSING_GAP_SLACK_S].round(2)) == {0.1}
    assert (d.loc[slack > MISSING_GAP_SLACK_S, "accepted"]).all()  # only before accepted gaps
    first = prev_wait.isna()
    assert (d.loc[first, "wait_time_s"] == 0).all() and not d.loc[first, "accepted"].any()
    rej = ~d["accepted"] & ~first
    inc = (d["wait_time_s"] - prev_wait)[rej]
    later = prev_wait[rej] > 0
    assert np.allclose(inc[later], d.loc[rej, "actual_gap_s"][later], atol=1e-6)
    # the wait-start gaps: the wait began inside (one began exactly at the gap start)
    assert (inc[~later] <= d.loc[rej, "actual_gap_s"][~later] + 1e-6).all()
    causal = causal_wait_time(d)
    assert np.allclose(causal[rej], prev_wait[rej], atol=1e-6)
    assert (causal <= d["wait_time_s"] + 1e-9).all() and (causal >= 0).all()
    assert (causal < d["wait_time_s"] - 1e-9).sum() > 0.5 * (d["wait_time_s"] > 0).sum()
