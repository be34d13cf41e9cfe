"""The gap-acceptance classifiers: scikit-learn Pipelines (clone and get_params work).

All take a float array (n, n_features) with possible NaNs and predict ``True`` = accepted.
Every pipeline starts with a ``SimpleImputer(strategy="median")`` fitted on the training part
only (HistGradientBoosting handles NaN natively and skips it), so NaN features at prediction
time (gaze of sessions without an eye tracker, for example) are replaced by training medians.

- ``svm``: the paper's model. StandardScaler, then a cubic-polynomial SVC,
  ``(gamma <x, x'> + coef0)^3``, with probabilities by Platt scaling
  (``CalibratedClassifierCV(method="sigmoid", ensemble=False)``, 3 calibration folds by
  default, not ``SVC(probability=True)``): Platt's own procedure - the sigmoid is fitted to
  cross-validated decision values and applied to one SVC fitted on the whole training
  part (``ensemble=True`` would keep one SVC per fold and cost 3x at prediction time, where
  the hybrid automaton calls the model hundreds of thousands of times). C, gamma and coef0
  are tuned by inner cross-validation (F1) over :data:`SVM_PARAM_GRID`; the SVC uses
  ``class_weight="balanced"`` (accepted gaps are a minority; the Platt step re-calibrates
  the probabilities on unweighted data).
  Note: on standardised data ``(gamma s + coef0)^3 = coef0^3 (gamma/coef0 s + 1)^3`` so,
  with C free, only gamma/coef0 and ``coef0 = 0`` vs ``> 0`` matter; the grid tunes gamma
  and C at coef0 = 1 and the homogeneous kernel (coef0 = 0) beside.
- ``logreg``: the paper's logistic-regression baseline (after Yannis et al.): StandardScaler
  + LogisticRegression, unweighted, C = 1.
- ``cpd``: the conditional-probability-distribution baseline: each feature binned into
  quantile bins (``KBinsDiscretizer``, 5 bins) and the per-feature conditional distributions
  P(bin | accepted) combined naive-Bayes style (``CategoricalNB``, Laplace smoothing).
- ``gb``: beyond the paper, ``HistGradientBoostingClassifier`` (fixed settings, seeded).

Predicted labels are ``predict`` = probability of acceptance > 0.5, the rule the hybrid
automaton uses.
"""

from __future__ import annotations

from typing import Any

from sklearn.base import BaseEstimator
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.naive_bayes import CategoricalNB
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import KBinsDiscretizer, StandardScaler
from sklearn.svm import SVC

from pedcli.errors import ParameterError

MODEL_NAMES = ("svm", "logreg", "cpd", "gb")
MODEL_LABELS = {
    "svm": "Support Vector Machine (cubic, Platt)",
    "logreg": "Logistic Regression",
    "cpd": "Probability Distributions (binned naive Bayes)",
    "gb": "Gradient Boosting (beyond the paper)",
}
# Table III of the paper (30 participants, random 80/20 split); gb was not in the paper.
PAPER_TABLE_III: dict[str, dict[str, float]] = {
    "svm": {"accuracy": 0.88, "precision": 0.75, "recall": 0.73, "f1": 0.74},
    "logreg": {"accuracy": 0.79, "precision": 0.71, "recall": 0.52, "f1": 0.60},
    "cpd": {"accuracy": 0.76, "precision": 0.66, "recall": 0.51, "f1": 0.56},
}

SVM_STEP = "clf__estimator__"
# Inner-CV grid of the SVM (12 candidates); keys are Pipeline parameter names.
SVM_PARAM_GRID: list[dict[str, list[Any]]] = [
    {f"{SVM_STEP}C": [1.0, 10.0, 100.0], f"{SVM_STEP}gamma": [0.03, 0.1, 0.3],
     f"{SVM_STEP}coef0": [1.0]},
    {f"{SVM_STEP}C": [1.0, 10.0, 100.0], f"{SVM_STEP}gamma": [0.1], f"{SVM_STEP}coef0": [0.0]},
]
# Used when a training part is too small to tune (a warning says so).
SVM_DEFAULT_PARAMS: dict[str, Any] = {f"{SVM_STEP}C": 10.0, f"{SVM_STEP}gamma": 0.1,
                                      f"{SVM_STEP}coef0": 1.0}
SVM_MAX_ITER = 200_000  # libsvm iterations; a cap so a bad grid point cannot hang a run
CPD_BINS = 5


def make_svm(calibration_folds: int = 3) -> Pipeline:
    """Cubic SVM with Platt probabilities (untuned defaults: :data:`SVM_DEFAULT_PARAMS`)."""
    svc = SVC(kernel="poly", degree=3, C=10.0, gamma=0.1, coef0=1.0,
              class_weight="balanced", max_iter=SVM_MAX_ITER)
    return Pipeline([
        ("impute", SimpleImputer(strategy="median")),
        ("scale", StandardScaler()),
        ("clf", CalibratedClassifierCV(svc, method="sigmoid", cv=calibration_folds,
                                       ensemble=False)),
    ])


def make_logreg() -> Pipeline:
    """Logistic regression on standardised features."""
    return Pipeline([
        ("impute", SimpleImputer(strategy="median")),
        ("scale", StandardScaler()),
        ("clf", LogisticRegression(C=1.0, max_iter=1000)),
    ])


def make_cpd(n_bins: int = CPD_BINS) -> Pipeline:
    """Binned conditional distributions combined naive-Bayes style."""
    return Pipeline([
        ("impute", SimpleImputer(strategy="median")),
        ("bin", KBinsDiscretizer(n_bins=n_bins, encode="ordinal", strategy="quantile",
                                 quantile_method="averaged_inverted_cdf",
                                 random_state=0)),
        ("clf", CategoricalNB(alpha=1.0, min_categories=n_bins)),
    ])


def make_gb(seed: int = 0) -> HistGradientBoostingClassifier:
    """Histogram gradient boosting, fixed settings (NaN handled natively)."""
    return HistGradientBoostingClassifier(
        learning_rate=0.05, max_iter=200, max_leaf_nodes=15, min_samples_leaf=10,
        l2_regularization=0.0, early_stopping=False, random_state=seed)


def make_model(name: str, seed: int = 0, calibration_folds: int = 3) -> BaseEstimator:
    """A fresh, unfitted estimator for ``name`` (one of :data:`MODEL_NAMES`)."""
    if name == "svm":
        return make_svm(calibration_folds)
    if name == "logreg":
        return make_logreg()
    if name == "cpd":
        return make_cpd()
    if name == "gb":
        return make_gb(seed)
    raise ParameterError(f"unknown model {name!r}; choose from {', '.join(MODEL_NAMES)}")


def param_grid(name: str) -> list[dict[str, list[Any]]] | None:
    """The inner-CV tuning grid of a model, or None when it has fixed settings."""
    return SVM_PARAM_GRID if name == "svm" else None


def parse_models(text: str | list[str] | None) -> list[str]:
    """``"svm,logreg"`` -> ["svm", "logreg"], checked; None -> all models."""
    if text is None:
        return list(MODEL_NAMES)
    items = text.split(",") if isinstance(text, str) else list(text)
    names = [s.strip() for s in items if s.strip()]
    bad = [n for n in names if n not in MODEL_NAMES]
    if bad or not names:
        raise ParameterError(
            f"--models: unknown model(s) {', '.join(bad) or '(none given)'}; "
            f"choose from {', '.join(MODEL_NAMES)}")
    return list(dict.fromkeys(names))


def short_params(params: dict[str, Any]) -> dict[str, Any]:
    """Pipeline parameter names without their step prefix (``clf__estimator__C`` -> ``C``)."""
    return {k.rsplit("__", 1)[-1]: v for k, v in params.items()}
