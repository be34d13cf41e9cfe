"""Estimators are scikit-learn compatible; protocols keep test data (and participants) apart."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.calibration import CalibratedClassifierCV
from sklearn.svm import SVC

from pedcli.errors import InputError, ParameterError
from pedcli.gapmodel.metrics import aggregate, binary_metrics
from pedcli.gapmodel.models import MODEL_NAMES, make_model, parse_models
from pedcli.gapmodel.protocols import (
    Protocol,
    fit_model,
    fit_plan,
    folds_made,
    make_splits,
    positive_proba,
)
from tests.gapmodel.conftest import synthetic_gaps

FEATS = ["av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
         "cw_distance_m", "ped_speed_mps"]


def _xyg(n=160, participants=4, seed=0):
    df = synthetic_gaps(n, participants, seed)
    return (df[FEATS].astype(float), df["accepted"].to_numpy(bool),
            df["participant_id"].to_numpy())


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_models_clone_and_fit_with_nan(name):
    X, y, _ = _xyg()
    est = make_model(name, seed=1)
    params = est.get_params()
    twin = clone(est)
    assert twin.get_params().keys() == params.keys()
    X = X.copy()
    X.iloc[::7, 3] = np.nan  # gaze missing in some rows
    fitted = twin.fit(X, y)
    p = positive_proba(fitted, X)
    assert p.shape == (len(y),) and np.all((p >= 0) & (p <= 1))
    m = binary_metrics(y, fitted.predict(X), p)
    assert m["roc_auc"] > 0.8 and m["f1"] > 0.5  # the signal is learnable


def test_best_f1_threshold_maximises_f1_nearest_zero():
    from pedcli.gapmodel.svm import best_f1_threshold

    y = np.array([0, 0, 0, 1, 0, 1, 1], bool)
    scores = np.array([-3.0, -2.0, -1.5, -1.0, -0.5, 0.5, 1.0])
    assert best_f1_threshold(y, scores) == -1.0  # F1 0.86 (4 predicted, 3 right)
    # F1 2/3 at t = 2 (one of one predicted) and at t = -3 (all predicted): nearest 0 wins
    y2 = np.array([1, 0, 0, 1], bool)
    assert best_f1_threshold(y2, np.array([-3.0, -1.0, 1.0, 2.0])) == 2.0


def test_cpd_is_a_joint_histogram_with_bayes_rule_and_back_off():
    from pedcli.gapmodel.cpd import JointHistogramCPD

    names = ["av_distance_m", "av_speed_mps", "wait_time_s", "ped_speed_mps"]
    # expected gap 2.2 s (bin 5), speed 0.1 (bin 1), wait 3.5 s (bin 4): 3 of 4 accepted
    rows = [[22.0, 10.0, 3.5, 0.1]] * 4 + [[60.0, 10.0, 20.0, 1.0]] * 2
    X = pd.DataFrame(rows, columns=names)
    y = np.array([1, 1, 1, 0, 0, 0], bool)
    m = JointHistogramCPD(names).fit(X, y)
    test = pd.DataFrame([
        [21.0, 10.0, 3.1, 0.15],   # same cell: 3/4
        [22.0, 10.0, 9.0, 0.1],    # empty full cell -> (gap, speed) cell: 3/4
        [22.0, 10.0, 9.0, 2.0],    # empty (gap, speed) -> (gap) cell: 3/4
        [90.0, 10.0, 1.0, 0.1],    # gap 9 s never seen -> prior 3/6
        [60.0, np.nan, 20.0, 1.0],  # no expected gap -> prior
        [60.0, 10.0, 20.0, 1.0],   # 0/2
    ], columns=names)
    np.testing.assert_allclose(m.predict_proba(test)[:, 1], [0.75, 0.75, 0.75, 0.5, 0.5, 0.0])
    np.testing.assert_array_equal(m.predict(test), [True, True, True, True, True, False])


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
    for twice in ("logreg,logreg", "logreg, logreg", ["svm", "cpd", "svm"]):
        with pytest.raises(ParameterError, match="given twice"):
            parse_models(twice)
    with pytest.raises(ParameterError, match="an empty name"):
        parse_models("logreg,,")
    with pytest.raises(ParameterError, match="none given"):
        parse_models("")


def test_random_split_is_stratified_and_seeded():
    _, y, _ = _xyg(200)
    splits = make_splits(y, None, Protocol("random", seed=3, test_size=0.2, repeats=3))
    assert len(splits) == 3
    for s in splits:
        assert len(s.test) == 40 and not set(s.train) & set(s.test)
        assert abs(y[s.test].mean() - y.mean()) < 0.03
    again = make_splits(y, None, Protocol("random", seed=3, test_size=0.2, repeats=3))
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


def test_description_names_the_folds_made_not_the_folds_asked():
    _, y, g = _xyg(200, participants=3)
    protocol = Protocol("participant", seed=0, folds=5, repeats=2)
    splits = make_splits(y, g, protocol)
    assert len(splits) == 6 and folds_made(splits) == 3
    text = protocol.describe(folds_made(splits))
    assert text.startswith("participant-grouped 3-fold (no participant in train and test; "
                           "--folds 5, the table has 3 participants)")
    assert protocol.describe(5) == protocol.describe()
    assert "5-fold" in protocol.describe()
    assert folds_made(make_splits(y, None, Protocol("random", repeats=2))) is None


def test_random_split_keeps_copies_of_a_gap_together():
    _, y, _ = _xyg(200)
    copies = np.r_[np.arange(200), np.arange(0, 200, 3)]  # every third gap twice
    yy = y[copies]
    for s in make_splits(yy, copies, Protocol("random", seed=0, repeats=5)):
        assert not set(copies[s.train]) & set(copies[s.test])
        assert 0.17 < len(s.test) / len(yy) < 0.23


def test_crossing_split_keeps_crossings_apart():
    _, y, g = _xyg(200, participants=2)
    crossing = np.array([f"{p}|s|{i // 10}" for i, p in enumerate(g)])
    splits = make_splits(y, crossing, Protocol("crossing", seed=0, folds=5))
    assert len(splits) == 5
    for s in splits:
        assert not set(crossing[s.train]) & set(crossing[s.test])
    assert "crossing-grouped 5-fold" in Protocol("crossing").describe()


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
    assert not one.tune and "single training group" in one.notes[0]


def test_grouped_tuning_uses_only_training_participants():
    X, y, g = _xyg(160, participants=4)
    fm = fit_model("svm", X, y, g, seed=0)
    assert fm.plan.tune and fm.plan.inner_folds == 3
    assert set(fm.params) == {"C", "gamma", "class_weight"}
    assert fm.svm is not None and np.isfinite(fm.svm.threshold)
    # labels follow the decision rule, not Platt's P > 0.5
    f = fm.svm.decision(X)
    np.testing.assert_array_equal(fm.predict(X), f >= fm.svm.threshold)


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
    from pedcli.gapmodel import protocols, svm

    overlaps: list[set[str]] = []
    real = svm.score_points

    def spy(folds, n, points):
        for fold in folds:
            overlaps.append(set(g[fold.train]) & set(g[fold.test]))
        return real(folds, n, points)

    monkeypatch.setattr(svm, "score_points", spy)
    X, y, g = _xyg(160, participants=5)
    fm = protocols.fit_model("svm", X, y, g, seed=0, grid={"C": [1.0, 10.0], "gamma": [0.1]})
    assert len(overlaps) == 3 and all(not o for o in overlaps)
    assert fm.params["C"] in (1.0, 10.0)


def test_precomputed_scoring_equals_cross_val_predict_of_the_svc():
    """score_points (one kernel per fold and gamma) gives the decision values of the SVC."""
    from sklearn.metrics import f1_score
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    from pedcli.gapmodel import svm

    X, y, _ = _xyg(160)
    Z = svm.fit_front(X).transform(X)
    folds = list(StratifiedKFold(3, shuffle=True, random_state=1).split(Z, y))
    points = svm.candidates({"C": [0.1, 10.0], "gamma": ["scale", 0.3],
                             "class_weight": [None, "balanced"]})
    got = svm.score_points(svm.prepare_folds(Z, y, folds), len(y), points)
    for p, (f1, oof) in zip(points, got, strict=True):
        ref = cross_val_predict(svm.make_svc(p), Z, y, cv=folds, method="decision_function")
        np.testing.assert_allclose(oof, ref, rtol=0, atol=1e-7)
        want = np.mean([f1_score(y[te], ref[te] > 0, zero_division=0) for _, te in folds])
        assert f1 == pytest.approx(want)


def _scored(points, folds, n, direct):
    import warnings

    from pedcli.gapmodel import svm

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = svm.score_points(folds, n, points, direct=direct)
    return got, [(w.category.__name__, str(w.message)) for w in caught]


def test_direct_libsvm_fits_give_the_bits_of_svc_fit(monkeypatch):
    """The inner-CV fits without SVC.fit's validation (libsvm called as SVC.fit calls it)
    give the same F1 and out-of-fold decision values, bit for bit, for every point of the
    grid, the same warnings (libsvm's iteration cap) and NaN where SVC.fit fails."""
    from sklearn.model_selection import StratifiedKFold

    from pedcli.gapmodel import svm

    X, y, _ = _xyg(160)
    Z = svm.fit_front(X).transform(X)
    folds = svm.prepare_folds(Z, y, list(StratifiedKFold(3, shuffle=True,
                                                         random_state=1).split(Z, y)))
    points = svm.candidates()
    assert len(points) == 48
    state = np.random.get_state()
    plain, warned_plain = _scored(points, folds, len(y), direct=False)
    after_plain = np.random.get_state()
    np.random.set_state(state)
    direct, warned_direct = _scored(points, folds, len(y), direct=True)
    # the global NumPy seed SVC.fit draws from is drawn alike
    assert np.array_equal(np.random.get_state()[1], after_plain[1])
    assert warned_plain == warned_direct
    for (f1_a, oof_a), (f1_b, oof_b) in zip(plain, direct, strict=True):
        assert f1_a == f1_b and 0.0 <= f1_a <= 1.0
        assert oof_a is not None and oof_b is not None and np.array_equal(oof_a, oof_b)
    assert len({f for f, _ in direct}) > 5  # the points differ: a real comparison
    # libsvm stopped at its cap: the same warning from both paths
    monkeypatch.setattr(svm, "SVM_MAX_ITER", 3)
    capped_plain, warned_plain = _scored(points[-4:], folds, len(y), direct=False)
    capped_direct, warned_direct = _scored(points[-4:], folds, len(y), direct=True)
    assert warned_plain and warned_plain == warned_direct
    assert all("Solver terminated early (max_iter=3)" in m for _, m in warned_direct)
    for (f1_a, oof_a), (f1_b, oof_b) in zip(capped_plain, capped_direct, strict=True):
        assert f1_a == f1_b and np.array_equal(oof_a, oof_b)
    # a fold with one class: SVC.fit raises, both score NaN
    one = [svm.InnerFold(f.train, f.test, np.zeros_like(f.y_train), f.y_test, f.Z_train,
                         f.Z_test) for f in folds]
    for direct_ in (False, True):
        (f1, oof), = svm.score_points(one, len(y), points[:1], direct=direct_)
        assert np.isnan(f1) and oof is None


def test_grid_search_chooses_as_gridsearchcv_does():
    """The per-point scoring (what train runs as tasks) picks GridSearchCV's point."""
    from sklearn.model_selection import GridSearchCV, StratifiedKFold

    from pedcli.gapmodel import svm

    X, y, _ = _xyg(160)
    grid = {"C": [0.3, 3.0, 30.0], "gamma": ["scale", 0.3], "class_weight": [None, "balanced"]}
    folds = list(StratifiedKFold(3, shuffle=True, random_state=4).split(X, y))
    fit = svm.fit_svm(X, y, folds, 3, seed=0, grid=grid)
    Z = svm.fit_front(X).transform(X)  # the preprocessing is fitted once per training part
    ref = GridSearchCV(svm.make_svc(), grid, scoring="f1", cv=folds).fit(Z, y)
    assert fit.params == {**svm.SVC_DEFAULT_PARAMS, **ref.best_params_}


def test_direct_libsvm_falls_back_to_svc_fit_when_the_private_binding_changes(monkeypatch):
    """scikit-learn's libsvm binding is private: one that takes other arguments (TypeError)
    or returns other values makes the fit go through SVC.fit, with the same results."""
    from sklearn.model_selection import StratifiedKFold

    from pedcli.gapmodel import svm

    X, y, _ = _xyg(120)
    Z = svm.fit_front(X).transform(X)
    folds = svm.prepare_folds(Z, y, list(StratifiedKFold(3, shuffle=True,
                                                         random_state=2).split(Z, y)))
    points = svm.candidates()[:6]
    plain, _ = _scored(points, folds, len(y), direct=False)

    def takes_other_arguments(*args, **kwargs):
        raise TypeError("fit() got an unexpected keyword argument 'svm_type'")

    for fake in (takes_other_arguments, lambda *a, **k: (1, 2, 3)):
        # a stand-in for pedcli's reference only: SVC.fit keeps the real binding
        binding = SimpleNamespace(fit=fake, set_verbosity_wrap=lambda verbose: None)
        monkeypatch.setattr(svm, "_libsvm", binding)
        got, _ = _scored(points, folds, len(y), direct=True)
        for (f1_a, oof_a), (f1_b, oof_b) in zip(plain, got, strict=True):
            assert f1_a == f1_b and np.array_equal(oof_a, oof_b)
