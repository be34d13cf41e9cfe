"""The SVM's decision-threshold rules and input variants side by side, on chosen participants.

    python tools/svm_rule_study.py ../shared/data/vavi/vavi_gaps_p01-p10.csv \
        --participants p01,p02,p03,p04,p05,p06,p07 --seeds 10 [--causal-wait] \
        [--inputs seven,tta,log_tta,tta_for_distance] [--train-fraction 0.5]

For every split of pedcli's protocols (random 80/20, participant and crossing 5-fold; seeds 0
to N-1) the SVM is tuned on the training part exactly as ``pedcli train`` tunes it (pedcli's
own preprocessing, grid, inner folds and selection), then labelled on the test part with the
decision threshold of each rule below. Labels come from the SVC fitted on the whole training
part, the one ``train``'s calibrated pipeline holds (``ensemble=False``), so the ``pooled``
column with ``--inputs seven`` and no ``--train-fraction`` is ``train``'s SVM F1. Prints F1
mean and sd over the test parts per rule, input variant and split, and the F1 of the kept rule
from the counts pooled over the test parts (Forman & Scholz 2010) beside it.

``--inputs``: the SVM's columns, derived from the seven Table II features of each row
(:data:`INPUTS`; only the seven are read). ``--train-fraction F``: each training part keeps a
seeded random share F of its crossings, whole (a learning curve; the test parts are the
protocol's). Used for docs/gapmodel.md ("Why --split crossing is the weakest protocol"):
choose on some participants, check once on the others.
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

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
MIN_AV_SPEED_MPS = 0.1  # time to arrival of a (near) standing vehicle: distance / 0.1 m/s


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


def time_to_arrival(X: pd.DataFrame) -> pd.Series:
    """The AV's time to arrival (s): ``av_distance_m / max(av_speed_mps, 0.1)`` per row."""
    return X["av_distance_m"] / X["av_speed_mps"].clip(lower=MIN_AV_SPEED_MPS)


# The SVM's columns from the seven Table II features of a row (n, 7) -> (n, k).
INPUTS: dict[str, Callable[[pd.DataFrame], pd.DataFrame]] = {
    "seven": lambda X: X,
    "tta": lambda X: X.assign(tta_s=time_to_arrival(X)),
    "log_tta": lambda X: X.assign(log_tta=np.log(time_to_arrival(X))),
    "tta_for_distance": lambda X: X.drop(columns=["av_distance_m"]).assign(
        tta_s=time_to_arrival(X)),
}


def part_labels(X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, seed: int,
                train: np.ndarray, test: np.ndarray, names: list[str],
                inputs: str = "seven") -> dict[str, np.ndarray]:
    """Test-part labels (k,) bool of each rule for one training part (rows ``train``)."""
    derive = INPUTS[inputs]
    Xtr = pd.DataFrame(X[train], columns=names)
    ytr, gtr = y[train], groups[train] if groups is not None else None
    folds = inner_folds(fit_plan(ytr, gtr, tuned=True), Xtr, ytr, gtr, seed)
    if folds is None:
        raise SystemExit(f"training part of seed {seed} is too small to tune")
    front = fit_front(derive(Xtr))
    Z = front.transform(derive(Xtr))
    points = candidates()
    scored = score_points(prepare_folds(Z, ytr, folds), len(ytr), points)
    best = select([s for s, _ in scored])
    oof = scored[best][1]
    if oof is None:
        raise SystemExit(f"the chosen grid point failed on seed {seed}")
    f = make_svc(points[best]).fit(Z, ytr).decision_function(
        front.transform(derive(pd.DataFrame(X[test], columns=names))))
    return {name: f >= rule(ytr, oof, folds) for name, rule in RULES.items()}


def part_f1(X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, seed: int,
            train: np.ndarray, test: np.ndarray, names: list[str],
            inputs: str = "seven") -> dict[str, float]:
    """Test F1 of each rule for one training part (rows ``train``) and its test part."""
    labels = part_labels(X, y, groups, seed, train, test, names, inputs)
    return {name: f1_of(y[test], pred) for name, pred in labels.items()}


def keep_crossings(train: np.ndarray, crossings: np.ndarray, fraction: float,
                   rng: np.random.Generator) -> np.ndarray:
    """The rows of ``train`` whose crossing is in a random share ``fraction`` of its crossings."""
    keys = np.unique(crossings[train])
    chosen = rng.choice(keys, max(1, round(fraction * keys.size)), replace=False)
    return train[np.isin(crossings[train], chosen)]


def _row(split: str, inputs: str, results: list[tuple[np.ndarray, dict[str, np.ndarray]]]) -> str:
    f1 = {n: [f1_of(yt, lab[n]) for yt, lab in results] for n in RULES}
    cells = [f"{np.mean(v):.3f} ± {np.std(v):.3f}" for v in f1.values()]
    tp = sum(int(np.count_nonzero(yt & lab["pooled"])) for yt, lab in results)
    denom = sum(int(np.count_nonzero(yt)) + int(np.count_nonzero(lab["pooled"]))
                for yt, lab in results)
    pooled_counts = 2.0 * tp / denom if denom else 0.0
    return f"| {split} | {inputs} | {len(results)} | " + " | ".join(cells) + \
        f" | {pooled_counts:.3f} |"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gaps", type=Path)
    ap.add_argument("--participants", default="", help="comma-separated ids (default: all)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--causal-wait", action="store_true")
    ap.add_argument("--inputs", default="seven", help=f"comma-separated, of {', '.join(INPUTS)}")
    ap.add_argument("--train-fraction", type=float, default=1.0)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    variants = args.inputs.split(",")
    if not set(variants) <= set(INPUTS) or not 0.0 < args.train_fraction <= 1.0:
        raise SystemExit(f"--inputs must name {', '.join(INPUTS)}; --train-fraction in (0, 1]")
    data = load_gaps(args.gaps, causal_wait=args.causal_wait)
    keep = np.ones(data.n_rows, dtype=bool)
    if args.participants:
        keep = np.isin(data.groups, args.participants.split(","))
    X, y = data.X[keep], data.y[keep]
    crossings = data.crossings[keep] if data.crossings is not None else None
    if args.train_fraction < 1.0 and crossings is None:
        raise SystemExit("--train-fraction needs a crossing_id column")
    by = {"random": None, "participant": data.groups[keep], "crossing": crossings}
    print(f"{int(keep.sum())} gaps, {int(y.sum())} accepted; wait: {data.wait_column}; "
          f"training parts keep {args.train_fraction:.0%} of their crossings")
    print("| split | inputs | test parts | " + " | ".join(RULES) + " | pooled, counts |")
    print("|---|---|---|" + "---|" * (len(RULES) + 1))
    for split, groups in by.items():
        if split != "random" and groups is None:
            continue
        for inputs in variants:
            results = []
            for seed in range(args.seeds):
                rng = np.random.default_rng(seed)
                for s in make_splits(y, groups, Protocol(split=split, seed=seed)):
                    train = s.train if args.train_fraction >= 1.0 or crossings is None \
                        else keep_crossings(s.train, crossings, args.train_fraction, rng)
                    results.append((y[s.test], part_labels(X, y, groups, s.seed, train, s.test,
                                                           data.feature_names, inputs)))
            print(_row(split, inputs, results), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
