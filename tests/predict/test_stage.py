"""The predict stage end to end on a synthetic study: schema, no leakage, determinism."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pedcli.errors import InputError, ParameterError
from pedcli.io.parquet import read_table, write_table
from pedcli.predict.stage import run_predict, tracks_origin
from pedcli.tables import PREDICTIONS, TRUTH_ACTIONS
from tests.predict.synth import make_study, stand_in_model, write_tracks


@pytest.fixture(scope="module")
def study():
    return make_study(2, seed=3, crossings=2)


def _run(tmp, study, name, **kw):
    d = tmp / f"tracks_{name}"
    d.mkdir()
    write_tracks(study, d)
    out = tmp / f"pred_{name}"
    kw.setdefault("gap_model", stand_in_model())
    s = run_predict(d, out, **kw)
    return s, read_table(out / "predictions.parquet", PREDICTIONS), out


def test_predictions_table_and_params(tmp_path, study):
    s, p, out = _run(tmp_path, study, "a", stride_s=2.0, samples=3, horizon_s=5.0)
    assert s.n_origins > 20 and s.n_rows == len(p)
    n_fut = p.groupby(["session_id", "pedestrian_id", "origin_s", "model", "sample"]).size()
    assert (n_fut == 50).all()
    assert set(p["model"]) == {"cv", "hybrid"}
    assert set(p.loc[p.model == "hybrid", "sample"]) == {0, 1, 2, 3}
    assert set(p.loc[p.model == "cv", "sample"]) == {0}
    assert np.allclose(np.sort(p["origin_s"].unique()) % 2.0, 0.0)
    # truth is NaN only beyond the track end
    end = study.pedestrians.groupby("session_id")["t_s"].max()
    beyond = p["origin_s"] + p["horizon_s"] > p["session_id"].map(end) + 1e-9
    assert p.loc[beyond, "true_x_m"].isna().all()
    assert p.loc[~beyond, "true_x_m"].notna().mean() > 0.99
    params = json.loads((out / "params.json").read_text())
    assert params["protocol"] == {"dt_s": 0.1, "horizon_s": 5.0, "stride_s": 2.0,
                                  "history_s": 1.0, "samples": 3, "seed": 0,
                                  "models": ["hybrid", "cv"]}
    assert params["data_origin"] == "recorded"  # no simulator truth among the tracks


def test_tracks_with_simulator_truth_are_simulated(tmp_path):
    truth = pd.DataFrame({"session_id": ["s"], "pedestrian_id": ["p"], "t_s": [0.0],
                          "action": ["wait"]})
    write_table(truth.iloc[:0], TRUTH_ACTIONS, tmp_path / "truth_actions.parquet")
    assert tracks_origin(tmp_path) == "recorded"  # an empty truth table is no truth
    write_table(truth, TRUTH_ACTIONS, tmp_path / "truth_actions.parquet")
    assert tracks_origin(tmp_path) == "simulated"


def test_no_leakage_truncated_track_gives_the_same_predictions(tmp_path, study):
    _, full, _ = _run(tmp_path, study, "full", stride_s=1.0, samples=2, horizon_s=4.0)
    origin = 31.0
    cut = make_study(2, seed=3, crossings=2)
    cut.pedestrians = cut.pedestrians[cut.pedestrians.t_s <= origin]
    cut.vehicles = cut.vehicles[cut.vehicles.t_s <= origin]
    cut.gaze = cut.gaze[cut.gaze.t_s <= origin]
    _, part, _ = _run(tmp_path, cut, "cut", stride_s=1.0, samples=2, horizon_s=4.0)
    cols = ["session_id", "pedestrian_id", "model", "sample", "horizon_s", "x_m", "y_m",
            "state", "origin_state"]
    a = full[full.origin_s == origin][cols].reset_index(drop=True)
    b = part[part.origin_s == origin][cols].reset_index(drop=True)
    assert len(a) == 2 * 4 * 40  # two sessions, cv + 3 hybrid futures, 40 steps
    pd.testing.assert_frame_equal(a, b)
    # earlier origins too; only the truth columns may differ (they look ahead by design)
    a2 = full[full.origin_s < origin][cols].reset_index(drop=True)
    b2 = part[part.origin_s < origin][cols].reset_index(drop=True)
    pd.testing.assert_frame_equal(a2, b2)


def test_same_seed_same_bytes_other_seed_other_samples(tmp_path, study):
    _, p1, o1 = _run(tmp_path, study, "s1", stride_s=3.0, samples=4, seed=5)
    _, _, o2 = _run(tmp_path, study, "s2", stride_s=3.0, samples=4, seed=5, workers=2)
    _, p3, _ = _run(tmp_path, study, "s3", stride_s=3.0, samples=4, seed=6)
    assert (o1 / "predictions.parquet").read_bytes() == (o2 / "predictions.parquet").read_bytes()
    ml1 = p1[p1["sample"] == 0].reset_index(drop=True)
    ml3 = p3[p3["sample"] == 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(ml1, ml3)  # the most likely future is not random
    s1 = p1[p1["sample"] > 0]["y_m"].to_numpy()
    s3 = p3[p3["sample"] > 0]["y_m"].to_numpy()
    assert not np.array_equal(s1, s3)


def test_bad_parameters_and_inputs(tmp_path, study):
    with pytest.raises(ParameterError, match="unknown model"):
        run_predict(tmp_path, tmp_path / "o", models=("lstm",))
    with pytest.raises(InputError, match="tracks folder"):
        run_predict(tmp_path / "nope", tmp_path / "o", models=("cv",))
    with pytest.raises(ParameterError, match="whole number"):
        run_predict(tmp_path, tmp_path / "o", models=("cv",), horizon_s=1.05, dt_s=0.1)


def test_cli_error_is_one_line_exit_2(tmp_path, cli):
    res = cli("predict", tmp_path / "missing", "--out", tmp_path / "o", "--models", "cv")
    assert res.code == 2
    err = res.err.strip().splitlines()
    assert len(err) == 1 and "missing" in err[0]


def test_cv_only_needs_no_model(tmp_path, study):
    s, p, _ = _run(tmp_path, study, "cv", models=("cv",), gap_model=None, stride_s=4.0)
    assert set(p["model"]) == {"cv"} and s.n_rows == len(p)


def test_end_to_end_with_a_saved_gap_model(tmp_path, study):
    from pedcli.evaluate.stage import run_evaluate
    from tests.predict.bundles import make_bundle

    mdir = tmp_path / "model"
    make_bundle(mdir / "gap_model.skops")
    d = tmp_path / "tracks"
    d.mkdir()
    write_tracks(study, d)
    s = run_predict(d, tmp_path / "pred", model=mdir, stride_s=2.0, samples=2)
    assert s.n_gap_evaluations > 0 and s.n_accepted_futures > 0
    params = json.loads((tmp_path / "pred" / "params.json").read_text())
    from pedcli.provenance import file_sha256

    assert params["model_sha256"] == file_sha256(mdir / "gap_model.skops")
    ev = run_evaluate(tmp_path / "pred", tmp_path / "eval")
    rows = {(r["model"], r["horizon_s"]): r for r in ev.rows}
    # the automaton beats constant velocity on this study at long horizons
    assert rows[("hybrid", 10.0)]["ade_m"] < rows[("cv", 10.0)]["ade_m"]
    assert rows[("hybrid", 10.0)]["fde_m"] < rows[("cv", 10.0)]["fde_m"]


def test_without_model_uses_the_shipped_default(tmp_path, study):
    from pedcli.predict.stage import default_model_path

    assert default_model_path().is_file()
    s, p, out = _run(tmp_path, study, "default", gap_model=None, models=("hybrid",),
                     stride_s=5.0, samples=1, horizon_s=3.0)
    params = json.loads((out / "params.json").read_text())
    assert params["model_file"] == "default_gap_model.skops" and params["model_sha256"]
    assert set(p["model"]) == {"hybrid"} and s.n_origins > 0


def test_trackers_and_grouping_give_the_same_predictions(tmp_path, study, monkeypatch):
    from pedcli.predict import stage
    from pedcli.predict.tracking import TrackingParams

    kw = {"stride_s": 2.0, "samples": 2, "horizon_s": 4.0}
    _, ref, _ = _run(tmp_path, study, "filterpy",
                     tracking=TrackingParams(implementation="filterpy"), **kw)
    monkeypatch.setattr(stage, "MAX_GROUP_SESSIONS", 1)  # one session per tracking group
    _, vec, _ = _run(tmp_path, study, "closed_form", **kw)
    assert len(ref) == len(vec) > 0
    for c in ("session_id", "pedestrian_id", "origin_s", "model", "sample", "state"):
        assert (ref[c] == vec[c]).all(), c
    np.testing.assert_allclose(vec[["x_m", "y_m"]], ref[["x_m", "y_m"]], rtol=0, atol=1e-6)
    # constant velocity alone skips the hybrid context but predicts the same
    _, cv, _ = _run(tmp_path, study, "cvonly", models=("cv",), gap_model=None, **kw)
    full_cv = vec[vec.model == "cv"].reset_index(drop=True)
    pd.testing.assert_frame_equal(cv.reset_index(drop=True), full_cv)


def test_session_groups_cover_every_session_once():
    from pedcli.predict.stage import MAX_GROUP_SESSIONS, session_groups
    from pedcli.predict.tracking import TrackingParams

    for n, w, par in [(1, 1, False), (90, 1, False), (90, 2, True), (3, 4, True),
                      (MAX_GROUP_SESSIONS * 3 + 1, 1, False)]:
        g = session_groups(n, w, par)
        covered = [i for s in g for i in range(n)[s]]
        assert covered == list(range(n))
        assert max(s.stop - s.start for s in g) <= MAX_GROUP_SESSIONS
        if par:
            assert len(g) == min(n, max(-(-n // MAX_GROUP_SESSIONS), w))
    assert session_groups(0, 1, False) == []
    with pytest.raises(ParameterError, match="tracker"):
        run_predict("nowhere", "out", tracking=TrackingParams(implementation="kalmanish"),
                    models=("cv",))


def test_no_origin_at_all_is_warned(tmp_path, study):
    # tracks shorter than the stride between origins: an empty predictions table, said so
    from pedcli.errors import PedcliWarning

    with pytest.warns(PedcliWarning, match="no origin to predict from"):
        s, p, _ = _run(tmp_path, study, "none", models=("cv",), gap_model=None,
                       stride_s=3600.0)
    assert s.n_origins == 0 and len(p) == 0
