"""The paper's gap-acceptance SVM: tuned by inner CV, labelled by its decision function.

The classification rule is MATLAB's ``predict`` for an SVM: a gap is accepted when the SVC's
decision value ``f(x)`` reaches a threshold ``t``; Platt's sigmoid ``P(f)`` gives the
probabilities (Brier score, reliability diagram, the hybrid automaton's sampled futures) and
never the labels. Labelling by ``P > 0.5`` instead cost about 0.07 F1 on real VR gaps (the
sigmoid's 0.5 point lies far on the accepting side of ``f = 0`` for a minority class).

Fitting on one training part (:func:`fit_svm`):

0. **Preprocessing** (:func:`fit_front`): median imputer, then ``PowerTransformer``
   (Yeo-Johnson per feature, standardised to zero mean and unit variance), fitted once on the
   training part and shared by the inner folds, the threshold and the saved pipeline (it never
   sees a label or the test part). The power transform replaced the plain StandardScaler: the
   released features are skewed (wait up to 136 s, mean 19; pedestrian speed mostly ~0 with a
   tail to 2.9 m/s), and a cubic kernel on standardised but skewed features is dominated by a
   few extreme rows. Chosen on participants p01-p07 against StandardScaler, signed log and
   ``arcsinh`` (docs/gapmodel.md).
1. **Tuning**: a grid search with F1, as ``GridSearchCV`` does it (every point of
   ``ParameterGrid`` scored by its mean inner-fold F1, the first best kept), of
   ``SVC(kernel="poly", degree=3, coef0=1)`` (labels = sign of ``f``) over :data:`SVC_GRID`:
   C 0.1-100 in decades, gamma ``"scale"``, 0.03, 0.1, class_weight None, accepted x2, x3,
   balanced (the intermediate weights chosen on p01-p07: +0.014 F1 by crossing, level at
   random). ``coef0`` stays 1: on standardised data only gamma/coef0 matters. The best
   point's out-of-fold decision values are kept.
2. **Threshold**: from those out-of-fold values of the chosen point, ``t`` maximises F1
   (ties: the ``t`` nearest 0).
   Chosen against ``t = 0`` on participants p01-p07 of the shared VR table (random 80/20,
   participant and crossing folds) and checked on p08-p10 (docs/gapmodel.md).
3. **Platt**: ``CalibratedClassifierCV(SVC, method="sigmoid", ensemble=False)`` on the
   preprocessed rows: the sigmoid fitted on cross-validated decision values, one SVC fitted on
   the whole training part. ``threshold_proba = P(t)``: since the sigmoid increases with ``f``,
   ``f >= t`` exactly when ``P >= P(t)``, which is how the hybrid automaton decides.

The inner folds are stratified, or grouped (participant / crossing) as the outer protocol.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from sklearn.calibration import CalibratedClassifierCV
from sklearn.exceptions import ConvergenceWarning
from sklearn.impute import SimpleImputer
from sklearn.metrics import precision_recall_curve
from sklearn.model_selection import ParameterGrid, StratifiedKFold
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import PowerTransformer
from sklearn.svm import SVC
from sklearn.utils import check_random_state
from sklearn.utils.class_weight import compute_class_weight

from pedcli.errors import ModelError

try:  # the libsvm binding SVC.fit calls (private): without it, SVC.fit itself
    from sklearn.svm import _libsvm
except ImportError:  # pragma: no cover - scikit-learn moved it
    _libsvm = None  # type: ignore[assignment]

# Inner-CV grid (48 candidates), SVC parameter names. The accepted class weighs 1, 2, 3 or
# "balanced" (n / (2 n_class) per class: about 4.2 times the rejected class on the VR gaps).
SVC_GRID: dict[str, list[Any]] = {
    "C": [0.1, 1.0, 10.0, 100.0],
    "gamma": ["scale", 0.03, 0.1],
    "class_weight": [None, {True: 2.0}, {True: 3.0}, "balanced"],
}
# Used when a training part is too small to tune (a note says so).
SVC_DEFAULT_PARAMS: dict[str, Any] = {"C": 10.0, "gamma": "scale", "class_weight": None}
SVM_MAX_ITER = 200_000  # libsvm iterations; a cap so a bad grid point cannot hang a run
# Inner-CV fits call libsvm as SVC.fit does, without its validation (fit_precomputed): the
# same bits; False goes through SVC.fit (the tests compare both).
DIRECT_LIBSVM = True
SVM_PREPROCESSING = ("median imputer, PowerTransformer(yeo-johnson, standardize=True); fitted "
                     "once per training part, shared by its inner folds")
THRESHOLD_RULE = ("decision value f(x) >= t, t chosen per training part by inner CV "
                  "(maximum F1 of out-of-fold decision values; ties nearest 0)")


def make_svc(params: dict[str, Any] | None = None) -> SVC:
    """The cubic-polynomial SVC ``(gamma <x, x'> + 1)^3`` with ``params`` (SVC names)."""
    kw = {**SVC_DEFAULT_PARAMS, **(params or {})}
    return SVC(kernel="poly", degree=3, coef0=1.0, max_iter=SVM_MAX_ITER, **kw)


def _front() -> list[tuple[str, Any]]:
    """Median imputer, then Yeo-Johnson per feature with zero mean and unit variance."""
    return [("impute", SimpleImputer(strategy="median")),
            ("scale", PowerTransformer(method="yeo-johnson", standardize=True))]


def calibrated_pipeline(params: dict[str, Any] | None = None, calibration_cv: Any = 3) -> Pipeline:
    """Imputer, power transform, SVC with Platt probabilities (``CalibratedClassifierCV``)."""
    clf = CalibratedClassifierCV(make_svc(params), method="sigmoid", cv=calibration_cv,
                                 ensemble=False)
    return Pipeline([*_front(), ("clf", clf)])


@dataclass
class SVMFit:
    """A fitted calibrated SVM pipeline, its tuned SVC parameters and its decision threshold."""

    pipeline: Pipeline
    params: dict[str, Any]
    threshold: float

    def decision(self, X: pd.DataFrame | np.ndarray) -> np.ndarray:
        """Decision values f(x) (n,) of the fitted SVC (positive: accepting side)."""
        return decision_values(self.pipeline, X)

    def predict(self, X: pd.DataFrame | np.ndarray) -> np.ndarray:
        """Labels (n,) bool by the rule ``f(x) >= threshold``."""
        return self.decision(X) >= self.threshold


def _parts(pipeline: Pipeline) -> tuple[Pipeline, SVC, Any]:
    clf = pipeline[-1]
    members = getattr(clf, "calibrated_classifiers_", None)
    if not isinstance(clf, CalibratedClassifierCV) or not members or len(members) != 1:
        raise ModelError("the SVM pipeline does not end in a fitted CalibratedClassifierCV "
                         "with one SVC (ensemble=False)")
    return pipeline[:-1], members[0].estimator, members[0].calibrators[0]


def decision_values(pipeline: Pipeline, X: pd.DataFrame | np.ndarray) -> np.ndarray:
    """The SVC's decision values for rows ``X`` of a fitted :func:`calibrated_pipeline`."""
    pre, svc, _ = _parts(pipeline)
    return np.asarray(svc.decision_function(pre.transform(X)), dtype=np.float64)


def threshold_proba(pipeline: Pipeline, threshold: float) -> float | None:
    """Platt probability P(accepted) at decision value ``threshold``.

    None if the fitted sigmoid does not increase with the decision value (a degenerate fit,
    e.g. on a handful of gaps): then no probability threshold carries the rule.
    """
    _, _, sigmoid = _parts(pipeline)
    if not float(sigmoid.a_) < 0.0:  # P = 1 / (1 + exp(a f + b)) increases iff a < 0
        return None
    classes = list(pipeline.classes_)
    p = float(np.asarray(sigmoid.predict(np.array([threshold])))[0])
    return p if classes.index(True) == 1 else 1.0 - p


def best_f1_threshold(y: np.ndarray, scores: np.ndarray) -> float:
    """The threshold t maximising F1 of ``scores >= t`` against ``y`` (ties: nearest 0)."""
    precision, recall, thresholds = precision_recall_curve(y, scores)
    p, r = precision[:-1], recall[:-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        f1 = np.where(p + r > 0, 2 * p * r / (p + r), 0.0)
    best = np.flatnonzero(f1 >= f1.max() - 1e-12)
    return float(min((thresholds[i] for i in best), key=lambda t: (abs(t), t)))


def candidates(grid: dict[str, list[Any]] | None = None) -> list[dict[str, Any]]:
    """The grid's points (SVC names, default :data:`SVC_GRID`) in ``GridSearchCV``'s order,
    completed with the defaults."""
    return [{**SVC_DEFAULT_PARAMS, **c} for c in ParameterGrid(grid or SVC_GRID)]


Folds = Sequence[tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class InnerFold:
    """One inner fold of a training part, as the SVC sees it.

    ``Z_train`` (m, d) / ``Z_test`` (k, d): the fold's training and test rows after the
    part's preprocessing (:func:`fit_front`); ``train`` / ``test`` their indices in the part.
    """

    train: np.ndarray
    test: np.ndarray
    y_train: np.ndarray
    y_test: np.ndarray
    Z_train: np.ndarray
    Z_test: np.ndarray


def fit_front(X: pd.DataFrame) -> Pipeline:
    """The SVM's preprocessing (median imputer, Yeo-Johnson, standardised) fitted on ``X``.

    Fitted once per training part (it never sees labels nor the test part) and shared by
    every inner fold, grid point, the threshold and the saved pipeline: a Yeo-Johnson fit
    costs ~40 ms (a 1-D optimisation per feature), more than the SVC fits it feeds.
    """
    return Pipeline(_front()).fit(X)


def prepare_folds(Z: np.ndarray, y: np.ndarray, folds: Folds) -> list[InnerFold]:
    """The inner folds of a training part whose preprocessed rows are ``Z`` (n, d)."""
    return [InnerFold(np.asarray(tr), np.asarray(te), y[tr], y[te], Z[tr], Z[te])
            for tr, te in folds]


def f1_of(y: np.ndarray, pred: np.ndarray) -> float:
    """F1 of boolean predictions, as ``f1_score(zero_division=0)`` computes it."""
    tp = float(np.count_nonzero(y & pred))
    denom = float(np.count_nonzero(y)) + float(np.count_nonzero(pred))
    return 2.0 * tp / denom if denom > 0 else 0.0


def _cubic_kernel(fold: InnerFold, gamma: Any) -> tuple[np.ndarray, np.ndarray]:
    """The SVC's kernel ``(g <z, z'> + 1)^3`` of a fold: (train x train), (test x train).

    ``gamma="scale"`` is ``1 / (d * Z_train.var())`` of the fold, as ``SVC`` computes it.
    """
    Z = fold.Z_train
    if gamma == "scale":
        var = float(Z.var())
        gamma = 1.0 / (Z.shape[1] * var) if var != 0 else 1.0
    g = float(gamma)
    return (g * (Z @ Z.T) + 1.0) ** 3, (g * (fold.Z_test @ Z.T) + 1.0) ** 3


def _precomputed_svc(params: dict[str, Any]) -> SVC:
    """The unfitted ``SVC(kernel="precomputed")`` of a grid point (its C and class_weight)."""
    kw = {k: v for k, v in {**SVC_DEFAULT_PARAMS, **params}.items() if k != "gamma"}
    return SVC(kernel="precomputed", max_iter=SVM_MAX_ITER, **kw)


def fit_precomputed(svc: SVC, K: np.ndarray, y: np.ndarray, direct: bool = True,
                    weights: dict[str, np.ndarray] | None = None,
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Fit ``svc`` (kernel "precomputed", binary ``y`` (m,) bool) on the kernel ``K`` (m, m);
    the support vectors' indices, their dual coefficients and the intercept, signed so that
    the decision value of rows with kernel columns ``K_test`` (k, m) is
    ``K_test[:, support] @ dual + intercept``.

    ``direct``: call libsvm as ``SVC.fit`` calls it (the same arguments: class weights from
    ``compute_class_weight``, the same draw of the global NumPy seed, the same warning when
    libsvm stops at ``max_iter``) without ``SVC.fit``'s input validation, which cost ~2.5 ms
    per fit against libsvm's ~10 ms on the VR table (48 x 3 fits per training part; a C = 0.1
    fit takes under 1 ms). The kernel must be finite, C-contiguous float64
    (:func:`_cubic_kernel`'s is; checked once per kernel by the caller). ``weights``: a memo
    of ``compute_class_weight`` for these labels by ``repr(class_weight)`` (1.7 ms for
    "balanced"; one fold's grid points share it). ``direct=False``: ``SVC.fit`` itself (the
    tests compare both: the same bits). The binding is private: if it takes other arguments
    or returns other values (another scikit-learn), ``SVC.fit`` does the fit. Raises
    ValueError where ``SVC.fit`` would (one class, non-finite solution).
    """
    if not direct or _libsvm is None:
        svc.fit(K, y)
        return svc.support_, svc.dual_coef_[0], float(svc.intercept_[0])
    classes, y_index = np.unique(y, return_inverse=True)
    if len(classes) < 2:
        raise ValueError(f"The number of classes has to be greater than one; got "
                         f"{len(classes)} class")
    memo = weights if weights is not None else {}
    key = repr(svc.class_weight)
    if key not in memo:
        memo[key] = compute_class_weight(svc.class_weight, classes=classes, y=y)
    seed = check_random_state(svc.random_state).randint(np.iinfo("i").max)
    _libsvm.set_verbosity_wrap(svc.verbose)
    try:
        out = _libsvm.fit(
            K, np.asarray(y_index, dtype=np.float64, order="C"), svm_type=0,
            sample_weight=np.empty(0, dtype=np.float64), class_weight=memo[key],
            kernel="precomputed", C=svc.C, nu=svc.nu, probability=False, degree=svc.degree,
            shrinking=svc.shrinking, tol=svc.tol, cache_size=svc.cache_size, coef0=svc.coef0,
            gamma=0.0, epsilon=svc.epsilon, max_iter=svc.max_iter, random_seed=seed)
    except TypeError:  # a scikit-learn whose private binding takes other arguments
        out = None
    if not isinstance(out, tuple) or len(out) != 9:  # ... or returns other values
        return fit_precomputed(svc, K, y, direct=False)
    support, _, _, dual, intercept, _, _, status, _ = out
    if status == 1:  # SVC._warn_from_fit_status
        warnings.warn(f"Solver terminated early (max_iter={svc.max_iter}).  Consider "
                      "pre-processing your data with StandardScaler or MinMaxScaler.",
                      ConvergenceWarning, stacklevel=2)
    if not (np.isfinite(intercept).all() and np.isfinite(dual).all()):
        raise ValueError("The dual coefficients or intercepts are not finite.")
    # SVC flips libsvm's signs for two classes (decision > 0: classes_[1])
    return support, -dual[0], float(-intercept[0])


def _score(folds: Sequence[InnerFold], kernels: Sequence[tuple[np.ndarray, np.ndarray]],
           n: int, params: dict[str, Any], direct: bool = True,
           weights: Sequence[dict[str, np.ndarray]] | None = None,
           ) -> tuple[float, np.ndarray | None]:
    oof = np.zeros(n, dtype=np.float64)
    f1 = []
    for k, (fold, (K_train, K_test)) in enumerate(zip(folds, kernels, strict=True)):
        try:
            support, dual, intercept = fit_precomputed(
                _precomputed_svc(params), K_train, fold.y_train, direct,
                weights[k] if weights is not None else None)
        except ValueError:
            return math.nan, None
        f = K_test[:, support] @ dual + intercept
        oof[fold.test] = f
        f1.append(f1_of(fold.y_test, f > 0))
    return float(np.mean(f1)), oof


def score_points(folds: Sequence[InnerFold], n: int, points: Sequence[dict[str, Any]],
                 direct: bool | None = None) -> list[tuple[float, np.ndarray | None]]:
    """Mean inner-fold F1 of the sign of the decision value, and the out-of-fold decision
    values (n,), of each grid point (SVC names) over the inner ``folds`` of one training part
    of ``n`` rows (:func:`prepare_folds`; they partition the rows).

    What ``cross_val_predict(make_svc(p), Z, y, cv=folds, method="decision_function")``
    gives for each point ``p``, to rounding (1e-10): the cubic kernel of each fold is
    computed once per gamma and shared by every C and class_weight (``SVC(kernel=
    "precomputed")``; libsvm then looks kernel values up instead of computing them, and the
    decision values are one product with the support vectors' kernel columns). A failed fit
    (e.g. a class missing from a fold) scores NaN, as ``GridSearchCV(error_score=nan)`` would.
    ``direct``: libsvm without ``SVC.fit``'s validation (:func:`fit_precomputed`; the same
    values, bit for bit); False: through ``SVC.fit``; None: :data:`DIRECT_LIBSVM`.
    """
    direct = DIRECT_LIBSVM if direct is None else direct
    out: list[tuple[float, np.ndarray | None]] = [(math.nan, None)] * len(points)
    by_gamma: dict[str, list[int]] = {}
    for i, p in enumerate(points):
        by_gamma.setdefault(repr({**SVC_DEFAULT_PARAMS, **p}["gamma"]), []).append(i)
    weights: list[dict[str, np.ndarray]] = [{} for _ in folds]  # class weights per fold
    for idx in by_gamma.values():  # one gamma's kernels in memory at a time
        gamma = {**SVC_DEFAULT_PARAMS, **points[idx[0]]}["gamma"]
        kernels = [_cubic_kernel(f, gamma) for f in folds]
        # libsvm called directly only on kernels SVC.fit would pass on unchanged
        ok = direct and all(K.dtype == np.float64 and K.flags.c_contiguous
                            and np.isfinite(K).all() for K, _ in kernels)
        for i in idx:
            out[i] = _score(folds, kernels, n, points[i], ok, weights)
    return out


def score_candidate(folds: Sequence[InnerFold], n: int,
                    params: dict[str, Any]) -> tuple[float, np.ndarray | None]:
    """:func:`score_points` of one grid point."""
    return score_points(folds, n, [params])[0]


def select(scores: Sequence[float]) -> int:
    """Index of the best mean F1 (the first of equals, as ``GridSearchCV`` ranks them)."""
    s = np.asarray(scores, dtype=np.float64)
    if not np.isfinite(s).any():
        raise ValueError("every inner fit failed")
    return int(np.nanargmax(s))


def fit_calibrated(X: pd.DataFrame, y: np.ndarray, params: dict[str, Any],
                   calibration_folds: int, seed: int, front: Pipeline | None = None) -> Pipeline:
    """The Platt-calibrated SVM with ``params`` fitted on (X, y) (seeded stratified folds).

    ``front``: the preprocessing already fitted on ``X`` (:func:`fit_front`), else fitted
    here. The result is the :func:`calibrated_pipeline` shape: the fitted preprocessing steps,
    then ``CalibratedClassifierCV`` fitted on the preprocessed rows.
    """
    front = front if front is not None else fit_front(X)
    cal_cv = StratifiedKFold(calibration_folds, shuffle=True, random_state=seed)
    clf = calibrated_pipeline(params, cal_cv)[-1].fit(front.transform(X), y)
    return Pipeline([*front.steps, ("clf", clf)])


def threshold_of(y: np.ndarray, oof: np.ndarray | None) -> float:
    """The decision threshold from out-of-fold decision values (0 without them)."""
    return best_f1_threshold(y, oof) if oof is not None else 0.0


def fit_svm(X: pd.DataFrame, y: np.ndarray, folds: Folds | None, calibration_folds: int,
            seed: int, grid: dict[str, list[Any]] | None = None,
            params: dict[str, Any] | None = None) -> SVMFit:
    """Tune (when ``folds`` are given), choose the threshold and fit the calibrated SVM.

    ``folds``: the inner folds of this training part, or None: no tuning, ``params`` or the
    defaults, threshold 0. ``grid`` in SVC parameter names (default :data:`SVC_GRID`);
    ``params`` given: no grid search, only the threshold is chosen. ``train`` runs the same
    steps as separate tasks (:mod:`pedcli.gapmodel.tasks`).
    """
    chosen = dict(params) if params is not None else dict(SVC_DEFAULT_PARAMS)
    threshold = 0.0
    front = fit_front(X)
    if folds is not None:
        cands = [chosen] if params is not None else candidates(grid)
        prepared = prepare_folds(front.transform(X), y, folds)
        results = score_points(prepared, len(y), cands)
        best = select([r[0] for r in results])
        chosen, threshold = cands[best], threshold_of(y, results[best][1])
    pipe = fit_calibrated(X, y, chosen, calibration_folds, seed, front)
    return SVMFit(pipeline=pipe, params=chosen, threshold=threshold)
