"""--workers 2 and --dask give byte-identical outputs to --workers 1 for features and predict.

(Ingest has the same checks in tests/ingest/test_parallel.py.) The Dask path runs against a
``dask.distributed.LocalCluster`` started here (in-process, 2 workers).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pedcli.features.stage import run_features
from pedcli.predict.stage import run_predict
from tests.features.test_stage import OUTPUTS as FEATURE_OUTPUTS
from tests.features.test_stage import three_sessions
from tests.features.test_stage import write_tracks as write_feature_tracks
from tests.predict.synth import stand_in_model

PREDICT_OUTPUTS = ("predictions.parquet", "params.json")


@pytest.fixture(scope="module")
def feature_tracks(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_feature_tracks(tmp_path_factory.mktemp("ftracks"), three_sessions())


def _bytes(out: Path, names: tuple[str, ...] | list[str]) -> dict[str, bytes]:
    return {n: (out / n).read_bytes() for n in names}


def _predict(tracks: Path, out: Path, **kw: Any) -> dict[str, bytes]:
    run_predict(tracks, out, gap_model=stand_in_model(), stride_s=2.0, samples=3, seed=7,
                horizon_s=4.0, **kw)
    return _bytes(out, PREDICT_OUTPUTS)


def test_features_dask_identical(feature_tracks: Path, cluster: Any, tmp_path: Path) -> None:
    run_features(feature_tracks, tmp_path / "w1", workers=1)
    run_features(feature_tracks, tmp_path / "dask", dask_address=cluster.scheduler_address)
    one = _bytes(tmp_path / "w1", FEATURE_OUTPUTS)
    assert one == _bytes(tmp_path / "dask", FEATURE_OUTPUTS)
    assert len(one["gaps.parquet"]) > 0


def test_predict_workers_and_dask_identical(predict_tracks: Path, cluster: Any,
                                            tmp_path: Path) -> None:
    one = _predict(predict_tracks, tmp_path / "w1", workers=1)
    assert one == _predict(predict_tracks, tmp_path / "w2", workers=2)
    assert one == _predict(predict_tracks, tmp_path / "dask",
                           dask_address=cluster.scheduler_address)
    # and the outputs do depend on their inputs (the comparison could fail)
    other = _bytes(tmp_path / "w1", PREDICT_OUTPUTS)
    run_predict(predict_tracks, tmp_path / "seed8", gap_model=stand_in_model(), stride_s=2.0,
                samples=3, seed=8, horizon_s=4.0)
    assert (tmp_path / "seed8" / "predictions.parquet").read_bytes() != other["predictions.parquet"]
