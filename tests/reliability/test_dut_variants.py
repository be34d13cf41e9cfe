"""DUT-like clips 11-17 (tests/reliability/dut_variants.py: half the frame rate, the drone
lower, no optional columns, a crowd, one-frame tracks, offset and shuffled frames with CRLF,
no car) through convert dut, ingest and features, as pipelines/dut.yaml runs them: every
variant converts with the geometry of the clip it comes from, every sample is kept, and
what cannot be evaluated is counted and warned."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from tests.reliability.dut_variants import VARIANTS, write_variants


def _clips(report: Path) -> dict[str, dict]:
    return {c["session_id"]: c for c in json.loads(report.read_text())["clips"]}


def test_dut_like_clips_convert_ingest_and_give_features(
        shared_data: Path, tmp_path: Path, cli) -> None:
    src = tmp_path / "dut"
    write_variants(shared_data / "dut", src)
    originals = tmp_path / "originals"
    originals.mkdir()
    for from_nn, _, _ in VARIANTS.values():
        for p in (shared_data / "dut").glob(f"intersection_{from_nn}_*"):
            (originals / p.name).symlink_to(p)
    for folder, out in ((src, "logs"), (originals, "orig")):
        res = cli("convert", "dut", folder, "--out", tmp_path / out, "--quiet")
        assert res.code == 0, res.err
    got, want = _clips(tmp_path / "logs" / "convert_report.json"), _clips(
        tmp_path / "orig" / "convert_report.json")
    assert sorted(got) == [f"dut-{nn}" for nn in VARIANTS]
    for nn, (from_nn, _, scale) in VARIANTS.items():
        g, w = got[f"dut-{nn}"]["geometry"], want[f"dut-{from_nn}"]["geometry"]
        assert math.dist(g["origin_xy_m"], w["origin_xy_m"]) < (0.25 if scale != 1 else 1e-6)
        assert g["road_width_m"] == pytest.approx(w["road_width_m"], abs=0.5)
        assert g["crosswalk_width_m"] == pytest.approx(w["crosswalk_width_m"], abs=0.1)
        if got[f"dut-{nn}"]["vehicles_written"]:  # without cars the heading is the image's
            assert g["road_heading_rad"] == pytest.approx(w["road_heading_rad"], abs=0.02)
    res = cli("ingest", tmp_path / "logs", "--out", tmp_path / "tracks", "--quiet")
    assert res.code == 0, res.err
    peds = pd.read_parquet(tmp_path / "tracks" / "pedestrians.parquet")
    samples = peds.groupby("session_id").size().to_dict()
    assert samples == {s: c["pedestrian_samples"] for s, c in got.items()}  # nothing dropped
    res = cli("features", tmp_path / "tracks", "--out", tmp_path / "features")
    assert res.code == 0, res.err
    assert "40 pedestrian(s) seen in a single sample" in res.err
    rep = json.loads((tmp_path / "features" / "features_report.json").read_text())
    single = {s["session_id"]: s["pedestrians_single_sample"] for s in rep["sessions"]}
    assert single == {f"dut-{nn}": 40 if nn == "15" else 0 for nn in VARIANTS}
    crossings = pd.read_parquet(tmp_path / "features" / "crossings.parquet")
    assert set(crossings["session_id"]) == set(got)  # every clip has a crossing
