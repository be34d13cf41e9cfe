"""Evaluation protocols: the paper's random stratified 80/20 split, participant and crossing folds.

- ``random``: ``train_test_split(stratify=y, test_size)``; with ``repeats`` R, R splits with
  seeds ``seed, seed+1, ...``; metrics are the mean (and sd) over the R test parts.
- ``participant``: ``StratifiedGroupKFold`` by ``participant_id`` (k = min(folds,
  participants), shuffled with the seed; R repeats reshuffle with ``seed+r``): no participant
  is in both the training and the test part. Metrics are the mean (and sd) over the folds.
- ``crossing``: the authors' protocol (``SVMDataCompile.m`` splits by crossing number), the
  same k-fold grouped by crossing: participant + session + ``crossing_id``, so no gap of one
  crossing is in both parts. Gaps that precede no crossing (``crossing_id`` empty) form one
  group per participant and session.

Tuning (the SVM's C, gamma, class_weight and its decision threshold, see
:mod:`pedcli.gapmodel.svm`) is done on the training part only, with inner folds that are
stratified (random protocol) or grouped as the outer folds (participant / crossing). The
Platt-calibration folds inside ``CalibratedClassifierCV`` are stratified folds of whatever data
the pipeline is fitted on. Training parts too small for 3 inner and 3 calibration folds use 2,
or no tuning at all, with a note saying so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from sklearn.model_selection import (
    StratifiedGroupKFold,
    StratifiedKFold,
    train_test_split,
)

from pedcli.errors import InputError, ParameterError
from pedcli.gapmodel.models import make_model
from pedcli.gapmodel.svm import SVMFit, fit_svm

SPLITS = ("random", "participant", "crossing")
GROUPED_BY = {"participant": "participant_id",
              "crossing": "participant_id + session_id + crossing_id"}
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

    def describe(self, folds_made: int | None = None) -> str:
        """One line for captions and protocol.json; ``folds_made``: the folds
        :func:`make_splits` made (fewer than ``folds`` when the table has fewer groups)."""
        if self.split == "random":
            return (f"random stratified {1 - self.test_size:.0%}/{self.test_size:.0%} split, "
                    f"{self.repeats} seed(s) from {self.seed}")
        what = "participant" if self.split == "participant" else "crossing"
        k = self.folds if folds_made is None else folds_made
        fewer = f"; --folds {self.folds}, the table has {k} {what}s" if k < self.folds else ""
        return (f"{what}-grouped {k}-fold (no {what} in train and test{fewer}), "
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
    """A fitted estimator, the hyperparameters tuning chose and how it labels gaps.

    ``svm`` holds the SVM's fit (decision threshold) when ``name == "svm"``.
    """

    name: str
    estimator: Any
    params: dict[str, Any]
    plan: FitPlan
    svm: SVMFit | None = None

    def predict(self, X: pd.DataFrame) -> np.ndarray:
        """Labels (n,) bool by the model's own rule (:data:`models.MODEL_RULES`)."""
        if self.svm is not None:
            return self.svm.predict(X)
        return np.asarray(self.estimator.predict(X), dtype=bool)

    def proba(self, X: pd.DataFrame) -> np.ndarray:
        """P(accepted) (n,)."""
        return positive_proba(self.estimator, X)


def make_splits(y: np.ndarray, groups: np.ndarray | None, protocol: Protocol) -> list[Split]:
    """All evaluations of ``protocol`` over labels ``y`` (n,) and ``groups`` (n,).

    ``groups`` are what the protocol keeps apart (:meth:`GapsData.split_groups`): participant
    ids, crossing keys, or for ``random`` the copies of duplicated gaps (None: no copies).
    """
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
            te = _random_test_part(y, groups, protocol.test_size, s)
            splits.append(Split(r, None, s, np.setdiff1d(idx, te), te))
        return splits
    if groups is None:
        raise ParameterError(f"--split {protocol.split} needs groups")
    n_groups = len(set(groups.tolist()))
    if n_groups < 2:
        what = "participants" if protocol.split == "participant" else "crossings"
        raise InputError(
            f"--split {protocol.split} needs at least 2 {what}; the table has {n_groups} "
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
                    f"{protocol.split} fold {f + 1} of repeat {r + 1} has a single class in "
                    f"its training part; too few {protocol.split}s with accepted gaps")
            splits.append(Split(r, f, s, np.sort(tr), np.sort(te)))
    return splits


def folds_made(splits: list[Split]) -> int | None:
    """How many folds each repeat of grouped ``splits`` has (None for random splits)."""
    folds = {s.fold for s in splits if s.fold is not None}
    return len(folds) if folds else None


def _random_test_part(y: np.ndarray, groups: np.ndarray | None, test_size: float,
                      seed: int) -> np.ndarray:
    """Sorted test rows of a stratified random split; rows of one group stay together.

    ``groups`` (copies of one duplicated gap) None: the plain split of every row. Otherwise the
    distinct rows are split (stratified) and each copy follows its first occurrence.
    """
    idx = np.arange(y.shape[0])
    if groups is None:
        _, te = train_test_split(idx, test_size=test_size, stratify=y, random_state=seed,
                                 shuffle=True)
        return np.sort(te)
    _, first = np.unique(groups, return_index=True)
    _, te_first = train_test_split(first, test_size=test_size, stratify=y[first],
                                   random_state=seed, shuffle=True)
    return idx[np.isin(groups, groups[te_first])]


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
            notes.append("a single training group: no grouped inner tuning, "
                         "default SVM settings")
            inner = 0
        elif n_groups < inner:
            inner = n_groups
            notes.append(f"only {n_groups} training groups: {inner} grouped inner folds")
    return FitPlan(inner_folds=inner, calibration_folds=cal, tune=tuned and inner >= 2,
                   notes=notes if tuned else [])


def inner_folds(plan: FitPlan, X: pd.DataFrame, y: np.ndarray, groups: np.ndarray | None,
                seed: int) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The inner folds of a training part (stratified, or grouped when ``groups``), or None
    when the plan does not tune."""
    if not plan.tune:
        return None
    if groups is None:
        cv: Any = StratifiedKFold(plan.inner_folds, shuffle=True, random_state=seed)
    else:
        cv = StratifiedGroupKFold(plan.inner_folds, shuffle=True, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "least populated class" notes
        return list(cv.split(X, y, groups))


def fit_model(name: str, X: pd.DataFrame, y: np.ndarray, groups: np.ndarray | None,
              seed: int, grid: dict[str, list[Any]] | None = None,
              params: dict[str, Any] | None = None) -> FittedModel:
    """Fit model ``name`` on (X, y); the SVM is tuned by inner CV on this part only.

    ``X`` holds the feature columns by name. ``groups`` given: inner folds grouped by them;
    None: stratified. ``grid`` replaces the SVM's grid (SVC parameter names); ``params``
    fixes the SVM's hyperparameters (no grid search; the threshold is still chosen by
    inner CV).
    """
    tuned = name == "svm"
    plan = fit_plan(y, groups, tuned=tuned)
    if not tuned:
        est = make_model(name, seed=seed, feature_names=list(X.columns))
        return FittedModel(name, est.fit(X, y), {}, plan)
    folds = inner_folds(plan, X, y, groups, seed)
    try:
        fit = fit_svm(X, y, folds, plan.calibration_folds, seed, grid=grid, params=params)
    except ValueError as exc:  # every inner fit failed (e.g. a class missing in a fold)
        plan.notes.append(f"inner tuning failed ({exc}); default SVM settings, threshold 0")
        fit = fit_svm(X, y, None, plan.calibration_folds, seed)
    return FittedModel(name, fit.pipeline, dict(fit.params), plan, svm=fit)


def positive_proba(est: Any, X: Any) -> np.ndarray:
    """P(accepted) of a fitted classifier, shape (n,)."""
    classes = list(est.classes_)
    return np.asarray(est.predict_proba(X)[:, classes.index(True)], dtype=np.float64)
