"""The SVM's decision-threshold rules and input variants side by side, on chosen participants.

    python tools/svm_rule_study.py ../shared/data/vavi/vavi_gaps_p01-p10.csv \
        --participants p01,p02,p03,p04,p05,p06,p07 --seeds 10 [--causal-wait] \
        [--inputs seven,tta,log_tta,tta_for_distance] [--train-fraction 0.5] \
        [--variants fold_average,bag_crossings,two_weights,bag_two_weights,matlab_default] \
        [--splits crossing]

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
protocol's). ``--variants``: model variants beside the kept SVM, each labelled by its own
decision threshold (:data:`VARIANTS`; one tuning per training part serves all of them). Every
column after ``pooled`` also gives its paired difference to ``pooled`` over the same test parts
(mean ± standard error, sd / sqrt(parts)). Used for docs/gapmodel.md ("Why --split crossing is
the weakest protocol" and the studies after it): choose on some participants, check once on
the others.
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.impute import SimpleImputer
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pedcli.gapmodel.dataset import load_gaps
from pedcli.gapmodel.protocols import Protocol, fit_plan, inner_folds, make_splits
from pedcli.gapmodel.svm import (
    SVM_MAX_ITER,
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


@dataclass
class TunedPart:
    """One training part tuned as ``train`` tunes it, and its test rows.

    ``Z`` (n, d) / ``Z_test`` (k, d): rows after the part's preprocessing; ``X`` / ``X_test``
    the derived input frames before it; ``units`` (n,) the crossing of each training row
    (bagging draws whole crossings; None: rows); ``points`` the scored grid, ``scored`` its
    (mean inner F1, out-of-fold decision values), ``best`` its choice.
    """

    X: pd.DataFrame
    X_test: pd.DataFrame
    Z: np.ndarray
    Z_test: np.ndarray
    y: np.ndarray
    folds: list[tuple[np.ndarray, np.ndarray]]
    units: np.ndarray | None
    points: list[dict[str, Any]]
    scored: list[tuple[float, np.ndarray | None]]
    best: int
    seed: int

    @property
    def oof(self) -> np.ndarray:
        """Out-of-fold decision values (n,) of the chosen grid point."""
        oof = self.scored[self.best][1]
        if oof is None:
            raise SystemExit(f"the chosen grid point failed on seed {self.seed}")
        return oof


BAGS = 15  # SVCs averaged by ``bag_crossings``
# ``two_weights``: the grid before the intermediate weights (accepted class x1 or balanced)
TWO_WEIGHTS = (None, "balanced")


def _fold_average(tp: TunedPart) -> tuple[np.ndarray, float]:
    """Mean decision value of the chosen point's inner-fold SVCs; ``t`` from their
    out-of-fold values (the very values these SVCs gave, so ``t`` is on their scale)."""
    f = [make_svc(tp.points[tp.best]).fit(tp.Z[tr], tp.y[tr]).decision_function(tp.Z_test)
         for tr, _ in tp.folds]
    return np.mean(f, axis=0), threshold_of(tp.y, tp.oof)


def bootstrap_weights(units: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Row weights (n,) of one bootstrap draw of whole ``units`` (n,): as many draws (with
    replacement) as there are units; each row weighs its unit's number of draws."""
    keys, inverse = np.unique(units, return_inverse=True)
    counts = np.bincount(rng.integers(0, keys.size, keys.size), minlength=keys.size)
    return counts[inverse].astype(np.float64)


def _bag_crossings(tp: TunedPart, point: int | None = None) -> tuple[np.ndarray, float]:
    """Mean decision value of :data:`BAGS` SVCs (grid point ``point``, default the kept
    choice), each fitted on a bootstrap draw of whole crossings (a crossing drawn k times
    weighs k); ``t`` maximises F1 of the out-of-bag means (rows in every bag left out of it)."""
    params = tp.points[tp.best if point is None else point]
    rng = np.random.default_rng(tp.seed)
    units = tp.units if tp.units is not None else np.arange(tp.y.size)
    f_test = np.zeros(tp.Z_test.shape[0])
    oob_sum, oob_n = np.zeros(tp.y.size), np.zeros(tp.y.size)
    for _ in range(BAGS):
        weight = bootstrap_weights(units, rng)
        inb = weight > 0
        svc = make_svc(params).fit(tp.Z[inb], tp.y[inb], sample_weight=weight[inb])
        f_test += svc.decision_function(tp.Z_test) / BAGS
        oob_sum[~inb] += svc.decision_function(tp.Z[~inb])
        oob_n[~inb] += 1
    seen = oob_n > 0
    return f_test, best_f1_threshold(tp.y[seen], oob_sum[seen] / oob_n[seen])


def _two_weights_best(tp: TunedPart) -> int:
    """The first best point among those weighting the accepted class 1 or balanced."""
    return select([s if p["class_weight"] in TWO_WEIGHTS else np.nan
                   for p, (s, _) in zip(tp.points, tp.scored, strict=True)])


def _two_weights(tp: TunedPart) -> tuple[np.ndarray, float]:
    """The SVC of the grid without the intermediate class weights (first best), its ``t``."""
    best = _two_weights_best(tp)
    svc = make_svc(tp.points[best]).fit(tp.Z, tp.y)
    return svc.decision_function(tp.Z_test), threshold_of(tp.y, tp.scored[best][1])


def _matlab_default(tp: TunedPart) -> tuple[np.ndarray, float]:
    """``fitcsvm``'s defaults for a cubic kernel on standardised data: z-scores
    (Standardize true), BoxConstraint 1, KernelScale 1 (kernel ``(1 + <z, z'>)^3``), no
    tuning, labelled by the sign of the score (MATLAB's ``predict``)."""
    svc = SVC(kernel="poly", degree=3, gamma=1.0, coef0=1.0, C=1.0, max_iter=SVM_MAX_ITER)
    model = make_pipeline(SimpleImputer(strategy="median"), StandardScaler(), svc)
    return model.fit(tp.X, tp.y).decision_function(tp.X_test), 0.0


# Model variants: a tuned part -> (test decision values (k,), threshold t); label f >= t.
VARIANTS: dict[str, Callable[[TunedPart], tuple[np.ndarray, float]]] = {
    "fold_average": _fold_average,
    "bag_crossings": _bag_crossings,
    "two_weights": _two_weights,
    "bag_two_weights": lambda tp: _bag_crossings(tp, _two_weights_best(tp)),
    "matlab_default": _matlab_default,
}


def tune_part(X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, seed: int,
              train: np.ndarray, test: np.ndarray, names: list[str], inputs: str = "seven",
              crossings: np.ndarray | None = None) -> TunedPart:
    """Tune the SVM on rows ``train`` as ``train`` does (its grid, folds and selection)."""
    derive = INPUTS[inputs]
    Xtr = derive(pd.DataFrame(X[train], columns=names))
    Xte = derive(pd.DataFrame(X[test], columns=names))
    ytr, gtr = y[train], groups[train] if groups is not None else None
    folds = inner_folds(fit_plan(ytr, gtr, tuned=True), Xtr, ytr, gtr, seed)
    if folds is None:
        raise SystemExit(f"training part of seed {seed} is too small to tune")
    front = fit_front(Xtr)
    Z = front.transform(Xtr)
    points = candidates()
    scored = score_points(prepare_folds(Z, ytr, folds), len(ytr), points)
    best = select([s for s, _ in scored])
    return TunedPart(Xtr, Xte, Z, front.transform(Xte), ytr, folds,
                     crossings[train] if crossings is not None else None, points, scored,
                     best, seed)


def part_labels(X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, seed: int,
                train: np.ndarray, test: np.ndarray, names: list[str],
                inputs: str = "seven", variants: tuple[str, ...] = (),
                crossings: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Test-part labels (k,) bool of each rule and each of ``variants`` for one training
    part (rows ``train``); ``crossings`` (n,) the units ``bag_crossings`` draws."""
    tp = tune_part(X, y, groups, seed, train, test, names, inputs, crossings)
    f = make_svc(tp.points[tp.best]).fit(tp.Z, tp.y).decision_function(tp.Z_test)
    labels = {name: f >= rule(tp.y, tp.oof, tp.folds) for name, rule in RULES.items()}
    for name in variants:
        f_v, t_v = VARIANTS[name](tp)
        labels[name] = f_v >= t_v
    return labels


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


def _cell(f1: np.ndarray, kept: np.ndarray | None) -> str:
    """F1 mean ± sd over test parts; with ``kept``, the paired difference ± its se."""
    cell = f"{np.mean(f1):.3f} ± {np.std(f1):.3f}"
    if kept is None:
        return cell
    d = f1 - kept
    return cell + f" ({np.mean(d):+.3f} ± {np.std(d, ddof=1) / np.sqrt(d.size):.3f})"


def _row(split: str, inputs: str, results: list[tuple[np.ndarray, dict[str, np.ndarray]]]) -> str:
    names = list(results[0][1])
    f1 = {n: np.array([f1_of(yt, lab[n]) for yt, lab in results]) for n in names}
    paired = len(results) > 1
    cells = [_cell(v, f1["pooled"] if paired and n != "pooled" else None)
             for n, v in f1.items()]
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
    ap.add_argument("--splits", default="random,participant,crossing")
    ap.add_argument("--variants", default="", help=f"comma-separated, of {', '.join(VARIANTS)}")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    variants = args.inputs.split(",")
    models = tuple(v for v in args.variants.split(",") if v)
    if not set(variants) <= set(INPUTS) or not set(models) <= set(VARIANTS) \
            or not 0.0 < args.train_fraction <= 1.0:
        raise SystemExit(f"--inputs must name {', '.join(INPUTS)}; --variants "
                         f"{', '.join(VARIANTS)}; --train-fraction in (0, 1]")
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
    print("| split | inputs | test parts | " + " | ".join([*RULES, *models]) +
          " | pooled, counts |")
    print("|---|---|---|" + "---|" * (len(RULES) + len(models) + 1))
    for split, groups in by.items():
        if split not in args.splits.split(",") or (split != "random" and groups is None):
            continue
        for inputs in variants:
            results = []
            for seed in range(args.seeds):
                rng = np.random.default_rng(seed)
                for s in make_splits(y, groups, Protocol(split=split, seed=seed)):
                    train = s.train if args.train_fraction >= 1.0 or crossings is None \
                        else keep_crossings(s.train, crossings, args.train_fraction, rng)
                    results.append((y[s.test], part_labels(
                        X, y, groups, s.seed, train, s.test, data.feature_names, inputs,
                        models, crossings)))
            print(_row(split, inputs, results), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
