"""The Python API (pedcli.load_*): tables from folders the CLI wrote, the gap model by name."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline

import pedcli
from pedcli.errors import InputError, ModelError, PedcliWarning, SchemaError
from pedcli.gapmodel.bundle import GapModelBundle, save_bundle
from pedcli.tables import (
    ACTIONS_TABLE,
    CROSSINGS,
    GAP_FEATURES,
    GAPS,
    PEDESTRIANS,
    PREDICTIONS,
    SESSIONS,
)
from tests.conftest import REPO


def _cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pedcli", *args, "--quiet"], cwd=REPO, check=True,
                   capture_output=True)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A tiny simulated study through simulate, ingest, features and predict (the CLI)."""
    root = tmp_path_factory.mktemp("api")
    _cli("simulate", "-n", "2", "--seed", "3", "--conditions", "normal", "--crossings", "2",
         "--out", str(root / "logs"))
    _cli("ingest", str(root / "logs"), "--out", str(root / "tracks"))
    _cli("features", str(root / "tracks"), "--out", str(root / "features"))
    _cli("predict", str(root / "tracks"), "--out", str(root / "pred"), "--horizon-s", "2",
         "--stride-s", "5", "--samples", "1")
    _cli("train", str(root / "features"), "--out", str(root / "model"), "--models", "svm",
         "--no-ranking")
    return {"root": root, "tracks": root / "tracks", "features": root / "features",
            "pred": root / "pred", "model": root / "model"}


def test_load_tracks_gives_the_ingest_tables(written: dict[str, Path]) -> None:
    tracks = pedcli.load_tracks(written["tracks"])
    assert {"pedestrians", "vehicles", "gaze", "sessions"} <= set(tracks)
    assert list(tracks["pedestrians"].columns) == PEDESTRIANS.columns
    assert list(tracks["sessions"].columns) == SESSIONS.columns
    assert sorted(tracks["sessions"]["session_id"]) == ["p01-normal", "p02-normal"]
    assert len(tracks["pedestrians"]) > 100
    one = pedcli.load_tracks(written["tracks"], sessions=["p02-normal"])
    assert set(one["pedestrians"]["session_id"]) == {"p02-normal"}
    assert len(one["pedestrians"]) == (tracks["pedestrians"]["session_id"] == "p02-normal").sum()


def test_load_features_and_predictions(written: dict[str, Path]) -> None:
    feats = pedcli.load_features(written["features"])
    assert set(feats) == {"actions", "gaps", "crossings"}
    assert list(feats["actions"].columns) == ACTIONS_TABLE.columns
    assert feats["gaps"].columns[: len(GAPS.columns)].tolist() == GAPS.columns
    assert list(feats["crossings"].columns) == CROSSINGS.columns
    pred = pedcli.load_predictions(written["pred"])
    assert list(pred.columns) == PREDICTIONS.columns
    assert set(pred["model"]) == {"hybrid", "cv"}
    pd.testing.assert_frame_equal(pred, pedcli.load_predictions(
        written["pred"] / "predictions.parquet"))


def test_sessions_start_time_is_the_scene_log_time(written: dict[str, Path]) -> None:
    from mcap.reader import make_reader

    sessions = pedcli.load_tracks(written["tracks"])["sessions"].set_index("session_id")
    for sid in sessions.index:
        with open(written["root"] / "logs" / f"{sid}.mcap", "rb") as fh:
            scene_time = next(m.log_time for _, _, m in make_reader(fh).iter_messages(
                topics=["/scene"]))
        assert sessions.loc[sid, "start_time_ns"] == scene_time


def test_loaders_name_the_missing_folder_or_table(tmp_path: Path,
                                                  written: dict[str, Path]) -> None:
    with pytest.raises(InputError, match="pedcli ingest"):
        pedcli.load_tracks(tmp_path / "nowhere")
    with pytest.raises(InputError, match="pedestrians"):
        pedcli.load_tracks(tmp_path)
    with pytest.raises(InputError, match="actions"):  # a tracks folder is not features
        pedcli.load_features(written["tracks"])
    with pytest.raises(SchemaError, match="gaps table"), \
            pytest.warns(PedcliWarning, match="without column"):
        bad = tmp_path / "features"
        bad.mkdir()
        for name in ("actions", "crossings"):
            (bad / f"{name}.parquet").write_bytes(
                (written["features"] / f"{name}.parquet").read_bytes())
        (bad / "gaps.parquet").write_bytes(
            (written["tracks"] / "pedestrians.parquet").read_bytes())
        pedcli.load_features(bad)


def test_metadata_of_every_written_table(written: dict[str, Path]) -> None:
    files = sorted(written["root"].glob("*/*.parquet"))
    assert len(files) >= 10
    for f in files:
        meta = pedcli.load_metadata(f)
        assert meta["pedcli_version"] == pedcli.__version__, f
        assert meta["pedcli_table"] == f.stem
        assert "crosswalk frame" in meta["frame"]
        names = pd.read_parquet(f).columns
        assert set(meta["columns"]) <= set(names)
    ped = pedcli.load_metadata(written["tracks"] / "pedestrians.parquet")
    assert ped["units"] == {"t_s": "s", "x_m": "m", "y_m": "m"}
    cross = pedcli.load_metadata(written["features"] / "crossings.parquet")
    assert "+1" in cross["columns"]["direction"]


def test_gap_model_written_by_train_scores_gaps_and_refuses_misordered_columns(
        written: dict[str, Path]) -> None:
    model = pedcli.load_gap_model(written["model"])
    cols = list(model.feature_names_in_)
    assert cols == list(GAP_FEATURES)
    gaps = pedcli.load_features(written["features"])["gaps"]
    p = model.predict_proba(gaps[cols])[:, list(model.classes_).index(True)]
    assert p.shape == (len(gaps),) and ((p >= 0) & (p <= 1)).all()
    with pytest.raises(ValueError, match="feature names"):
        model.predict_proba(gaps[cols[::-1]])
    with pytest.raises(ValueError, match="feature names"):
        model.predict_proba(gaps[cols[1:]])
    default = pedcli.load_gap_model()  # the model shipped with pedcli: named columns too
    assert list(default.feature_names_in_) == cols


def _named_model(tmp_path: Path, named: bool) -> Path:
    rng = np.random.default_rng(0)
    cols = ["av_distance_m", "av_speed_mps", "gaze_ratio"]
    X = pd.DataFrame(rng.normal(size=(200, 3)), columns=cols)
    y = (X["av_distance_m"] - X["av_speed_mps"]) > 0
    pipe = Pipeline([("impute", SimpleImputer()), ("clf", LogisticRegression())])
    pipe.fit(X if named else X.to_numpy(), y)
    path = tmp_path / "gap_model.skops"
    save_bundle(GapModelBundle(pipeline=pipe, feature_names=cols, protocol={},
                               training_summary={}, pedcli_version=pedcli.__version__,
                               decision_threshold=0.0, accept_proba_threshold=0.5), path)
    return path


def test_gap_model_scores_named_columns_and_refuses_misordered(tmp_path: Path) -> None:
    model = pedcli.load_gap_model(_named_model(tmp_path, named=True).parent)
    cols = list(model.feature_names_in_)
    df = pd.DataFrame({"av_distance_m": [3.0, -3.0], "av_speed_mps": [0.0, 0.0],
                       "gaze_ratio": [np.nan, 0.5]})
    p = model.predict_proba(df[cols])[:, list(model.classes_).index(True)]
    assert p[0] > 0.9 > 0.1 > p[1]
    with pytest.raises(ValueError, match="feature names"):
        model.predict_proba(df[cols[::-1]])
    with pytest.raises(ValueError, match="feature names"):
        model.predict_proba(df[cols[:2]])


def test_gap_model_without_names_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="without column names"):
        pedcli.load_gap_model(_named_model(tmp_path, named=False))
    with pytest.raises(ModelError, match="no gap model"):
        pedcli.load_gap_model(tmp_path / "nowhere")


def test_import_pedcli_stays_cheap() -> None:
    code = ("import sys, pedcli; print(','.join(m for m in ('pandas', 'sklearn', 'pyarrow') "
            "if m in sys.modules)); print(callable(pedcli.load_tracks))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["", "True"]
