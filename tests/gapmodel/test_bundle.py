"""The saved gap model: skops round trip, deterministic bytes, refusal of untrusted types."""

from __future__ import annotations

import zipfile
from fractions import Fraction
from typing import Any

import numpy as np
import pandas as pd
import pytest
import skops.io as sio
from sklearn.calibration import CalibratedClassifierCV
from sklearn.impute import SimpleImputer
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pedcli.errors import ModelError
from pedcli.gapmodel.bundle import GapModelBundle, load_bundle, save_bundle
from pedcli.gapmodel.svm import SVC_GRID

FEATURES = ["av_distance_m", "av_speed_mps", "gaze_ratio"]


def _fitted_pipeline(seed: int = 0, class_weight: Any = None) -> Pipeline:
    rng = np.random.default_rng(seed)
    X = pd.DataFrame(rng.normal(size=(120, 3)), columns=FEATURES)
    y = (X.iloc[:, 0] - 0.5 * X.iloc[:, 1] + rng.normal(scale=0.5, size=120)).to_numpy() > 0.3
    pipe = Pipeline([
        ("impute", SimpleImputer(strategy="median")),
        ("scale", StandardScaler()),
        ("clf", CalibratedClassifierCV(SVC(kernel="poly", degree=3, class_weight=class_weight),
                                       method="sigmoid", cv=3, ensemble=False)),
    ])
    return pipe.fit(X, y)


def _bundle(threshold: float = 0.0, class_weight: Any = None) -> GapModelBundle:
    from pedcli.gapmodel.svm import threshold_proba

    pipe = _fitted_pipeline(class_weight=class_weight)
    p_thr = threshold_proba(pipe, threshold)
    assert p_thr is not None  # the signal is strong: the sigmoid increases
    return GapModelBundle(
        pipeline=pipe, feature_names=list(FEATURES),
        protocol={"split": "random", "seed": 0, "test_size": 0.2, "repeats": 1},
        training_summary={"n_rows": 120, "feature_mean": {"gaze_ratio": np.float64(0.1)}},
        pedcli_version="0.1.0", decision_threshold=threshold,
        accept_proba_threshold=p_thr, t_cross_rate_per_s=0.8,
        t_cross_loc_s=0.0, v_start_mean_mps=1.3, v_start_sd_mps=0.2,
        library_versions={"scikit-learn": "1.9"})


@pytest.mark.parametrize("class_weight", SVC_GRID["class_weight"])
def test_every_class_weight_of_the_grid_survives_the_round_trip(tmp_path, class_weight):
    b = _bundle(class_weight=class_weight)
    path = tmp_path / "gap_model.skops"
    save_bundle(b, path)
    loaded = load_bundle(path)  # only skops' defaults and pedcli's trusted types
    svc = loaded.pipeline[-1].calibrated_classifiers_[0].estimator
    assert svc.class_weight == class_weight
    X = np.random.default_rng(1).normal(size=(20, 3))
    np.testing.assert_allclose(loaded.predict_accept_proba(X), b.predict_accept_proba(X))


def test_round_trip_gives_same_probabilities(tmp_path):
    b = _bundle()
    path = tmp_path / "gap_model.skops"
    save_bundle(b, path)
    loaded = load_bundle(path)
    X = np.random.default_rng(1).normal(size=(20, 3))
    np.testing.assert_allclose(loaded.predict_accept_proba(X), b.predict_accept_proba(X))
    assert loaded.feature_names == FEATURES
    assert loaded.protocol == b.protocol
    assert loaded.training_summary["feature_mean"]["gaze_ratio"] == pytest.approx(0.1)
    assert loaded.t_cross_rate_per_s == pytest.approx(0.8)
    assert loaded.v_start_sd_mps == pytest.approx(0.2)
    assert loaded.library_versions == {"scikit-learn": "1.9"}


def test_save_is_byte_identical(tmp_path):
    save_bundle(_bundle(), tmp_path / "a.skops")
    save_bundle(_bundle(), tmp_path / "b.skops")
    assert (tmp_path / "a.skops").read_bytes() == (tmp_path / "b.skops").read_bytes()


def test_nan_gaze_is_imputed_not_a_crash():
    b = _bundle()
    X = np.array([[0.5, -0.2, np.nan], [np.nan, np.nan, np.nan]])
    p = b.predict_accept_proba(X)
    assert p.shape == (2,)
    assert np.all(np.isfinite(p)) and np.all((p >= 0) & (p <= 1))
    assert b.nan_counts(X) == {"av_distance_m": 1, "av_speed_mps": 1, "gaze_ratio": 2}


def test_wrong_shape_is_a_model_error():
    with pytest.raises(ModelError, match="shape"):
        _bundle().predict_accept_proba(np.zeros((4, 5)))


def test_misordered_or_missing_columns_are_refused_not_scored(tmp_path):
    b = _bundle()
    X = pd.DataFrame(np.random.default_rng(2).normal(size=(5, 3)), columns=FEATURES)
    np.testing.assert_allclose(b.predict_accept_proba(X), b.predict_accept_proba(X.to_numpy()))
    with pytest.raises(ModelError, match="another order"):
        b.predict_accept_proba(X[FEATURES[::-1]])
    with pytest.raises(ModelError, match="missing gaze_ratio"):
        b.predict_accept(X[FEATURES[:2]])
    # the pipeline on its own (loaded without pedcli) refuses them too
    path = tmp_path / "m.skops"
    save_bundle(b, path)
    raw = sio.load(path, trusted=sio.get_untrusted_types(file=path))
    assert raw["pipeline"].predict_proba(X).shape == (5, 2)
    with pytest.raises(ValueError, match="feature names"):
        raw["pipeline"].predict_proba(X[FEATURES[::-1]])


@pytest.mark.parametrize("threshold", [-0.5, 0.0, 0.7])
def test_decision_and_probability_rules_agree(threshold):
    """f >= t exactly when Platt P >= P(t): the automaton's rule is the scored rule."""
    from pedcli.gapmodel.svm import decision_values

    b = _bundle(threshold)
    X = np.random.default_rng(3).normal(size=(400, 3)) * 1.5
    by_decision = decision_values(b.pipeline, b.frame(X)) >= threshold
    assert 0 < by_decision.sum() < len(X)
    np.testing.assert_array_equal(b.predict_accept(X), by_decision)
    np.testing.assert_array_equal(b.accepts(b.predict_accept_proba(X)), by_decision)


def test_features_the_caller_cannot_compute_are_refused_at_load(tmp_path):
    path = tmp_path / "m.skops"
    save_bundle(_bundle(), path)
    assert load_bundle(path, computable=[*FEATURES, "wait_time_s"]).feature_names == FEATURES
    with pytest.raises(ModelError, match="uses gaze_ratio, which cannot be computed") as info:
        load_bundle(path, computable=FEATURES[:2])
    assert str(path) in str(info.value)


def test_probabilities_follow_the_signal():
    b = _bundle()
    hi = b.predict_accept_proba(np.array([[2.0, -1.0, 0.0]]))[0]
    lo = b.predict_accept_proba(np.array([[-2.0, 1.0, 0.0]]))[0]
    assert hi > 0.7 > 0.3 > lo


class Evil:
    """A type no pedcli model contains."""

    def __init__(self) -> None:
        self.payload = "rm -rf /"


@pytest.mark.parametrize("intruder", [Evil(), Fraction(1, 3)])
def test_untrusted_type_is_refused(tmp_path, intruder):
    b = _bundle()
    payload = {"format": "pedcli-gap-model", "format_version": 2, "pipeline": b.pipeline,
               "feature_names": FEATURES, "protocol": {}, "training_summary": {"x": intruder},
               "pedcli_version": "0.1.0"}
    path = tmp_path / "evil.skops"
    sio.dump(payload, path)
    with pytest.raises(ModelError, match="does not trust") as info:
        load_bundle(path)
    assert str(path) in str(info.value)


def test_not_a_skops_file_is_refused(tmp_path):
    path = tmp_path / "junk.skops"
    path.write_bytes(b"not a zip at all")
    with pytest.raises(ModelError, match="not a skops"):
        load_bundle(path)
    with pytest.raises(ModelError, match="no such model file"):
        load_bundle(tmp_path / "missing.skops")


def test_skops_file_that_is_not_a_gap_model_is_refused(tmp_path):
    path = tmp_path / "other.skops"
    sio.dump({"hello": [1, 2, 3]}, path)
    with pytest.raises(ModelError, match="not a pedcli gap model"):
        load_bundle(path)


def test_file_holds_no_pickle(tmp_path):
    path = tmp_path / "m.skops"
    save_bundle(_bundle(), path)
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert "schema.json" in names
    assert all(n == "schema.json" or n.endswith(".npy") for n in names)
