"""The cubic SVM as its polynomial: equal to scikit-learn's predict_proba, or not used."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.calibration import CalibratedClassifierCV
from sklearn.svm import SVC

from pedcli.gapmodel.cubic import compile_cubic, probe_rows
from pedcli.gapmodel.models import make_logreg, make_svm
from pedcli.tables import GAP_FEATURES
from tests.gapmodel.conftest import synthetic_gaps


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    df = synthetic_gaps(n=240, seed=5)
    X = df[list(GAP_FEATURES)].to_numpy(np.float64, copy=True)
    X[::17, 3] = np.nan  # sessions without gaze: imputed inside the pipeline
    return X, df["accepted"].to_numpy(bool)


def _probe(X: np.ndarray) -> np.ndarray:
    summary = {"features": {n: {"mean": float(np.nanmean(X[:, j])),
                                "sd": float(np.nanstd(X[:, j]))}
                            for j, n in enumerate(GAP_FEATURES)}}
    return probe_rows(summary, list(GAP_FEATURES), n=300, seed=1)


@pytest.mark.parametrize("coef0", [1.0, 0.0, 2.5])
def test_polynomial_form_equals_scikit_learn(data, coef0):
    X, y = data
    pipe = make_svm().set_params(clf__estimator__coef0=coef0, clf__estimator__gamma=0.2)
    pipe.fit(X, y)
    col = list(pipe.classes_).index(True)
    fast = compile_cubic(pipe, col, _probe(X))
    assert fast is not None
    rows = _probe(X * 1.3)  # other rows than the probe, NaNs included
    want = pipe.predict_proba(rows)[:, col]
    np.testing.assert_allclose(fast(rows), want, rtol=0, atol=1e-9)
    svc = pipe[-1].calibrated_classifiers_[0].estimator
    np.testing.assert_allclose(fast.decision(rows), svc.decision_function(
        pipe[:-1].transform(rows)), rtol=1e-9, atol=1e-9)
    assert 0.05 < want.mean() < 0.95  # the comparison covers both classes' regions
    # the other column (classes in the other order) is 1 - p
    np.testing.assert_allclose(compile_cubic(pipe, 1 - col, _probe(X))(rows), 1 - want,
                               atol=1e-9)


def test_other_models_are_left_to_scikit_learn(data):
    X, y = data
    probe = _probe(X)
    assert compile_cubic(make_logreg().fit(X, y), 1, probe) is None
    ens = make_svm()
    ens.set_params(clf=CalibratedClassifierCV(SVC(kernel="poly", degree=3), method="sigmoid",
                                              cv=3, ensemble=True))
    assert compile_cubic(ens.fit(X, y), 1, probe) is None  # three SVCs averaged
    quad = make_svm().set_params(clf__estimator__degree=2).fit(X, y)
    assert compile_cubic(quad, 1, probe) is None


def test_a_form_that_disagrees_is_refused(data, monkeypatch):
    X, y = data
    pipe = make_svm().fit(X, y)
    import pedcli.gapmodel.cubic as cubic

    monkeypatch.setattr(cubic, "TOLERANCE", -1.0)  # nothing can agree this well
    assert compile_cubic(pipe, 1, _probe(X)) is None


def test_bundle_uses_the_polynomial_and_gives_scikit_learns_probabilities():
    from pedcli.gapmodel.bundle import load_bundle
    from pedcli.predict.stage import default_model_path

    b = load_bundle(default_model_path())
    rows = probe_rows(b.training_summary, b.feature_names, n=500, seed=9)
    got = b.predict_accept_proba(rows)
    assert b.__dict__["_cubic_form"] is not None
    np.testing.assert_allclose(got, b.pipeline.predict_proba(b.frame(rows))[:, 1], rtol=0,
                               atol=1e-9)
