"""Byte-identical Parquet and JSON across runs and across --workers 1 and 2, through the CLI,
for ingest, features and predict on the sample logs (two sessions)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.reliability.conftest import call


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())
            if p.suffix in {".parquet", ".json"}}


def _run_twice(argv: list[str], out: Path, capsys: pytest.CaptureFixture[str]
               ) -> list[dict[str, bytes]]:
    """Run with --workers 1, then 2, into the same --out path (paths recorded in JSON match)."""
    got = []
    for workers in ("1", "2"):
        if out.exists():
            shutil.rmtree(out)
        result = call([*argv, "--out", str(out), "--workers", workers, "--quiet"], capsys)
        assert result.code == 0, result.err
        got.append(_files(out))
    return got


def test_ingest_features_predict_are_byte_identical_across_workers(
        tmp_path: Path, valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    tracks, features, preds = tmp_path / "tracks", tmp_path / "features", tmp_path / "pred"
    w1, w2 = _run_twice(["ingest", str(valid["mcap"]), str(valid["csv_session"])], tracks,
                        capsys)
    assert {"pedestrians.parquet", "ingest_report.json"} <= set(w1)
    assert w1 == w2
    w1, w2 = _run_twice(["features", str(tracks)], features, capsys)
    assert "gaps.parquet" in w1 and w1 == w2
    w1, w2 = _run_twice(["predict", str(tracks), "--stride-s", "4", "--samples", "2",
                         "--horizon-s", "4", "--seed", "3"], preds, capsys)
    assert "predictions.parquet" in w1 and w1 == w2
    # and a third run, sequential again, is the same
    shutil.rmtree(preds)
    again = call(["predict", str(tracks), "--stride-s", "4", "--samples", "2", "--horizon-s",
                  "4", "--seed", "3", "--out", str(preds), "--quiet"], capsys)
    assert again.code == 0 and _files(preds) == w1
