"""Walking speeds on scripted crossings with known speeds, and the paired test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pedcli.compare.speeds import paired_speed_test, per_participant_speeds, walking_speeds
from tests.compare.scripted import scripted_crossings


def test_known_speeds_within_005():
    # participants k = 0..5 walk at 1.40 + 0.02k on the sidewalk, 1.60 + 0.02k crossing,
    # with 0.05 m/s of noise per crossing: the means are 1.45 and 1.65
    df = scripted_crossings(n_participants=6, per_participant=20, sidewalk_mps=1.40,
                            crossing_mps=1.60, noise_mps=0.05, seed=11)
    ws = walking_speeds(df)
    assert ws["sidewalk"] == pytest.approx(1.45, abs=0.05)
    assert ws["crossing"] == pytest.approx(1.65, abs=0.05)
    assert ws["n_crossings"] == 120 and ws["n_participants"] == 6
    assert ws["n_sidewalk_values"] == 240 and ws["n_crossing_values"] == 120
    # sd of a uniform spread over 6 participants (0.02 steps) plus the noise
    spread = np.std(0.02 * np.arange(6))
    assert ws["crossing_sd"] == pytest.approx(math.hypot(spread, 0.05), abs=0.01)


def test_per_participant_means_and_missing_values_counted():
    df = scripted_crossings(n_participants=3, per_participant=4, sidewalk_mps=1.4,
                            crossing_mps=1.7, speed_step_mps=0.1)
    df.loc[0, "sidewalk_speed_before_mps"] = np.nan
    df.loc[0, "sidewalk_speed_after_mps"] = np.nan
    df.loc[1, "crossing_speed_mps"] = np.nan
    parts = per_participant_speeds(df)
    assert list(parts["participant_id"]) == ["p00", "p01", "p02"]
    np.testing.assert_allclose(parts["sidewalk_mps"], [1.4, 1.5, 1.6])
    np.testing.assert_allclose(parts["crossing_mps"], [1.7, 1.8, 1.9])
    assert list(parts["n_sidewalk_values"]) == [6, 8, 8]
    assert list(parts["n_crossing_values"]) == [3, 4, 4]
    ws = walking_speeds(df)
    assert ws["n_crossings_without_sidewalk_speed"] == 1
    assert ws["n_crossings_without_crossing_speed"] == 1


def test_paired_test_detects_faster_crossing():
    df = scripted_crossings(n_participants=8, per_participant=5, noise_mps=0.05, seed=2)
    res = paired_speed_test(per_participant_speeds(df))
    assert res["n_participants"] == 8
    assert res["mean_difference_mps"] == pytest.approx(0.20, abs=0.05)
    assert res["ttest_rel"]["pvalue"] < 0.001 and res["ttest_rel"]["df"] == 7
    assert res["wilcoxon"]["pvalue"] < 0.01


def test_paired_test_does_not_find_an_effect_that_is_not_there():
    df = scripted_crossings(n_participants=8, per_participant=5, sidewalk_mps=1.6,
                            crossing_mps=1.5, noise_mps=0.05, seed=2)
    res = paired_speed_test(per_participant_speeds(df))
    assert res["ttest_rel"]["pvalue"] > 0.5  # crossing is slower: one-sided p near 1


def test_paired_test_needs_two_participants():
    df = scripted_crossings(n_participants=1, per_participant=5)
    res = paired_speed_test(per_participant_speeds(df))
    assert math.isnan(res["ttest_rel"]["pvalue"]) and "at least 2" in res["note"]
