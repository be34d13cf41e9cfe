"""Estimators are scikit-learn compatible; protocols keep test data (and participants) apart."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.calibration import CalibratedClassifierCV
from sklearn.svm import SVC

from pedcli.errors import InputError, ParameterError
from pedcli.gapmodel.metrics import aggregate, binary_metrics
from pedcli.gapmodel.models import MODEL_NAMES, make_model, parse_models
from pedcli.gapmodel.protocols import Protocol, fit_model, fit_plan, make_splits, positive_proba
from tests.gapmodel.conftest import synthetic_gaps

FEATS = ["av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
         "cw_distance_m", "ped_speed_mps"]


def _xyg(n=160, participants=4, seed=0):
    df = synthetic_gaps(n, participants, seed)
    return (df[FEATS].to_numpy(float), df["accepted"].to_numpy(bool),
            df["participant_id"].to_numpy())


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_models_clone_and_fit_with_nan(name):
    X, y, _ = _xyg()
    est = make_model(name, seed=1)
    params = est.get_params()
    twin = clone(est)
    assert twin.get_params().keys() == params.keys()
    X = X.copy()
    X[::7, 3] = np.nan  # gaze missing in some rows
    p = positive_proba(twin.fit(X, y), X)
    assert p.shape == (len(y),) and np.all((p >= 0) & (p <= 1))
    assert binary_metrics(y, p)["roc_auc"] > 0.8  # the signal is learnable


def test_svm_is_cubic_with_platt_scaling():
    svm = make_model("svm")
    clf = svm.named_steps["clf"]
    assert isinstance(clf, CalibratedClassifierCV) and clf.method == "sigmoid"
    assert isinstance(clf.estimator, SVC)
    assert clf.estimator.kernel == "poly" and clf.estimator.degree == 3
    assert clf.estimator.probability in (False, "deprecated")  # not SVC(probability=True)


def test_parse_models():
    assert parse_models("svm, cpd") == ["svm", "cpd"]
    assert parse_models(None) == list(MODEL_NAMES)
    with pytest.raises(ParameterError, match=r"unknown model.*tree"):
        parse_models("svm,tree")


def test_random_split_is_stratified_and_seeded():
    _, y, g = _xyg(200)
    splits = make_splits(y, g, Protocol("random", seed=3, test_size=0.2, repeats=3))
    assert len(splits) == 3
    for s in splits:
        assert len(s.test) == 40 and not set(s.train) & set(s.test)
        assert abs(y[s.test].mean() - y.mean()) < 0.03
    again = make_splits(y, g, Protocol("random", seed=3, test_size=0.2, repeats=3))
    assert all(np.array_equal(a.test, b.test) for a, b in zip(splits, again, strict=True))
    assert not np.array_equal(splits[0].test, splits[1].test)


def test_participant_split_keeps_participants_apart():
    _, y, g = _xyg(200, participants=6)
    splits = make_splits(y, g, Protocol("participant", seed=0, folds=3))
    assert len(splits) == 3
    seen = []
    for s in splits:
        assert not set(g[s.train]) & set(g[s.test])
        seen.extend(s.test)
    assert sorted(seen) == list(range(200))  # every gap tested exactly once


def test_participant_split_needs_two_participants():
    _, y, g = _xyg(60, participants=1)
    with pytest.raises(InputError, match="at least 2 participants"):
        make_splits(y, g, Protocol("participant"))


def test_bad_protocol_parameters():
    _, y, g = _xyg(60)
    with pytest.raises(ParameterError, match="--split"):
        make_splits(y, g, Protocol("loso"))
    with pytest.raises(ParameterError, match="--test-size"):
        make_splits(y, g, Protocol("random", test_size=1.5))
    with pytest.raises(ParameterError, match="--repeats"):
        make_splits(y, g, Protocol("random", repeats=0))


def test_fit_plan_shrinks_on_small_parts():
    big = fit_plan(np.r_[np.ones(30, bool), np.zeros(60, bool)], None, tuned=True)
    assert (big.inner_folds, big.calibration_folds, big.tune, big.notes) == (3, 3, True, [])
    small = fit_plan(np.r_[np.ones(6, bool), np.zeros(18, bool)], None, tuned=True)
    assert (small.inner_folds, small.calibration_folds, small.tune) == (2, 2, True)
    assert "2 inner folds" in small.notes[0]
    tiny = fit_plan(np.r_[np.ones(4, bool), np.zeros(18, bool)], None, tuned=True)
    assert not tiny.tune and "too small to tune" in tiny.notes[0]
    one = fit_plan(np.r_[np.ones(30, bool), np.zeros(60, bool)], np.array(["p1"] * 90), True)
    assert not one.tune and "single training participant" in one.notes[0]


def test_grouped_tuning_uses_only_training_participants():
    X, y, g = _xyg(160, participants=4)
    fm = fit_model("svm", X, y, g, seed=0)
    assert fm.plan.tune and fm.plan.inner_folds == 3
    assert set(fm.params) == {"clf__estimator__C", "clf__estimator__gamma",
                              "clf__estimator__coef0"}


def test_aggregate_mean_and_sd():
    rows = [{"accuracy": a, "precision": 0.5, "recall": 0.5, "f1": f, "brier": 0.1,
             "roc_auc": float("nan") if i == 0 else 0.8, "n_test": 10}
            for i, (a, f) in enumerate([(0.8, 0.6), (0.9, 0.8)])]
    agg = aggregate(rows)
    assert agg["f1"] == pytest.approx(0.7)
    assert agg["f1_sd"] == pytest.approx(np.std([0.6, 0.8], ddof=1))
    assert agg["roc_auc"] == pytest.approx(0.8)  # the undefined AUC is left out
    assert agg["n_test"] == 10 and agg["n_evaluations"] == 2
    assert "f1_sd" not in aggregate(rows[:1])


def test_inner_tuning_folds_never_split_a_participant(monkeypatch):
    from pedcli.gapmodel import protocols

    overlaps: list[set[str]] = []

    class SpyGridSearchCV(protocols.GridSearchCV):
        def fit(self, X, y, groups=None, **kw):  # type: ignore[override]
            for tr, te in self.cv.split(X, y, groups):
                overlaps.append(set(groups[tr]) & set(groups[te]))
            return super().fit(X, y, groups=groups, **kw)

    monkeypatch.setattr(protocols, "GridSearchCV", SpyGridSearchCV)
    X, y, g = _xyg(160, participants=5)
    grid = [{"clf__estimator__C": [1.0, 10.0], "clf__estimator__gamma": [0.1],
             "clf__estimator__coef0": [1.0]}]
    fm = protocols.fit_model("svm", X, y, g, seed=0, grid=grid)
    assert len(overlaps) == 3 and all(not o for o in overlaps)
    assert fm.params["clf__estimator__C"] in (1.0, 10.0)
