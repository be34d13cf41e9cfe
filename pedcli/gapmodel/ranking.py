"""Feature ranking of the SVM (Table IV): drop-column importance, permutation importance beside.

Drop-column: for every evaluation of the protocol and every feature, the SVM is refitted on the
same training part without that feature, with the hyperparameters tuning chose for all
features in that evaluation (re-tuning per feature would multiply the cost by the grid size)
and its decision threshold chosen again by the same inner CV (the rule is part of the model),
and scored on the same test part. Importance = F1(all features) - F1(without the feature),
mean (and sd) over evaluations; the features are ranked by it, most important first.

Permutation: ``sklearn.inspection.permutation_importance`` of the fitted all-feature SVM on each
test part (F1 of its decision rule, ``n_repeats`` shuffles, seeded); the mean decrease of F1
over evaluations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd
from sklearn.inspection import permutation_importance
from sklearn.metrics import f1_score

from pedcli.gapmodel.metrics import aggregate, binary_metrics
from pedcli.gapmodel.protocols import FittedModel, Split, fit_model
from pedcli.report.paper_values import TABLE_III, TABLE_IV

# The paper's Tables III and IV, defined once (pure data) in pedcli.report.paper_values.
PAPER_TABLE_IV: dict[str, dict[str, float]] = TABLE_IV
PAPER_FULL_F1 = TABLE_III["svm"]["f1"]
PERMUTATION_REPEATS = 10


def feature_ranking(
    X: pd.DataFrame, y: np.ndarray, groups: np.ndarray | None, splits: Sequence[Split],
    fitted: Sequence[FittedModel], base_rows: Sequence[dict[str, float]], seed: int,
    on_step: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Drop-column and permutation importance rows, ranked by drop-column F1 loss.

    ``X`` holds the feature columns by name; ``groups`` are the protocol's (inner folds);
    ``fitted[i]`` is the SVM fitted on ``splits[i].train`` with all features and
    ``base_rows[i]`` its metrics on ``splits[i].test``.
    """
    feature_names = list(X.columns)
    n_feat = len(feature_names)
    perm = np.zeros((len(splits), n_feat))
    for i, (split, fm) in enumerate(zip(splits, fitted, strict=True)):
        res = permutation_importance(
            fm.estimator, X.iloc[split.test], y[split.test], scoring=_rule_f1(fm),
            n_repeats=PERMUTATION_REPEATS, random_state=seed + i)
        perm[i] = res.importances_mean
    rows: list[dict[str, Any]] = []
    for j, name in enumerate(feature_names):
        per_split = []
        for split, fm in zip(splits, fitted, strict=True):
            if on_step is not None:
                on_step(f"drop {name}")
            Xtr, Xte = X.iloc[split.train].drop(columns=name), X.iloc[split.test].drop(columns=name)
            g = groups[split.train] if groups is not None else None
            est = fit_model("svm", Xtr, y[split.train], g, seed=split.seed, params=fm.params)
            per_split.append(binary_metrics(y[split.test], est.predict(Xte), est.proba(Xte)))
        agg = aggregate(per_split)
        drops = np.array([b["f1"] - r["f1"] for b, r in zip(base_rows, per_split, strict=True)])
        paper = PAPER_TABLE_IV.get(name, {})
        row: dict[str, Any] = {
            "feature": name,
            "accuracy": agg["accuracy"], "precision": agg["precision"],
            "recall": agg["recall"], "f1": agg["f1"],
            "f1_drop": float(drops.mean()),
            "f1_drop_sd": float(drops.std(ddof=1)) if drops.size > 1 else math.nan,
            "perm_f1_drop": float(perm[:, j].mean()),
            "perm_f1_drop_sd": float(perm[:, j].std(ddof=1)) if len(splits) > 1 else math.nan,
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


def _rule_f1(fm: FittedModel) -> Callable[[Any, pd.DataFrame, np.ndarray], float]:
    """A scorer (estimator, X, y) -> F1 of ``fm``'s own decision rule."""
    def score(_est: Any, Xp: pd.DataFrame, yp: np.ndarray) -> float:
        return float(f1_score(yp, fm.predict(Xp), zero_division=0))
    return score
