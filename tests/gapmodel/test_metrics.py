"""The label metrics computed from counts are scikit-learn's, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.metrics import accuracy_score, f1_score, precision_score, recall_score

from pedcli.gapmodel.metrics import binary_metrics, label_metrics


def _sklearn(y: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    return {"accuracy": float(accuracy_score(y, pred)),
            "precision": float(precision_score(y, pred, zero_division=0)),
            "recall": float(recall_score(y, pred, zero_division=0)),
            "f1": float(f1_score(y, pred, zero_division=0))}


def _cases() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    cases = []
    for n in (1, 2, 3, 7, 19, 188, 189, 500, 1000):
        for share in (0.0, 0.05, 0.2, 0.5, 1.0):
            for _ in range(2):
                y = rng.random(n) < share
                cases.append((y, rng.random(n) < rng.random()))
                cases.append((y, y.copy()))
                cases.append((y, ~y))
    return cases


@pytest.mark.parametrize("k", range(0, 270, 27))
def test_label_metrics_are_sklearns_bit_for_bit(k: int) -> None:
    for y, pred in _cases()[k:k + 27]:
        got = label_metrics(y, pred)
        want = _sklearn(y, pred)
        for name, value in want.items():
            assert got[name].hex() == value.hex(), (name, y.sum(), pred.sum(), y.size)
        assert math.isnan(got["brier"]) and math.isnan(got["roc_auc"])
        assert got["n_test"] == y.size


def test_binary_metrics_label_part_is_sklearns_and_undefined_cases_are_zero() -> None:
    y = np.array([True, False, False, True, False, False, False])
    pred = np.array([True, True, False, False, False, False, False])
    p = np.array([0.9, 0.6, 0.2, 0.4, 0.1, 0.3, 0.05])
    got = binary_metrics(y, pred, p)
    assert {k: got[k] for k in ("accuracy", "precision", "recall", "f1")} == _sklearn(y, pred)
    assert got["precision"] == 0.5 and got["f1"] == 0.5
    none = label_metrics(np.zeros(4, bool), np.zeros(4, bool))  # nothing to find, none found
    assert (none["accuracy"], none["precision"], none["recall"], none["f1"]) == (1, 0, 0, 0)
