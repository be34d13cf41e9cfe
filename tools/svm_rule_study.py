"""The SVM's decision-threshold rules side by side, on chosen participants of a gaps table.

    python tools/svm_rule_study.py ../shared/data/vavi/vavi_gaps_p01-p10.csv \
        --participants p01,p02,p03,p04,p05,p06,p07 --seeds 10 [--causal-wait]

For every split of pedcli's protocols (random 80/20, participant and crossing 5-fold; seeds 0
to N-1) the SVM is tuned on the training part exactly as ``pedcli train`` tunes it (pedcli's
own preprocessing, grid, inner folds and selection), then labelled on the test part with the
decision threshold of each rule below. Labels come from the SVC fitted on the whole training
part, the one ``train``'s calibrated pipeline holds (``ensemble=False``), so the ``pooled``
column is ``train``'s SVM F1. Prints F1 mean and sd over the test parts, per rule and split.
Used for docs/gapmodel.md ("Why --split crossing is the weakest protocol"): choose on some
participants, check once on the others.
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pedcli.gapmodel.dataset import load_gaps
from pedcli.gapmodel.protocols import Protocol, fit_plan, inner_folds, make_splits
from pedcli.gapmodel.svm import (
    best_f1_threshold,
    candidates,
    f1_of,
    fit_front,
    make_svc,
    prepare_folds,
    score_points,
    select,
    threshold_of,
)

Rule = Callable[[np.ndarray, np.ndarray, list[tuple[np.ndarray, np.ndarray]]], float]


def _per_fold(y: np.ndarray, oof: np.ndarray, folds: list[tuple[np.ndarray, np.ndarray]],
              reduce: Callable[[list[float]], float]) -> float:
    return reduce([best_f1_threshold(y[te], oof[te]) for _, te in folds])


RULES: dict[str, Rule] = {
    "pooled": lambda y, oof, folds: threshold_of(y, oof),
    "zero": lambda y, oof, folds: 0.0,
    "fold_mean": lambda y, oof, folds: _per_fold(y, oof, folds, lambda t: float(np.mean(t))),
    "fold_median": lambda y, oof, folds: _per_fold(y, oof, folds,
                                                   lambda t: float(np.median(t))),
    "half_pooled": lambda y, oof, folds: 0.5 * threshold_of(y, oof),
}


def part_f1(X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, seed: int,
            train: np.ndarray, test: np.ndarray, names: list[str]) -> dict[str, float]:
    """Test F1 of each rule for one training part (rows ``train``) and its test part."""
    import pandas as pd

    Xtr = pd.DataFrame(X[train], columns=names)
    ytr, gtr = y[train], groups[train] if groups is not None else None
    folds = inner_folds(fit_plan(ytr, gtr, tuned=True), Xtr, ytr, gtr, seed)
    if folds is None:
        raise SystemExit(f"training part of seed {seed} is too small to tune")
    front = fit_front(Xtr)
    Z = front.transform(Xtr)
    points = candidates()
    scored = score_points(prepare_folds(Z, ytr, folds), len(ytr), points)
    best = select([s for s, _ in scored])
    oof = scored[best][1]
    if oof is None:
        raise SystemExit(f"the chosen grid point failed on seed {seed}")
    f = make_svc(points[best]).fit(Z, ytr).decision_function(
        front.transform(pd.DataFrame(X[test], columns=names)))
    return {name: f1_of(y[test], f >= rule(ytr, oof, folds)) for name, rule in RULES.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gaps", type=Path)
    ap.add_argument("--participants", default="", help="comma-separated ids (default: all)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--causal-wait", action="store_true")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    data = load_gaps(args.gaps, causal_wait=args.causal_wait)
    keep = np.ones(data.n_rows, dtype=bool)
    if args.participants:
        keep = np.isin(data.groups, args.participants.split(","))
    X, y = data.X[keep], data.y[keep]
    by = {"random": None, "participant": data.groups[keep],
          "crossing": data.crossings[keep] if data.crossings is not None else None}
    print(f"{int(keep.sum())} gaps, {int(y.sum())} accepted; wait: {data.wait_column}")
    print("| split | test parts | " + " | ".join(RULES) + " |")
    print("|---|---|" + "---|" * len(RULES))
    for split, groups in by.items():
        if split != "random" and groups is None:
            continue
        rows = [part_f1(X, y, groups, s.seed, s.train, s.test, data.feature_names)
                for seed in range(args.seeds)
                for s in make_splits(y, groups, Protocol(split=split, seed=seed))]
        cells = [f"{np.mean([r[n] for r in rows]):.3f} ± {np.std([r[n] for r in rows]):.3f}"
                 for n in RULES]
        print(f"| {split} | {len(rows)} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
