"""Classification metrics of one evaluation and their mean/sd over evaluations.

The positive class is ``True`` (gap accepted); labels come from each model's own rule
(:data:`pedcli.gapmodel.models.MODEL_RULES`), probabilities are P(accepted). Precision and
recall are 0 when undefined (no predicted or no true accepted gaps); ROC AUC is NaN when the
test part holds a single class. Brier score: mean squared error of P(accepted).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from sklearn.metrics import brier_score_loss, roc_auc_score

METRICS = ("accuracy", "precision", "recall", "f1", "brier", "roc_auc")


def _label_scores(y: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """Accuracy, precision, recall and F1 of boolean ``pred`` against boolean ``y`` (n,).

    The values ``accuracy_score``, ``precision_score``, ``recall_score`` and ``f1_score``
    (``zero_division=0``) return, bit for bit (the same counts, the same float divisions:
    ``tests/gapmodel/test_metrics.py`` compares them), from four counts instead of four
    validated scikit-learn calls (~1 ms each: ~7 % of a ``train`` run went to them).
    """
    tp = int(np.count_nonzero(y & pred))
    n_true, n_pred = int(np.count_nonzero(y)), int(np.count_nonzero(pred))
    return {
        "accuracy": float(np.mean((y == pred).astype(np.float64))),
        "precision": tp / n_pred if n_pred else 0.0,
        "recall": tp / n_true if n_true else 0.0,
        "f1": 2.0 * tp / (1.0 * n_true + n_pred) if n_true + n_pred else 0.0,
    }


def binary_metrics(y_true: np.ndarray, pred: np.ndarray, proba: np.ndarray) -> dict[str, float]:
    """Metrics of labels ``pred`` and P(accepted) ``proba`` (n,) against ``y_true`` (n,).

    Accuracy, precision, recall and F1 from ``pred``; Brier and ROC AUC from ``proba``;
    ``n_test`` added.
    """
    y = np.asarray(y_true, dtype=bool)
    p = np.asarray(proba, dtype=np.float64)
    pred = np.asarray(pred, dtype=bool)
    both = y.any() and not y.all()
    return {
        **_label_scores(y, pred),
        "brier": float(brier_score_loss(y, p, pos_label=True)),
        "roc_auc": float(roc_auc_score(y, p)) if both else math.nan,
        "n_test": int(y.size),
    }


def label_metrics(y_true: np.ndarray, pred: np.ndarray) -> dict[str, float]:
    """:func:`binary_metrics` of labels alone: Brier and ROC AUC NaN (no probabilities)."""
    y = np.asarray(y_true, dtype=bool)
    pred = np.asarray(pred, dtype=bool)
    return {
        **_label_scores(y, pred),
        "brier": math.nan, "roc_auc": math.nan, "n_test": int(y.size),
    }


def aggregate(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    """Mean of each metric over evaluations; with more than one, ``<metric>_sd`` (ddof=1).

    ``n_test`` becomes the mean number of test gaps per evaluation; ``n_evaluations`` is added.
    NaN values (an undefined ROC AUC) are left out of the mean and sd.
    """
    out: dict[str, float] = {}
    for m in METRICS:
        vals = np.array([r[m] for r in rows], dtype=np.float64)
        vals = vals[np.isfinite(vals)]
        out[m] = float(vals.mean()) if vals.size else math.nan
        if len(rows) > 1:
            out[f"{m}_sd"] = float(vals.std(ddof=1)) if vals.size > 1 else math.nan
    n_test = [r["n_test"] for r in rows]
    out["n_test"] = int(n_test[0]) if len(set(n_test)) == 1 else float(np.mean(n_test))
    out["n_evaluations"] = len(rows)
    return out
