"""Feature ranking of the SVM (Table IV): drop-column importance, permutation importance beside.

Drop-column: for every evaluation of the protocol and every feature, the SVM is refitted on the
same training part without that feature, with the hyperparameters tuning chose for all
features in that evaluation (re-tuning per feature would multiply the cost by the grid size)
and its decision threshold chosen again from the out-of-fold values of the same inner folds
(the rule is part of the model), and scored on the same test part. Importance = F1(all
features) - F1(without the feature), mean (and sd) over evaluations; the features are ranked
by it, most important first.

Permutation: ``sklearn.inspection.permutation_importance`` of the fitted all-feature SVM on each
test part (F1 of its decision rule, ``n_repeats`` shuffles, seeded with the evaluation's seed);
the mean decrease of F1 over evaluations.

The refits and shuffles run as tasks (:mod:`pedcli.gapmodel.tasks`); this module ranks them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pedcli.gapmodel.metrics import aggregate
from pedcli.report.paper_values import TABLE_III, TABLE_IV

# The paper's Tables III and IV, defined once (pure data) in pedcli.report.paper_values.
PAPER_TABLE_IV: dict[str, dict[str, float]] = TABLE_IV
PAPER_FULL_F1 = TABLE_III["svm"]["f1"]


def feature_ranking(
    feature_names: Sequence[str], base_rows: Sequence[dict[str, float]],
    drops: dict[str, list[dict[str, float]]], perm: np.ndarray,
) -> list[dict[str, Any]]:
    """Drop-column and permutation importance rows, ranked by drop-column F1 loss.

    ``base_rows[i]``: the all-feature SVM's metrics on evaluation i; ``drops[f][i]``: the
    metrics without feature f; ``perm`` (evaluations, features): permutation F1 drops.
    """
    rows: list[dict[str, Any]] = []
    for j, name in enumerate(feature_names):
        per_split = drops[name]
        agg = aggregate(per_split)
        loss = np.array([b["f1"] - r["f1"] for b, r in zip(base_rows, per_split, strict=True)])
        paper = PAPER_TABLE_IV.get(name, {})
        row: dict[str, Any] = {
            "feature": name,
            "accuracy": agg["accuracy"], "precision": agg["precision"],
            "recall": agg["recall"], "f1": agg["f1"],
            "f1_drop": float(loss.mean()),
            "f1_drop_sd": float(loss.std(ddof=1)) if loss.size > 1 else math.nan,
            "perm_f1_drop": float(perm[:, j].mean()),
            "perm_f1_drop_sd": float(perm[:, j].std(ddof=1)) if len(perm) > 1 else math.nan,
            "paper_f1_without": paper.get("f1", math.nan),
        }
        rows.append(row)
    rows.sort(key=lambda r: (-r["f1_drop"], r["feature"]))
    perm_order = sorted(rows, key=lambda r: (-r["perm_f1_drop"], r["feature"]))
    perm_rank = {r["feature"]: i + 1 for i, r in enumerate(perm_order)}
    paper_order = sorted(PAPER_TABLE_IV, key=lambda f: PAPER_TABLE_IV[f]["f1"])
    for i, r in enumerate(rows):
        r["rank"] = i + 1
        r["perm_rank"] = perm_rank[r["feature"]]
        r["paper_rank"] = paper_order.index(r["feature"]) + 1 if r["feature"] in paper_order \
            else None
    return rows
