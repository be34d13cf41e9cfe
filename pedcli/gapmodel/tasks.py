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
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import chain
from typing import Any

import numpy as np
import pandas as pd
from sklearn.inspection import permutation_importance

from pedcli.gapmodel.metrics import binary_metrics, label_metrics
from pedcli.gapmodel.models import make_model
from pedcli.gapmodel.protocols import FitPlan, FittedModel, fit_plan, inner_folds
from pedcli.gapmodel.svm import (
    SVC_DEFAULT_PARAMS,
    SVMFit,
    candidates,
    f1_of,
    fit_calibrated,
    fit_front,
    make_svc,
    prepare_folds,
    score_candidate,
    score_points,
    select,
    threshold_of,
)
from pedcli.parallel import TaskPool

# Tuning tasks per training part: one (each task fits the part's Yeo-Johnson once), two when
# a pool has fewer than two parts per worker to tune, so that its workers start together.
TASKS_PER_PART = 1
TASKS_PER_PART_FEW = 2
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
    front: Any = None  # the SVM's preprocessing fitted on the whole part by its tuning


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
    return score_points(folds, len(part.y), task.points), front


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
    if task.permutation and svm is not None:
        perm = _permutation_f1_drops(svm, Xte, part.y_test, part.seed)
    return FitResult(est, svm, binary_metrics(part.y_test, fm.predict(Xte), p), p, perm)


def _permutation_f1_drops(svm: SVMFit, X_test: pd.DataFrame, y_test: np.ndarray,
                          seed: int) -> np.ndarray:
    """Mean F1 loss (d,) of the SVM's rule when each feature is shuffled in the test part.

    The preprocessing (median imputer, Yeo-Johnson) acts on each feature alone, so shuffling a
    column of the raw rows and shuffling it in the preprocessed rows give the same rows: the
    shuffles run on the preprocessed rows against the bare SVC (the same F1 values as through
    the whole pipeline, without re-transforming the rows for every shuffle).
    """
    front, svc = svm.pipeline[:-1], svm.pipeline[-1].calibrated_classifiers_[0].estimator

    def score(est: Any, Z: np.ndarray, y: np.ndarray) -> float:
        return f1_of(np.asarray(y, dtype=bool), est.decision_function(Z) >= svm.threshold)

    res = permutation_importance(svc, front.transform(X_test), y_test, scoring=score,
                                 n_repeats=PERMUTATION_REPEATS, random_state=seed)
    return np.asarray(res.importances_mean, dtype=np.float64)


def run_drop(task: DropTask) -> dict[str, float]:
    """Label metrics of the SVM refitted without ``task.feature`` (tuned parameters, new
    threshold) on the test part.

    The ranking reads accuracy, precision, recall and F1 only, so no Platt sigmoid is fitted:
    the labels ``f >= t`` come from the SVC fitted on the whole training part, the one the
    calibrated pipeline would hold (``ensemble=False``); Brier and ROC AUC are NaN.
    """
    part = task.part
    if part.X_test is None or part.y_test is None:
        raise ValueError("drop-column refits are made on evaluation parts only")
    Z, Z_test = _dropped_rows(part, task.feature, task.front)
    threshold = 0.0
    if part.folds is not None:
        folds = prepare_folds(Z, part.y, part.folds)
        threshold = threshold_of(part.y, score_candidate(folds, len(part.y), task.params)[1])
    svc = make_svc(task.params).fit(Z, part.y)
    return label_metrics(part.y_test, svc.decision_function(Z_test) >= threshold)


def _dropped_rows(part: Part, feature: str, front: Any) -> tuple[np.ndarray, np.ndarray]:
    """The part's training and test rows (n, d-1) preprocessed without ``feature``.

    The imputer and the Yeo-Johnson transform fit each column alone, so the whole part's
    preprocessing ``front`` with the feature's column removed is the preprocessing a refit
    without it would give (the same lambdas, medians, means and scales): its output is
    reused instead of refitting d-1 one-dimensional optimisations per dropped feature. A
    refit is made when there is no ``front`` or it dropped a column (an all-missing one).
    """
    d = len(part.names)
    if front is not None:
        Z, Z_test = front.transform(part.frame()), front.transform(part.frame(test=True))
        if Z.shape[1] == d:
            j = part.names.index(feature)
            return np.delete(Z, j, axis=1), np.delete(Z_test, j, axis=1)
    X = part.frame(drop=feature)
    front = fit_front(X)
    return front.transform(X), front.transform(part.frame(test=True, drop=feature))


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


def submit_tuning(pool: TaskPool, parts: Sequence[tuple[Part, FitPlan]],
                  points: Sequence[dict[str, Any]]) -> dict[int, list[Any]]:
    """Submit the tuning tasks of every part that tunes (biggest parts first); part index ->
    futures of its tasks (:data:`TASKS_PER_PART`; a task takes every n-th grid point, so the
    split does not change any result)."""
    tuned = sum(p.folds is not None for p, _ in parts)
    few = pool.parallel and tuned < 2 * max(pool.workers, 2)
    n_tasks = min(TASKS_PER_PART_FEW if few else TASKS_PER_PART, len(points))
    chunks = [tuple(points[j::n_tasks]) for j in range(n_tasks)]
    order = sorted(range(len(parts)), key=lambda k: -len(parts[k][0].y))
    return {k: [pool.submit(captured, (run_tune, TuneTask(parts[k][0], c))) for c in chunks]
            for k in order if parts[k][0].folds is not None}


def tuned_in_turn(pool: TaskPool, futures: dict[int, list[Any]]) -> Iterator[int]:
    """The indices of the parts of ``futures`` (:func:`submit_tuning`) as the last of each
    part's tuning tasks finishes."""
    left = {k: len(fs) for k, fs in futures.items()}
    owner = {f: k for k, fs in futures.items() for f in fs}
    for fut in pool.as_completed(list(owner)):
        k = owner[fut]
        left[k] -= 1
        if not left[k]:
            yield k


def tuning_result(part: Part, plan: FitPlan, points: Sequence[dict[str, Any]],
                  futures: Sequence[Any] | None, caught: Caught) -> Tuned:
    """The part's point (first best mean inner F1) and threshold from the scores of its
    finished tuning ``futures`` (None: the part is not tuned), put back in grid order.
    Warnings of the tasks are appended to ``caught``."""
    notes = list(plan.notes)
    if futures is None:
        return Tuned(plan, dict(SVC_DEFAULT_PARAMS), 0.0, notes)
    results: list[Any] = [None] * len(points)
    front = None
    for j, f in enumerate(futures):
        (res, front), warned = f.result()  # every task fits the same preprocessing
        results[j::len(futures)] = res
        caught.extend(warned)
    try:
        best = select([r[0] for r in results])
    except ValueError as exc:  # every inner fit failed (e.g. a class missing in a fold)
        notes.append(f"inner tuning failed ({exc}); default SVM settings, threshold 0")
        return Tuned(plan, dict(SVC_DEFAULT_PARAMS), 0.0, notes)
    return Tuned(plan, points[best], threshold_of(part.y, results[best][1]), notes, front)


@dataclass(frozen=True)
class EvaluationJob:
    """The data and protocol ``evaluate`` runs: feature rows ``X`` (n, d) by name, labels
    ``y`` (n,), split ``groups`` (n,) or None, the protocol's ``splits``
    (:class:`pedcli.gapmodel.protocols.Split`), the model ``names``, the SVM ``grid``, the
    ``seed`` of the final model (tuned and fitted on every row), whether to ``rank`` and
    whether to fit the final ``model`` (False: its tuning only, for the protocol's record:
    the calibrated fit is left out)."""

    X: pd.DataFrame
    y: np.ndarray
    groups: np.ndarray | None
    splits: tuple[Any, ...]
    names: tuple[str, ...]
    grid: dict[str, list[Any]] | None
    seed: int
    rank: bool
    model: bool = True


@dataclass
class Evaluation:
    """Everything ``train`` computed: per model and evaluation, and the final SVM."""

    metrics: dict[str, list[dict[str, float]]]
    pooled: dict[str, tuple[list[np.ndarray], list[np.ndarray]]]
    svm_fits: list[FittedModel]
    final: FittedModel | None  # None when the job fits no final model
    permutation: np.ndarray | None  # (evaluations, features) mean F1 drops
    drops: dict[str, list[dict[str, float]]]  # feature -> metrics per evaluation
    notes: list[str]
    caught: Caught
    final_threshold: float | None = 0.0  # the final part's tuned threshold ``t``


Pooled = dict[str, tuple[list[np.ndarray], list[np.ndarray]]]  # model -> (labels, P) per part


def evaluate(pool: TaskPool, job: EvaluationJob, step: Callable[[str], None],
             while_waiting: Callable[[], None] | None = None,
             on_evaluated: Callable[[Pooled], None] | None = None) -> Evaluation:
    """Run the job's tasks on ``pool``: tune every part once, fit, score, rank.

    The tuning (the longest chain) is submitted first, biggest parts first, then the other
    models; each part's SVM fit and drop-column refits are submitted as soon as its tuning
    is done, so no worker waits for the other parts' tuning. ``step(description)`` reports
    progress. Work that can overlap the workers' runs in this process: ``while_waiting()``
    in a thread from the tuning's submission on (joined before ``on_evaluated``),
    ``on_evaluated(pooled)`` once every model of every evaluation is scored (the ranking's
    refits may still run).
    """
    parts = [make_part(job.X, job.y, job.groups, s.seed, s.train, s.test) for s in job.splits]
    if job.model:  # the final part: every row
        parts.append(make_part(job.X, job.y, job.groups, job.seed, np.arange(len(job.y)), None))
    n_eval = len(job.splits)
    caught: Caught = []
    points = candidates(job.grid)
    futures = submit_tuning(pool, parts, points)
    others = {(i, n): pool.submit(captured, (run_fit, FitTask(parts[i][0], n)))
              for i in range(n_eval) for n in job.names if n != "svm"}
    # in a thread: the main thread goes on collecting results and submitting the next tasks
    background = threading.Thread(target=while_waiting) if while_waiting else None
    if background is not None:
        background.start()
    feats = list(job.X.columns) if job.rank else []
    tuned: dict[int, Tuned] = {}
    svm: dict[int, Any] = {}
    drops: dict[tuple[int, str], Any] = {}
    untuned = [k for k in range(len(parts)) if k not in futures]
    for k in chain(untuned, tuned_in_turn(pool, futures)):
        part, plan = parts[k]
        t = tuned[k] = tuning_result(part, plan, points, futures.get(k), caught)
        svm[k] = pool.submit(captured, (run_fit, FitTask(part, "svm", t.params, t.threshold,
                                                         permutation=job.rank and k < n_eval,
                                                         front=t.front)))
        for f in feats if k < n_eval else []:
            drops[(k, f)] = pool.submit(captured, (run_drop, DropTask(part, f, t.params, t.front)))

    def result(fut: Any) -> Any:
        value, warned = fut.result()
        caught.extend(warned)
        return value

    tuned_list = [tuned[k] for k in range(len(parts))]
    metrics, pooled, svm_fits, perm = _collect_fits(
        parts[:n_eval], tuned_list, job.names,
        {**others, **{(i, "svm"): svm[i] for i in range(n_eval)}}, result, step)
    if background is not None:
        background.join()
    if on_evaluated is not None:
        on_evaluated(pooled)
    by_feature: dict[str, list[dict[str, float]]] = {f: [] for f in feats}
    for f in feats:
        for i in range(n_eval):
            by_feature[f].append(result(drops[(i, f)]))
            step(f"drop {f}")
    final: FittedModel | None = None
    notes = [n for t in tuned_list[:n_eval] for n in t.notes]
    if job.model:
        fin: FitResult = result(svm[n_eval])
        final = FittedModel("svm", fin.estimator, tuned_list[-1].params, tuned_list[-1].plan,
                            svm=fin.svm)
        step("final SVM on all gaps")
        notes += [f"final model: {n}" for n in tuned_list[-1].notes]
    return Evaluation(metrics, pooled, svm_fits, final, perm if job.rank else None, by_feature,
                      notes, caught, tuned_list[-1].threshold if job.model else None)


def _collect_fits(parts: Sequence[tuple[Part, FitPlan]], tuned: Sequence[Tuned],
                  names: Sequence[str], futures: dict[tuple[int, str], Any],
                  result: Callable[[Any], Any], step: Callable[[str], None],
                  ) -> tuple[dict[str, list[dict[str, float]]],
                             dict[str, tuple[list[np.ndarray], list[np.ndarray]]],
                             list[FittedModel], np.ndarray]:
    """Metrics per model, pooled (labels, test probabilities) per model, the SVM fits and the
    permutation F1 drops (evaluations, features) of every evaluation part."""
    metrics: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    pooled: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {n: ([], []) for n in names}
    svm_fits: list[FittedModel] = []
    perm = np.zeros((len(parts), len(parts[0][0].names) if parts else 0))
    for i, (part, _) in enumerate(parts):
        if part.y_test is None:
            raise ValueError("an evaluation part without test rows")
        for n in names:
            res: FitResult = result(futures[(i, n)])
            metrics[n].append(res.metrics or {})
            pooled[n][0].append(part.y_test)
            pooled[n][1].append(res.proba if res.proba is not None else np.zeros(0))
            if n == "svm":
                svm_fits.append(FittedModel("svm", res.estimator, tuned[i].params,
                                            tuned[i].plan, svm=res.svm))
                if res.permutation is not None:
                    perm[i] = res.permutation
            step(f"evaluation {i + 1} {n}")
    return metrics, pooled, svm_fits, perm
