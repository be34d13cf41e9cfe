"""End to end on the repository's sample logs: ingest -> predict (hybrid, cv) -> evaluate."""

from __future__ import annotations

import json

import pytest

from pedcli.evaluate.stage import run_evaluate
from pedcli.ingest.core import ingest
from pedcli.io.parquet import read_table
from pedcli.predict.stage import run_predict
from pedcli.tables import PREDICTIONS
from tests.conftest import SAMPLE_LOGS
from tests.predict.bundles import make_bundle


def test_sample_logs_end_to_end(tmp_path):
    if not SAMPLE_LOGS.is_dir():
        pytest.skip("sample_logs/ not present")
    ingest([SAMPLE_LOGS], tmp_path / "tracks")
    make_bundle(tmp_path / "model" / "gap_model.skops")
    s = run_predict(tmp_path / "tracks", tmp_path / "pred", model=tmp_path / "model",
                    horizon_s=5.0, stride_s=1.0, samples=3)
    assert set(s.per_session) == {"p01-defensive", "p01-aggressive", "p01-normal"}
    assert all(n > 15 for n in s.per_session.values())
    assert s.origins_by_state["wait"] > 0 and s.origins_by_state["approach"] > 0
    p = read_table(tmp_path / "pred" / "predictions.parquet", PREDICTIONS)
    assert len(p) == s.n_rows == s.n_origins * (1 + 4) * 50
    ev = run_evaluate(tmp_path / "pred", tmp_path / "eval")
    assert ev.protocol["horizons_s"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert ev.protocol["n_origins"] > 20
    data = json.loads((tmp_path / "eval" / "trajectory_metrics.json").read_text())
    assert {r["model"] for r in data["rows"]} == {"cv", "hybrid"}
    # the simulated pedestrians walk straight legs at near-constant speed: 1 s ahead both
    # models are within decimetres
    one = [r for r in data["rows"] if r["horizon_s"] == 1.0]
    assert all(r["ade_m"] < 0.3 for r in one)
