"""Acceptance on real data: a study against the DUT clips (human-driven cars), same code.

Clips 01-04 of ../shared/data/dut go through convert -> ingest -> features; the scripted
study of tests/compare/test_stage.py is compared with them and with itself. Skipped with the
reason when the shared data is absent.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from pedcli.compare import run_compare
from pedcli.convert.dut import convert_dut
from pedcli.errors import PedcliWarning
from tests.compare.scripted import scripted_crossings
from tests.compare.test_stage import write_study

CLIPS = ("01", "02", "03", "04")


@pytest.fixture(scope="module")
def dut_features(tmp_path_factory) -> Path:
    from pedcli.features.stage import run_features
    from pedcli.ingest.core import ingest
    from tests.conftest import SHARED_DATA

    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data not found at {SHARED_DATA} (tests on real data need it)")
    root = tmp_path_factory.mktemp("dut")
    src = root / "src"
    src.mkdir()
    for nn in CLIPS:
        for p in (SHARED_DATA / "dut").glob(f"intersection_{nn}_*"):
            (src / p.name).symlink_to(p)
    convert_dut(src, root / "logs")
    ingest([root / "logs"], root / "tracks")
    run_features(root / "tracks", root / "features")
    return root / "features"


def test_against_dut_both_kl_finite_and_larger_than_self(dut_features, tmp_path):
    gaps = stats.gamma(4.0, scale=1.2).ppf((np.arange(60) + 0.5) / 60)
    study = write_study(tmp_path / "study", scripted_crossings(gaps, 6, 10))
    with pytest.warns(PedcliWarning, match="compared with itself"):
        self_ = run_compare(study, tmp_path / "self", hdv=study, bootstrap=0).summary["hdv_study"]
    res = run_compare(study, tmp_path / "dut", hdv=dut_features, bootstrap=50, seed=1)
    h = res.summary["hdv_study"]
    assert self_["kl_divergence"] < 0.01 and self_["ks_statistic"] < 0.01
    for key in ("kl_divergence", "kl_divergence_reverse"):
        assert np.isfinite(h[key]) and h[key] > self_[key] + 0.1, key
        assert h[f"{key}_ci95"] is not None
    assert h["ks_statistic"] > self_["ks_statistic"]
    # the DUT study's gaps: real cars, vehicles that stopped left out and counted
    other = h["gap_sample"]["hdv_study"]
    assert h["n_gaps"][1] == other["n_used"] > 0
    assert other["n_crossings"] >= other["n_used"] + other["excluded_vehicle_stopped"]
    assert h["hdv_data_origin"] == "recorded"
    js = json.loads((tmp_path / "dut" / "comparison.json").read_text())
    assert js["hdv_study"]["n_gaps"] == h["n_gaps"]


def test_dut_walking_speed_test_is_labelled_measured(dut_features, tmp_path):
    s = run_compare(dut_features, tmp_path / "c", bootstrap=0).summary
    t = s["walking_speed_test"]
    assert t["data_origin"] == "recorded" and t["label"].startswith("measured")
    assert t["n_participants"] >= 2  # one pair per clip (a clip's participant_id)
    assert s["walking_speed_mps"]["crossing"] > 0.5
