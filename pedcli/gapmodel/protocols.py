"""Evaluation protocols: the paper's random stratified 80/20 split and participant k-fold.

- ``random``: ``train_test_split(stratify=y, test_size)``; with ``repeats`` R, R splits with
  seeds ``seed, seed+1, ...``; metrics are the mean (and sd) over the R test parts.
- ``participant``: ``StratifiedGroupKFold`` by ``participant_id`` (k = min(folds,
  participants), shuffled with the seed; R repeats reshuffle with ``seed+r``): no participant
  is in both the training and the test part. Metrics are the mean (and sd) over the folds.

Tuning (the SVM's C, gamma, coef0) is done by ``GridSearchCV`` (F1) on the training part only,
with inner folds that are stratified (random protocol) or grouped by participant
(participant protocol). The Platt-calibration folds inside ``CalibratedClassifierCV`` are
stratified folds of whatever data the pipeline is fitted on. Training parts too small for
3 inner and 3 calibration folds use 2, or no tuning at all, with a note saying so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.model_selection import (
    GridSearchCV,
    StratifiedGroupKFold,
    StratifiedKFold,
    train_test_split,
)

from pedcli.errors import InputError, ParameterError
from pedcli.gapmodel.models import SVM_DEFAULT_PARAMS, make_model, param_grid

SPLITS = ("random", "participant")
INNER_FOLDS = 3
CALIBRATION_FOLDS = 3

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Protocol:
    """How models are evaluated (recorded beside every metric)."""

    split: str = "random"
    seed: int = 0
    test_size: float = 0.2
    repeats: int = 1
    folds: int = 5

    def check(self) -> None:
        if self.split not in SPLITS:
            raise ParameterError(f"--split must be one of {', '.join(SPLITS)}; got {self.split!r}")
        if not 0.0 < self.test_size < 1.0:
            raise ParameterError(f"--test-size must be in (0, 1); got {self.test_size}")
        if self.repeats < 1:
            raise ParameterError(f"--repeats must be >= 1; got {self.repeats}")
        if self.folds < 2:
            raise ParameterError(f"--folds must be >= 2; got {self.folds}")

    def describe(self) -> str:
        if self.split == "random":
            return (f"random stratified {1 - self.test_size:.0%}/{self.test_size:.0%} split, "
                    f"{self.repeats} seed(s) from {self.seed}")
        return (f"participant-grouped {self.folds}-fold (no participant in train and test), "
                f"{self.repeats} repeat(s), seed {self.seed}")


@dataclass
class Split:
    """One evaluation: row indices of the training and test parts."""

    repeat: int
    fold: int | None
    seed: int
    train: np.ndarray
    test: np.ndarray


@dataclass
class FitPlan:
    """Folds used to fit one model on one training part."""

    inner_folds: int
    calibration_folds: int
    tune: bool
    notes: list[str] = field(default_factory=list)


@dataclass
class FittedModel:
    """A fitted estimator and the hyperparameters tuning chose (pipeline parameter names)."""

    name: str
    estimator: Any
    params: dict[str, Any]
    plan: FitPlan


def make_splits(y: np.ndarray, groups: np.ndarray, protocol: Protocol) -> list[Split]:
    """All evaluations of ``protocol`` over labels ``y`` (n,) and participants ``groups``."""
    protocol.check()
    n = y.shape[0]
    idx = np.arange(n)
    splits: list[Split] = []
    if protocol.split == "random":
        n_test = int(np.ceil(protocol.test_size * n))
        n_min = int(min(y.sum(), n - y.sum()))
        if n_min < 2 or n_test < 2 or n - n_test < 2:
            raise InputError(
                f"too few gaps for a stratified {protocol.test_size:.0%} test split "
                f"({n} gaps, {n_min} in the smaller class)")
        for r in range(protocol.repeats):
            s = protocol.seed + r
            tr, te = train_test_split(idx, test_size=protocol.test_size, stratify=y,
                                      random_state=s, shuffle=True)
            splits.append(Split(r, None, s, np.sort(tr), np.sort(te)))
        return splits
    n_groups = len(set(groups.tolist()))
    if n_groups < 2:
        raise InputError(
            f"--split participant needs at least 2 participants; the table has {n_groups} "
            "(use --split random)")
    k = min(protocol.folds, n_groups)
    for r in range(protocol.repeats):
        s = protocol.seed + r
        cv = StratifiedGroupKFold(n_splits=k, shuffle=True, random_state=s)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "least populated class" notes
            folds = list(cv.split(idx, y, groups))
        for f, (tr, te) in enumerate(folds):
            ytr = y[tr]
            if ytr.all() or not ytr.any():
                raise InputError(
                    f"participant fold {f + 1} of repeat {r + 1} has a single class in its "
                    "training part; too few participants with accepted gaps")
            splits.append(Split(r, f, s, np.sort(tr), np.sort(te)))
    return splits


def fit_plan(y: np.ndarray, groups: np.ndarray | None, tuned: bool) -> FitPlan:
    """Choose inner and calibration folds for a training part (labels ``y``)."""
    m = int(min(y.sum(), y.size - y.sum()))
    notes: list[str] = []
    n_groups = len(set(groups.tolist())) if groups is not None else None
    if m >= 4 * INNER_FOLDS:
        inner, cal = INNER_FOLDS, CALIBRATION_FOLDS
    elif m >= 6:
        inner, cal = 2, 2
        notes.append(f"small training part ({m} gaps in the smaller class): 2 inner folds and "
                     "2 calibration folds instead of 3")
    else:
        inner, cal = 0, max(2, min(CALIBRATION_FOLDS, m // 2))
        notes.append(f"training part too small to tune ({m} gaps in the smaller class): "
                     f"default SVM settings, {cal} calibration folds")
    if n_groups is not None and inner:
        if n_groups < 2:
            notes.append("a single training participant: no grouped inner tuning, "
                         "default SVM settings")
            inner = 0
        elif n_groups < inner:
            inner = n_groups
            notes.append(f"only {n_groups} training participants: {inner} grouped inner folds")
    return FitPlan(inner_folds=inner, calibration_folds=cal, tune=tuned and inner >= 2,
                   notes=notes if tuned else [])


def fit_model(name: str, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None,
              seed: int, grid: list[dict[str, list[Any]]] | None = None) -> FittedModel:
    """Fit model ``name`` on (X, y); tune it by inner CV if it has a grid.

    ``groups`` (participant ids) given: inner folds grouped by participant; None: stratified.
    ``grid`` overrides the model's default tuning grid (:func:`param_grid`).
    """
    if grid is None:
        grid = param_grid(name)
    plan = fit_plan(y, groups, tuned=grid is not None)
    est = make_model(name, seed=seed, calibration_folds=plan.calibration_folds)
    if grid is None:
        return FittedModel(name, est.fit(X, y), {}, plan)
    if not plan.tune:
        est.set_params(**SVM_DEFAULT_PARAMS)
        return FittedModel(name, est.fit(X, y), dict(SVM_DEFAULT_PARAMS), plan)
    if groups is None:
        cv: Any = StratifiedKFold(plan.inner_folds, shuffle=True, random_state=seed)
        fit_kw: dict[str, Any] = {}
    else:
        cv = StratifiedGroupKFold(plan.inner_folds, shuffle=True, random_state=seed)
        fit_kw = {"groups": groups}
    search = GridSearchCV(est, grid, scoring="f1", cv=cv, refit=True, n_jobs=1,
                          error_score=np.nan)
    try:
        search.fit(X, y, **fit_kw)
    except ValueError as exc:  # every inner fit failed (e.g. a class missing in a fold)
        plan.notes.append(f"inner tuning failed ({exc}); default SVM settings")
        est.set_params(**SVM_DEFAULT_PARAMS)
        return FittedModel(name, est.fit(X, y), dict(SVM_DEFAULT_PARAMS), plan)
    return FittedModel(name, search.best_estimator_, dict(search.best_params_), plan)


def refit_like(fitted: FittedModel, X: np.ndarray, y: np.ndarray) -> BaseEstimator:
    """A clone of ``fitted.estimator`` (same hyperparameters) fitted on other columns/rows."""
    est = clone(fitted.estimator)
    return est.fit(X, y)


def positive_proba(est: Any, X: np.ndarray) -> np.ndarray:
    """P(accepted) of a fitted classifier, shape (n,)."""
    classes = list(est.classes_)
    return np.asarray(est.predict_proba(X)[:, classes.index(True)], dtype=np.float64)
