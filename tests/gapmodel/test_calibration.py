"""The reliability diagram's table and its note for a test part too small to draw."""

from __future__ import annotations

import numpy as np

from pedcli.gapmodel.calibration import (
    MIN_BIN_COUNT,
    reliability_table,
    render_reliability,
    too_few_note,
)


def test_bins_count_every_gap_once() -> None:
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 1, 200)
    y = rng.uniform(0, 1, 200) < p
    rows = reliability_table(y, p)
    assert sum(r["n"] for r in rows) == 200
    for r in rows:
        if r["n"]:
            assert r["bin_lo"] <= r["mean_predicted"] <= r["bin_hi"]


def test_a_tiny_test_part_is_said_to_be_too_small() -> None:
    # three held-out gaps (the sample logs' 20 %): no bin reaches MIN_BIN_COUNT
    pooled = {"svm": (np.array([True, False, False]), np.array([0.9, 0.1, 0.05]))}
    note = too_few_note(pooled)
    assert note is not None and "3 held-out gaps" in note and str(MIN_BIN_COUNT) in note
    assert render_reliability(pooled, "caption")[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_note_when_a_bin_is_drawn() -> None:
    y = np.array([True, False] * 10)
    p = np.full(20, 0.45)  # 20 gaps in one bin
    assert too_few_note({"svm": (y, p), "logreg": (y[:3], p[:3])}) is None
