"""The gap-acceptance classifiers: scikit-learn estimators (clone and get_params work).

All take the feature columns (a DataFrame with the model's feature names, or an array in that
order) with possible NaNs and predict ``True`` = accepted. The pipelines start with a
``SimpleImputer(strategy="median")`` fitted on the training part only (HistGradientBoosting
handles NaN natively, ``cpd`` backs off), so NaN features at prediction time (gaze of sessions
without an eye tracker, for example) are replaced by training medians.

- ``svm``: the paper's model, a cubic-polynomial SVC labelled by its decision function with
  Platt probabilities; tuning, threshold and calibration in :mod:`pedcli.gapmodel.svm`.
- ``logreg``: the paper's logistic-regression baseline (after Yannis et al.): StandardScaler
  + LogisticRegression, unweighted, C = 1; accepted when P > 0.5.
- ``cpd``: the authors' conditional-probability baseline, a joint histogram over expected gap,
  pedestrian speed and wait with Bayes' rule per cell, accepted at P >= 0.5
  (:mod:`pedcli.gapmodel.cpd`).
- ``cpd_nb``: beyond the paper, the per-feature variant: each feature binned into quantile
  bins (``KBinsDiscretizer``, 5 bins) and the conditional distributions P(bin | accepted)
  combined naive-Bayes style (``CategoricalNB``, Laplace smoothing); accepted when P > 0.5.
- ``gb``: beyond the paper, ``HistGradientBoostingClassifier`` (fixed settings, seeded);
  accepted when P > 0.5.
"""

from __future__ import annotations

from sklearn.base import BaseEstimator
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.naive_bayes import CategoricalNB
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import KBinsDiscretizer, StandardScaler

from pedcli.errors import ParameterError
from pedcli.gapmodel.cpd import JointHistogramCPD
from pedcli.gapmodel.svm import calibrated_pipeline
from pedcli.tables import GAP_FEATURES

MODEL_NAMES = ("svm", "logreg", "cpd", "cpd_nb", "gb")
MODEL_LABELS = {
    "svm": "Support Vector Machine (cubic; decision function, Platt probabilities)",
    "logreg": "Logistic Regression",
    "cpd": "Probability Distributions (joint histogram, Bayes' rule)",
    "cpd_nb": "Probability Distributions, per feature (binned naive Bayes; beyond the paper)",
    "gb": "Gradient Boosting (beyond the paper)",
}
# How each model labels a gap (written into the protocol beside Table III).
MODEL_RULES = {
    "svm": "decision value >= t (inner-CV threshold); Platt probabilities for probabilities",
    "logreg": "P(accepted) > 0.5",
    "cpd": "P(accepted | joint cell) >= 0.5, empty cells backed off",
    "cpd_nb": "P(accepted) > 0.5",
    "gb": "P(accepted) > 0.5",
}
# Table III of the paper (30 participants, random 80/20 split); gb was not in the paper.
PAPER_TABLE_III: dict[str, dict[str, float]] = {
    "svm": {"accuracy": 0.88, "precision": 0.75, "recall": 0.73, "f1": 0.74},
    "logreg": {"accuracy": 0.79, "precision": 0.71, "recall": 0.52, "f1": 0.60},
    "cpd": {"accuracy": 0.76, "precision": 0.66, "recall": 0.51, "f1": 0.56},
}

CPD_NB_BINS = 5


def make_svm(calibration_folds: int = 3) -> Pipeline:
    """Cubic SVM with Platt probabilities, untuned defaults (see :mod:`pedcli.gapmodel.svm`)."""
    return calibrated_pipeline(None, calibration_folds)


def make_logreg() -> Pipeline:
    """Logistic regression on standardised features."""
    return Pipeline([
        ("impute", SimpleImputer(strategy="median")),
        ("scale", StandardScaler()),
        ("clf", LogisticRegression(C=1.0, max_iter=1000)),
    ])


def make_cpd(feature_names: list[str] | None = None) -> JointHistogramCPD:
    """The authors' joint-histogram conditional-probability model on ``feature_names``."""
    return JointHistogramCPD(tuple(feature_names or GAP_FEATURES))


def make_cpd_nb(n_bins: int = CPD_NB_BINS) -> Pipeline:
    """Per-feature binned conditional distributions combined naive-Bayes style."""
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


def make_model(name: str, seed: int = 0, calibration_folds: int = 3,
               feature_names: list[str] | None = None) -> BaseEstimator:
    """A fresh, unfitted estimator for ``name`` (one of :data:`MODEL_NAMES`)."""
    if name == "svm":
        return make_svm(calibration_folds)
    if name == "logreg":
        return make_logreg()
    if name == "cpd":
        return make_cpd(feature_names)
    if name == "cpd_nb":
        return make_cpd_nb()
    if name == "gb":
        return make_gb(seed)
    raise ParameterError(f"unknown model {name!r}; choose from {', '.join(MODEL_NAMES)}")


def parse_models(text: str | list[str] | None) -> list[str]:
    """``"svm,logreg"`` -> ["svm", "logreg"], checked; None -> all models."""
    if text is None:
        return list(MODEL_NAMES)
    items = text.split(",") if isinstance(text, str) else list(text)
    names = [s.strip() for s in items]
    if any(not n for n in names) and any(names):
        raise ParameterError(f"--models: an empty name in {','.join(names)!r}")
    names = [n for n in names if n]
    bad = [n for n in names if n not in MODEL_NAMES]
    if bad or not names:
        raise ParameterError(
            f"--models: unknown model(s) {', '.join(bad) or '(none given)'}; "
            f"choose from {', '.join(MODEL_NAMES)}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ParameterError(f"--models: {', '.join(twice)} given twice")
    return names
