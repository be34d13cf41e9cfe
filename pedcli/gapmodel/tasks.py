"""``train``'s work as independent tasks on the stage's executor (``--workers``, ``--dask``).

Every training part (one per evaluation of the protocol, plus all gaps for the saved model) is
tuned once: its SVM grid points are scored in chunks (:class:`TuneTask`, one
``cross_val_predict`` per point over the part's inner folds); the first point of best mean F1
gives the SVM's parameters and, from its out-of-fold decision values, the threshold (the steps
of :func:`pedcli.gapmodel.svm.fit_svm`). Then every model is fitted on every part and scored on
its test part (:class:`FitTask`, with the SVM's permutation importance when ranking), and the
ranking's drop-column refits (:class:`DropTask`) reuse the part's tuned parameters. Tasks carry
their data and seeds, so the results do not depend on the engine: ``--workers N`` and
``--dask`` give the outputs of ``--workers 1``.
"""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from sklearn.inspection import permutation_importance
from sklearn.metrics import f1_score

from pedcli.gapmodel.metrics import binary_metrics
from pedcli.gapmodel.models import make_model
from pedcli.gapmodel.protocols import FitPlan, FittedModel, fit_plan, inner_folds
from pedcli.gapmodel.svm import (
    SVC_DEFAULT_PARAMS,
    SVMFit,
    candidates,
    fit_calibrated,
    fit_front,
    prepare_folds,
    score_candidate,
    select,
    threshold_of,
)
from pedcli.parallel import TaskPool

TASKS_PER_PART = 1  # tuning tasks per training part (one Yeo-Johnson fit each)
PERMUTATION_REPEATS = 10


@dataclass(frozen=True)
class Part:
    """One training part (rows, labels, inner folds, seed) and its test part, as arrays."""

    X: np.ndarray  # (n, d) float, columns ``names``
    names: tuple[str, ...]
    y: np.ndarray  # (n,) bool
    folds: tuple[tuple[np.ndarray, np.ndarray], ...] | None
    seed: int
    calibration_folds: int
    X_test: np.ndarray | None = None
    y_test: np.ndarray | None = None

    def frame(self, test: bool = False, drop: str | None = None) -> pd.DataFrame:
        df = pd.DataFrame(self.X_test if test else self.X, columns=list(self.names))
        return df.drop(columns=drop) if drop else df


@dataclass(frozen=True)
class TuneTask:
    part: Part
    points: tuple[dict[str, Any], ...]


@dataclass(frozen=True)
class FitTask:
    part: Part
    name: str
    params: dict[str, Any] = field(default_factory=dict)
    threshold: float = 0.0
    permutation: bool = False
    front: Any = None  # the SVM's preprocessing fitted on the part by its tuning, if tuned


@dataclass(frozen=True)
class DropTask:
    part: Part
    feature: str
    params: dict[str, Any]


@dataclass
class FitResult:
    """A fitted model, its metrics, P(accepted) on the test part and permutation F1 drops."""

    estimator: Any
    svm: SVMFit | None
    metrics: dict[str, float] | None
    proba: np.ndarray | None
    permutation: np.ndarray | None = None


Caught = list[tuple[str, str]]  # (warning category, message) raised inside a task


def captured(job: tuple[Callable[[Any], Any], Any]) -> tuple[Any, Caught]:
    """Run ``func(item)`` of ``job = (func, item)``, returning its warnings with its result
    (worker processes would otherwise print them, and the stage counts them). The result is
    pedcli's own, made in this run: unpickling it is safe."""
    func, item = job
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = func(item)
    # the result as a worker returns it (pickled): objects are then shared alike in-process
    # and from workers, and the saved model's bytes cannot depend on the engine
    return pickle.loads(pickle.dumps(out)), [(w.category.__name__, str(w.message))
                                             for w in caught]


def run_tune(task: TuneTask) -> tuple[list[tuple[float, np.ndarray | None]], Any]:
    """(mean inner F1, out-of-fold decision values) of each grid point of the task, and the
    part's fitted preprocessing (:func:`pedcli.gapmodel.svm.fit_front`)."""
    part = task.part
    X = part.frame()
    front = fit_front(X)
    folds = prepare_folds(front.transform(X), part.y, part.folds or ())
    return [score_candidate(folds, len(part.y), p) for p in task.points], front


def run_fit(task: FitTask) -> FitResult:
    """Fit ``task.name`` on the part, score it on the test part (SVM: calibrated, the rule)."""
    part = task.part
    X = part.frame()
    svm: SVMFit | None = None
    if task.name == "svm":
        svm = SVMFit(fit_calibrated(X, part.y, task.params, part.calibration_folds, part.seed,
                                    task.front), dict(task.params), task.threshold)
        est: Any = svm.pipeline
    else:
        est = make_model(task.name, seed=part.seed, feature_names=list(part.names)).fit(X, part.y)
    fm = FittedModel(task.name, est, dict(task.params), FitPlan(0, 0, False), svm=svm)
    if part.X_test is None or part.y_test is None:
        return FitResult(est, svm, None, None)
    Xte = part.frame(test=True)
    p = fm.proba(Xte)
    perm = None
    if task.permutation:
        res = permutation_importance(est, Xte, part.y_test, scoring=_rule_f1(fm),
                                     n_repeats=PERMUTATION_REPEATS, random_state=part.seed)
        perm = np.asarray(res.importances_mean, dtype=np.float64)
    return FitResult(est, svm, binary_metrics(part.y_test, fm.predict(Xte), p), p, perm)


def run_drop(task: DropTask) -> dict[str, float]:
    """Metrics of the SVM refitted without ``task.feature`` (tuned parameters, new threshold)."""
    part = task.part
    X = part.frame(drop=task.feature)
    front = fit_front(X)
    threshold = 0.0
    if part.folds is not None:
        folds = prepare_folds(front.transform(X), part.y, part.folds)
        threshold = threshold_of(part.y, score_candidate(folds, len(part.y), task.params)[1])
    svm = SVMFit(fit_calibrated(X, part.y, task.params, part.calibration_folds, part.seed,
                                front), dict(task.params), threshold)
    Xte = part.frame(test=True, drop=task.feature)
    if part.y_test is None:
        raise ValueError("drop-column refits are made on evaluation parts only")
    proba = FittedModel("svm", svm.pipeline, svm.params, FitPlan(0, 0, False), svm).proba(Xte)
    return binary_metrics(part.y_test, svm.predict(Xte), proba)


def _rule_f1(fm: FittedModel) -> Callable[[Any, pd.DataFrame, np.ndarray], float]:
    """A scorer (estimator, X, y) -> F1 of ``fm``'s own decision rule."""
    def score(_est: Any, Xp: pd.DataFrame, yp: np.ndarray) -> float:
        return float(f1_score(yp, fm.predict(Xp), zero_division=0))
    return score


@dataclass
class Tuned:
    """What tuning chose for one part, and the notes it made."""

    plan: FitPlan
    params: dict[str, Any]
    threshold: float
    notes: list[str]
    front: Any = None  # the SVM's preprocessing fitted on the part (None: not tuned)


def make_part(X: pd.DataFrame, y: np.ndarray, groups: np.ndarray | None, seed: int,
              train: np.ndarray, test: np.ndarray | None) -> tuple[Part, FitPlan]:
    """The :class:`Part` of rows ``train`` (test rows ``test``) and its fit plan."""
    Xtr, ytr = X.iloc[train], y[train]
    gtr = groups[train] if groups is not None else None
    plan = fit_plan(ytr, gtr, tuned=True)
    folds = inner_folds(plan, Xtr, ytr, gtr, seed)
    part = Part(Xtr.to_numpy(np.float64), tuple(X.columns), ytr,
                tuple(folds) if folds is not None else None, seed, plan.calibration_folds,
                X.iloc[test].to_numpy(np.float64) if test is not None else None,
                y[test] if test is not None else None)
    return part, plan


def tune_parts(pool: TaskPool, parts: Sequence[tuple[Part, FitPlan]],
               grid: dict[str, list[Any]] | None, caught: Caught,
               on_done: Callable[[str], None] | None = None) -> list[Tuned]:
    """Score every grid point of every part (:data:`TASKS_PER_PART` tasks each); choose.

    A task takes every ``TASKS_PER_PART``-th point (the grid's costly high-C points are
    spread over the tasks, so tasks cost about the same and two workers finish together);
    the scores are put back in grid order before choosing. Warnings of the tasks are appended
    to ``caught``.
    """
    points = candidates(grid)
    n_tasks = min(TASKS_PER_PART, len(points))
    chunks = [tuple(points[j::n_tasks]) for j in range(n_tasks)]
    order = sorted(range(len(parts)), key=lambda k: -len(parts[k][0].y))  # biggest first
    futures: dict[int, list[Any]] = {}
    for k in order:
        part, plan = parts[k]
        if part.folds is not None:
            futures[k] = [pool.submit(captured, (run_tune, TuneTask(part, c))) for c in chunks]
    out = []
    for k, (part, plan) in enumerate(parts):
        notes = list(plan.notes)
        if k not in futures:
            out.append(Tuned(plan, dict(SVC_DEFAULT_PARAMS), 0.0, notes))
            continue
        results: list[Any] = [None] * len(points)
        front = None
        for j, f in enumerate(futures[k]):
            (res, front), warned = f.result()  # every task fits the same preprocessing
            results[j::n_tasks] = res
            caught.extend(warned)
        if on_done is not None:
            on_done(f"tuned part {k + 1}")
        try:
            best = select([r[0] for r in results])
        except ValueError as exc:  # every inner fit failed (e.g. a class missing in a fold)
            notes.append(f"inner tuning failed ({exc}); default SVM settings, threshold 0")
            out.append(Tuned(plan, dict(SVC_DEFAULT_PARAMS), 0.0, notes))
            continue
        out.append(Tuned(plan, points[best], threshold_of(part.y, results[best][1]), notes,
                         front))
    return out


@dataclass
class Evaluation:
    """Everything ``train`` computed: per model and evaluation, and the final SVM."""

    metrics: dict[str, list[dict[str, float]]]
    pooled: dict[str, tuple[list[np.ndarray], list[np.ndarray]]]
    svm_fits: list[FittedModel]
    final: FittedModel
    permutation: np.ndarray | None  # (evaluations, features) mean F1 drops
    drops: dict[str, list[dict[str, float]]]  # feature -> metrics per evaluation
    notes: list[str]
    caught: Caught


def evaluate(pool: TaskPool, X: pd.DataFrame, y: np.ndarray, groups: np.ndarray | None,
             splits: Sequence[Any], names: Sequence[str], grid: dict[str, list[Any]] | None,
             seed: int, rank: bool, step: Callable[[str], None]) -> Evaluation:
    """Run the protocol's tasks on ``pool``: tune every part once, fit, score, rank.

    ``splits`` (:class:`pedcli.gapmodel.protocols.Split`) give the evaluations; the final SVM
    is tuned and fitted on every row with ``seed``; ``step(description)`` reports progress.
    (10 parameters: the data, the protocol and the engine, all needed at once.)
    """
    parts = [make_part(X, y, groups, s.seed, s.train, s.test) for s in splits]
    parts.append(make_part(X, y, groups, seed, np.arange(len(y)), None))
    n_eval = len(splits)
    caught: Caught = []
    others = {(i, n): pool.submit(captured, (run_fit, FitTask(parts[i][0], n)))
              for i in range(n_eval) for n in names if n != "svm"}
    tuned = tune_parts(pool, parts, grid, caught)
    svm = [pool.submit(captured, (run_fit, FitTask(p, "svm", t.params, t.threshold,
                                                   permutation=rank and i < n_eval,
                                                   front=t.front)))
           for i, ((p, _), t) in enumerate(zip(parts, tuned, strict=True))]
    feats = list(X.columns) if rank else []
    drops = {(i, f): pool.submit(captured, (run_drop, DropTask(parts[i][0], f, tuned[i].params)))
             for f in feats for i in range(n_eval)}

    def result(fut: Any) -> Any:
        value, warned = fut.result()
        caught.extend(warned)
        return value

    metrics: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    pooled: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {n: ([], []) for n in names}
    svm_fits: list[FittedModel] = []
    perm = np.zeros((n_eval, len(feats)))
    for i in range(n_eval):
        y_test = parts[i][0].y_test
        if y_test is None:
            raise ValueError("an evaluation part without test rows")
        for n in names:
            res: FitResult = result(svm[i] if n == "svm" else others[(i, n)])
            metrics[n].append(res.metrics or {})
            pooled[n][0].append(y_test)
            pooled[n][1].append(res.proba if res.proba is not None else np.zeros(0))
            if n == "svm":
                svm_fits.append(FittedModel("svm", res.estimator, tuned[i].params,
                                            tuned[i].plan, svm=res.svm))
                if res.permutation is not None:
                    perm[i] = res.permutation
            step(f"evaluation {i + 1} {n}")
    by_feature: dict[str, list[dict[str, float]]] = {f: [] for f in feats}
    for (_, f), fut in drops.items():
        by_feature[f].append(result(fut))
        step(f"drop {f}")
    fin: FitResult = result(svm[-1])
    step("final SVM on all gaps")
    final = FittedModel("svm", fin.estimator, tuned[-1].params, tuned[-1].plan, svm=fin.svm)
    notes = [n for t in tuned[:n_eval] for n in t.notes]
    notes += [f"final model: {n}" for n in tuned[-1].notes]
    return Evaluation(metrics, pooled, svm_fits, final, perm if rank else None, by_feature,
                      notes, caught)
