"""The fitted cubic-kernel SVM as the cubic polynomial it is: P(accept) for many rows, fast.

A polynomial kernel of degree 3 makes the SVC's decision function a cubic polynomial of the
(imputed, standardised) features ``z`` (d = 7 of them)::

    f(z) = b + sum_i a_i (g <s_i, z> + c)^3
         = w0 + w1 . z + z^T W2 z + T[z, z, z]

with ``w0 = b + c^3 sum a``, ``w1 = 3 c^2 g sum a_i s_i``, ``W2 = 3 c g^2 sum a_i s_i s_i^T``
and ``T = g^3 sum a_i s_i (x) s_i (x) s_i``, from the support vectors ``s_i``, dual
coefficients ``a_i`` and intercept ``b`` of the fitted SVC. Evaluating the 1 + 7 + 49 + 343
coefficients costs a few hundred flops per row instead of one kernel per support vector
(~440 in the default model), so the hybrid automaton's hundreds of thousands of classifier
calls cost ~10x less. The probability is the pipeline's own Platt calibrator applied to f.

:func:`compile_cubic` builds this only for the shape pedcli trains (``Pipeline`` ending in
``CalibratedClassifierCV(SVC(kernel="poly", degree=3), method="sigmoid", ensemble=False)``)
and only if it reproduces ``pipeline.predict_proba`` to 1e-9 on probe rows; otherwise it
returns None and the bundle uses scikit-learn's own ``predict_proba``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

PROBE_ROWS = 256
TOLERANCE = 1e-9


class CubicSVMProba:
    """P(positive class) of a fitted cubic-SVM pipeline from its polynomial coefficients.

    ``transform`` is the pipeline before the classifier (imputer, scaler); ``w0`` scalar,
    ``w1`` (d,), ``W2`` (d, d), ``T`` (d*d, d); ``calibrate`` maps decision values to
    P(classes_[1]); ``positive_is_second`` says whether that is the accepted class.
    """

    def __init__(self, transform: Callable[[np.ndarray], np.ndarray], w0: float,
                 w1: np.ndarray, W2: np.ndarray, T: np.ndarray,
                 calibrate: Callable[[np.ndarray], np.ndarray],
                 positive_is_second: bool) -> None:
        self.transform = transform
        self.w0 = w0
        self.w1 = w1
        self.W2 = W2
        self.T = T
        self.calibrate = calibrate
        self.positive_is_second = positive_is_second

    def decision(self, X: Any) -> np.ndarray:
        """The SVC's decision values f(z) for rows ``X`` (n, d) of raw features -> (n,)."""
        Z = np.asarray(self.transform(X), dtype=np.float64)
        n, d = Z.shape
        ZZ = (Z[:, :, None] * Z[:, None, :]).reshape(n, d * d)
        return self.w0 + Z @ self.w1 + ((Z @ self.W2) * Z).sum(axis=1) + (
            (ZZ @ self.T) * Z).sum(axis=1)

    def __call__(self, X: Any) -> np.ndarray:
        p = np.asarray(self.calibrate(self.decision(X)), dtype=np.float64)
        return p if self.positive_is_second else 1.0 - p


def _parts(pipeline: Any) -> tuple[Any, Any, Any] | None:
    """(preprocessing, SVC, sigmoid calibrator) of a pipeline of the trained shape, or None."""
    try:
        from sklearn.calibration import CalibratedClassifierCV
        from sklearn.pipeline import Pipeline
        from sklearn.svm import SVC
    except ImportError:  # pragma: no cover - scikit-learn is a dependency
        return None
    if not isinstance(pipeline, Pipeline) or len(pipeline.steps) < 2:
        return None
    clf = pipeline.steps[-1][1]
    if not isinstance(clf, CalibratedClassifierCV) or clf.method != "sigmoid":
        return None
    members = getattr(clf, "calibrated_classifiers_", None)
    if not members or len(members) != 1 or len(clf.classes_) != 2:
        return None  # ensemble=True: several SVCs averaged after calibration
    member = members[0]
    svc = getattr(member, "estimator", None)
    calibrators = getattr(member, "calibrators", None)
    if not isinstance(svc, SVC) or svc.kernel != "poly" or svc.degree != 3 \
            or not calibrators or len(calibrators) != 1:
        return None
    return pipeline[:-1], svc, calibrators[0]


def compile_cubic(pipeline: Any, positive_col: int, probe: Any) -> CubicSVMProba | None:
    """The polynomial form of ``pipeline`` if it reproduces ``predict_proba`` on ``probe``.

    ``positive_col`` is the column of ``predict_proba`` that is "accepted"; ``probe``
    (m, d) raw feature rows (NaN allowed; a DataFrame of the fitted column names) on which
    both are compared.
    """
    parts = _parts(pipeline)
    if parts is None:
        return None
    pre, svc, calibrator = parts
    g = float(getattr(svc, "_gamma", svc.gamma))
    c = float(svc.coef0)
    a = np.asarray(svc.dual_coef_, dtype=np.float64)[0]
    S = np.asarray(svc.support_vectors_, dtype=np.float64)
    b = float(np.asarray(svc.intercept_, dtype=np.float64)[0])
    d = S.shape[1]
    w0 = b + c ** 3 * float(a.sum())
    w1 = 3.0 * c * c * g * (S.T @ a)
    W2 = 3.0 * c * g * g * ((S.T * a) @ S)
    T = g ** 3 * np.einsum("i,ij,ik,il->jkl", a, S, S, S).reshape(d * d, d)
    fast = CubicSVMProba(pre.transform, w0, w1, W2, T, calibrator.predict,
                         positive_is_second=positive_col == 1)
    try:
        want = np.asarray(pipeline.predict_proba(probe), dtype=np.float64)[:, positive_col]
        got = fast(probe)
    except (ValueError, TypeError, AttributeError):
        return None
    if got.shape != want.shape or not np.all(np.abs(got - want) <= TOLERANCE):
        return None
    return fast


def probe_rows(training_summary: dict[str, Any], feature_names: list[str],
               n: int = PROBE_ROWS, seed: int = 0) -> np.ndarray:
    """Rows spread like the training features (mean, sd per feature), a few NaN; (n, d)."""
    rng = np.random.default_rng(seed)
    feats = training_summary.get("features", {}) if isinstance(training_summary, dict) else {}
    cols = []
    for name in feature_names:
        f = feats.get(name, {}) if isinstance(feats, dict) else {}
        mean = float(f.get("mean", 0.0) or 0.0)
        sd = float(f.get("sd", 1.0) or 1.0)
        cols.append(mean + 2.0 * sd * rng.standard_normal(n))
    X = np.column_stack(cols) if cols else np.zeros((n, 0))
    X[rng.random(X.shape) < 0.03] = np.nan  # the imputer is part of the pipeline
    return X
