"""The train stage end to end on small synthetic tables (both protocols) and on the VR table."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli.errors import InputError
from pedcli.gapmodel.bundle import load_bundle
from pedcli.gapmodel.stage import TrainConfig, TrainResult, train
from pedcli.provenance import file_sha256
from pedcli.results import ClassifierMetrics, FeatureRanking
from pedcli.tables import GAP_FEATURES
from tests.gapmodel.conftest import VAVI, synthetic_gaps

OUTPUTS = ["classifier_metrics.json", "classifier_metrics.csv", "classifier_metrics.md",
           "feature_ranking.csv", "feature_ranking.json", "reliability_diagram.png",
           "gap_model.skops", "params.json"]
KEYS = {"accuracy", "precision", "recall", "f1", "brier", "roc_auc", "n_test"}
# A 2-point grid keeps these tests fast; the default grid runs in the tiny and the VR tests.
SMALL_GRID = {"C": [1.0, 10.0], "gamma": [0.1]}


def fit(gaps, out, **options) -> TrainResult:
    """``train`` with a :class:`TrainConfig` of these options."""
    return train(TrainConfig(gaps, out, **options))


def test_random_protocol_outputs(gaps_csv, tmp_path):
    out = tmp_path / "model"
    res = fit(gaps_csv, out, split="random", seed=1, repeats=2, models="svm,logreg,cpd",
                svm_grid=SMALL_GRID)
    # same inputs and seed: byte-identical outputs
    fit(gaps_csv, tmp_path / "again", split="random", seed=1, repeats=2,
          models="svm,logreg,cpd", svm_grid=SMALL_GRID)
    for name in OUTPUTS:
        assert (out / name).read_bytes() == (tmp_path / "again" / name).read_bytes(), name
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    m = json.loads((out / "classifier_metrics.json").read_text())
    # written through the typed result files, and their schemas accept them
    typed = ClassifierMetrics.load(out / "classifier_metrics.json")
    assert typed.models == m["models"] and set(typed.extra) == {"per_evaluation",
                                                                "paper_table_iii"}
    assert [r["feature"] for r in FeatureRanking.load(out / "feature_ranking.json").features] \
        == list(pd.read_csv(out / "feature_ranking.csv")["feature"])
    assert m["protocol"]["split"] == "random" and m["protocol"]["test_size"] == 0.2
    assert m["protocol"]["n_evaluations"] == 2
    assert set(m["models"]) == {"svm", "logreg", "cpd"}
    for vals in m["models"].values():
        assert set(vals) >= KEYS and "f1_sd" in vals
        assert vals["n_test"] == 32
    # the signal is strong: the SVM learns it
    assert m["models"]["svm"]["f1"] > 0.7 and m["models"]["svm"]["roc_auc"] > 0.9
    csv = pd.read_csv(out / "classifier_metrics.csv")
    assert list(csv["model"]) == ["svm", "logreg", "cpd"]
    assert csv.loc[0, "paper_f1"] == 0.74 and "protocol" in csv.columns
    rank = pd.read_csv(out / "feature_ranking.csv")
    assert sorted(rank["feature"]) == sorted(GAP_FEATURES)
    assert list(rank["rank"]) == list(range(1, 8))
    # time to arrival (av distance / av speed) carries the signal, gaze ratio is noise
    top2 = set(rank["feature"][:3])
    assert "av_distance_m" in top2
    assert rank.set_index("feature").loc["gaze_ratio", "f1_drop"] < 0.05
    assert rank["f1_drop"].is_monotonic_decreasing
    b = load_bundle(out / "gap_model.skops")
    assert b.feature_names == list(GAP_FEATURES)
    assert b.protocol["split"] == "random"
    assert b.training_summary["n_rows"] == 160
    assert b.t_cross_rate_per_s is None and b.v_start_mean_mps is None
    assert set(res.svm_params) == {"C", "gamma", "class_weight"}
    # the saved model decides by the rule Table III scored
    assert b.decision_threshold == m["protocol"]["svm_threshold_final"]
    assert 0 < b.accept_proba_threshold < 1
    assert "decision value >= t" in m["protocol"]["rule"]
    assert m["protocol"]["rules"]["cpd"].startswith("P(accepted | joint cell) >= 0.5")
    assert any("t_cross" in w for w in res.warnings)


def test_participant_protocol(gaps_csv, tmp_path):
    out = tmp_path / "model"
    res = fit(gaps_csv, out, split="participant", folds=4, models="svm,gb",
                rank_features=False, svm_grid=SMALL_GRID)
    p = res.protocol
    assert p["split"] == "participant" and p["grouped_by"] == "participant_id"
    json.loads((out / "classifier_metrics.json").read_text())  # valid JSON, NaN as null
    assert (out / "gap_model.skops").is_file() and not (out / "feature_ranking.csv").exists()
    assert p["folds"] == 4 and p["n_evaluations"] == 4
    assert "StratifiedGroupKFold" in p["inner_cv"]
    assert res.metrics["svm"]["n_test"] == 40  # 160 gaps, 4 participants of 40
    assert res.metrics["svm"]["f1"] > 0.6
    assert "f1_sd" in res.metrics["svm"]
    assert len(p["svm_params_per_evaluation"]) == 4


def test_crossing_protocol_groups_participant_session_crossing(tmp_path):
    df = synthetic_gaps(160, participants=4)
    df["crossing_id"] = np.arange(160) // 8 % 5 + 1  # 5 crossings per participant
    df.to_csv(tmp_path / "g.csv", index=False)
    res = fit(tmp_path / "g.csv", tmp_path / "m", split="crossing", models="svm,cpd",
                rank_features=False, svm_grid=SMALL_GRID)
    p = res.protocol
    assert p["split"] == "crossing" and p["n_evaluations"] == 5
    assert p["grouped_by"] == "participant_id + session_id + crossing_id"
    assert res.metrics["svm"]["f1"] > 0.6
    df.drop(columns="crossing_id").to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match="--split crossing needs a crossing_id"):
        fit(tmp_path / "g.csv", tmp_path / "m2", split="crossing")


def test_duplicated_rows_are_reported_and_never_straddle_a_split(tmp_path):
    df = synthetic_gaps(120)
    df = pd.concat([df, df.iloc[:30]], ignore_index=True)
    df.to_csv(tmp_path / "g.csv", index=False)
    res = fit(tmp_path / "g.csv", tmp_path / "m", models="svm", repeats=2,
                rank_features=False, svm_grid=SMALL_GRID)
    assert any("30 of 150 gaps repeat an earlier row" in w for w in res.warnings)
    assert res.protocol["n_duplicated_rows"] == 30
    assert "duplicated rows" in res.protocol["grouped_by"]


def test_feature_predict_cannot_compute_is_named(tmp_path):
    df = synthetic_gaps(120)
    df["expected_gap_s"] = df["av_distance_m"] / df["av_speed_mps"]
    df.to_csv(tmp_path / "g.csv", index=False)
    res = fit(tmp_path / "g.csv", tmp_path / "m", models="svm", rank_features=False,
                features=["expected_gap_s", "cw_distance_m"], svm_grid=SMALL_GRID)
    assert any("expected_gap_s are not Table II features" in w for w in res.warnings)
    from pedcli.errors import ModelError
    from pedcli.predict.stage import load_gap_model

    with pytest.raises(ModelError, match="uses expected_gap_s, which cannot be computed"):
        load_gap_model(tmp_path / "m" / "gap_model.skops")


def test_tiny_table_one_participant_trains_with_notes(tmp_path):
    df = synthetic_gaps(30, participants=1, seed=3, accept_share=8 / 30)
    assert df["accepted"].sum() == 8
    df.to_csv(tmp_path / "tiny.csv", index=False)
    res = fit(tmp_path / "tiny.csv", tmp_path / "m", split="random", seed=0)
    assert (tmp_path / "m" / "gap_model.skops").is_file()
    assert any("small" in w for w in res.warnings)
    assert res.metrics["svm"]["n_test"] == 6
    with pytest.raises(InputError, match="at least 2 participants"):
        fit(tmp_path / "tiny.csv", tmp_path / "m2", split="participant")
    assert not (tmp_path / "m2").exists() or not any((tmp_path / "m2").iterdir())


def test_t_cross_and_v_start_are_fitted(tmp_path):
    rng = np.random.default_rng(0)
    df = synthetic_gaps(120)
    acc = df["accepted"].to_numpy()
    delays = rng.exponential(0.8, len(df))
    df["crossing_delay_s"] = np.where(acc, delays, np.nan)
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp_path / "gaps.parquet")
    speeds = rng.normal(1.4, 0.25, int(acc.sum()))
    pq.write_table(pa.table({"start_speed_mps": speeds}), tmp_path / "crossings.parquet")
    res = fit(tmp_path / "gaps.parquet", tmp_path / "m", models="svm", rank_features=False,
                svm_grid=SMALL_GRID)
    b = load_bundle(tmp_path / "m" / "gap_model.skops")
    assert b.t_cross_rate_per_s == pytest.approx(1.0 / delays[acc].mean())
    assert b.t_cross_loc_s == 0.0
    assert b.v_start_mean_mps == pytest.approx(speeds.mean())
    assert b.v_start_sd_mps == pytest.approx(speeds.std(ddof=1))
    assert b.training_summary["v_start"]["source"].endswith("crossings.parquet")
    assert not (tmp_path / "m" / "feature_ranking.csv").exists()
    assert res.ranking == []


def test_nan_gaze_in_training_is_imputed_and_reported(tmp_path):
    df = synthetic_gaps(120)
    df.loc[df.index[::4], "gaze_ratio"] = np.nan
    df.to_csv(tmp_path / "g.csv", index=False)
    res = fit(tmp_path / "g.csv", tmp_path / "m", models="svm", rank_features=False,
                svm_grid=SMALL_GRID)
    assert any("30 of 120 gaps have no gaze_ratio" in w for w in res.warnings)
    b = load_bundle(tmp_path / "m" / "gap_model.skops")
    X = np.array([[40.0, 10.0, 3.0, np.nan, 1.0, 0.5, 0.3]])
    assert np.isfinite(b.predict_accept_proba(X)).all()


def test_failed_run_keeps_previous_outputs(gaps_csv, tmp_path):
    out = tmp_path / "m"
    out.mkdir()
    (out / "classifier_metrics.json").write_text("old")
    with pytest.raises(InputError):
        fit(tmp_path / "missing.csv", out)
    assert (out / "classifier_metrics.json").read_text() == "old"


def test_vavi_random_split(shared_data, tmp_path):
    # 12 of the 56 grid points (every dimension varied) keep the suite short
    grid = {"C": [1.0, 10.0, 100.0], "gamma": ["scale", 0.03], "class_weight": [None, "balanced"]}
    res = fit(shared_data / VAVI, tmp_path / "m", split="random", seed=0,
                models="svm,logreg,cpd", rank_features=False, svm_grid=grid)
    svm, lr, cpd = res.metrics["svm"], res.metrics["logreg"], res.metrics["cpd"]
    assert svm["n_test"] == 188
    assert svm["roc_auc"] > 0.85
    assert svm["f1"] > lr["f1"] and svm["f1"] > cpd["f1"]
    assert 0.4 < svm["f1"] < 0.9


def test_vavi_causal_wait(shared_data, tmp_path):
    res = fit(shared_data / VAVI, tmp_path / "m", split="random", seed=0, models="svm",
                rank_features=False, causal_wait=True, svm_grid=SMALL_GRID)
    assert res.protocol["wait_time_s"].startswith("causal")
    summary = res.bundle.training_summary["features"]["wait_time_s"]
    released = pd.read_csv(shared_data / VAVI)["wait_time_s"]
    assert summary["mean"] < released.mean()  # the wait stops at the gap start
    synthetic_gaps(40).to_csv(tmp_path / "g.csv", index=False)
    with pytest.raises(InputError, match=r"--causal-wait: .*actual_gap_s"):
        fit(tmp_path / "g.csv", tmp_path / "m2", causal_wait=True)


def test_workers_give_the_outputs_of_one_worker(gaps_csv, tmp_path):
    kw = {"split": "random", "seed": 2, "repeats": 2, "models": "svm,logreg,cpd",
          "svm_grid": {"C": [1.0, 10.0], "gamma": [0.1, "scale"]}}
    one = fit(gaps_csv, tmp_path / "one", **kw)
    two = fit(gaps_csv, tmp_path / "two", workers=2, **kw)
    for name in ["classifier_metrics.json", "classifier_metrics.csv", "feature_ranking.json",
                 "gap_model.skops"]:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()
    assert one.warnings == two.warnings


def test_direct_libsvm_gives_the_outputs_of_svc_fit(gaps_csv, tmp_path, monkeypatch):
    """train's outputs (metrics, ranking with its drop-column refits, the model file) are
    byte-identical whether the inner-CV fits call libsvm directly or through SVC.fit."""
    from pedcli.gapmodel import svm

    kw = {"split": "random", "seed": 3, "repeats": 2, "models": "svm,logreg"}
    fast = fit(gaps_csv, tmp_path / "direct", **kw)
    monkeypatch.setattr(svm, "DIRECT_LIBSVM", False)
    plain = fit(gaps_csv, tmp_path / "plain", **kw)
    for name in ["classifier_metrics.json", "classifier_metrics.csv", "feature_ranking.json",
                 "gap_model.skops", "params.json"]:
        assert (tmp_path / "direct" / name).read_bytes() == \
            (tmp_path / "plain" / name).read_bytes(), name
    assert fast.warnings == plain.warnings and fast.ranking


def test_the_wait_column_and_merged_bins_are_named(tmp_path):
    """The Table III caption says which wait column was used; scikit-learn's numbered
    'feature 2' warning about merged quantile bins names the column instead."""
    gaps = synthetic_gaps(seed=3)
    gaps.loc[gaps.index[: len(gaps) // 2], "wait_time_s"] = 0.0  # ties: quantile edges meet
    path = tmp_path / "gaps.csv"
    gaps.to_csv(path, index=False)
    res = fit(path, tmp_path / "model", split="random", seed=0, models="cpd_nb,logreg")
    md = (tmp_path / "model" / "classifier_metrics.md").read_text()
    assert "wait: wait_time_s as given;" in md
    notes = json.loads((tmp_path / "model" / "params.json").read_text())["notes"]
    assert any("quantile bins of wait_time_s that coincide" in n for n in notes), notes
    assert not any("in feature" in n for n in notes), notes
    assert res.protocol["wait_time_s"] == "wait_time_s as given"


@pytest.mark.parametrize("split", ["random", "participant"])
def test_no_model_writes_every_other_file_byte_identical(gaps_csv, tmp_path, split):
    """``save_model=False`` (``--no-model``): no final SVM (neither tuned nor fitted) and no
    gap_model.skops; Table III, Table IV and the figure are the bytes of a run with the
    model, the protocol differs only in the final SVM's parameters and threshold (null);
    params.json says so."""
    opts = {"split": split, "seed": 3, "repeats": 2, "folds": 3, "svm_grid": SMALL_GRID,
            "rank_features": split == "random"}
    full = fit(gaps_csv, tmp_path / "full", **opts)
    bare = fit(gaps_csv, tmp_path / "bare", save_model=False, **opts)
    assert not (tmp_path / "bare" / "gap_model.skops").exists() and bare.bundle is None
    assert bare.files == [f for f in full.files if f != "gap_model.skops"]
    with_protocol = ("classifier_metrics.json", "feature_ranking.json")
    for name in bare.files:
        if name not in ("params.json", *with_protocol):
            assert (tmp_path / "bare" / name).read_bytes() == \
                (tmp_path / "full" / name).read_bytes(), name
    for name in set(with_protocol) & set(bare.files):
        m_full, m_bare = (json.loads((tmp_path / d / name).read_text())
                          for d in ("full", "bare"))
        assert m_bare["protocol"].pop("svm_params_final") is None
        assert m_bare["protocol"].pop("svm_threshold_final") is None
        assert m_full["protocol"].pop("svm_threshold_final") == full.bundle.decision_threshold
        assert m_full["protocol"].pop("svm_params_final") == full.svm_params
        assert m_bare == m_full, name
    assert bare.svm_params == {}
    p_full, p_bare = (json.loads((tmp_path / d / "params.json").read_text())
                      for d in ("full", "bare"))
    assert p_bare.pop("save_model") is False and "save_model" not in p_full
    assert p_full.pop("model_sha256") == file_sha256(tmp_path / "full" / "gap_model.skops")
    # the model's own notes (no t_cross / v_start distribution) go with the model
    assert [n for n in p_full.pop("notes") if "t_cross" not in n and "v_start" not in n] \
        == p_bare.pop("notes")
    assert p_bare == p_full


def test_no_model_replaces_an_earlier_model_file(gaps_csv, tmp_path):
    """A run without a model in the folder of a run with one leaves no stale model."""
    out = tmp_path / "model"
    opts = {"split": "random", "seed": 1, "svm_grid": SMALL_GRID, "rank_features": False,
            "models": "svm"}
    fit(gaps_csv, out, **opts)
    assert (out / "gap_model.skops").is_file()
    fit(gaps_csv, out, save_model=False, **opts)
    assert not (out / "gap_model.skops").exists()
    assert (out / "classifier_metrics.json").is_file()
