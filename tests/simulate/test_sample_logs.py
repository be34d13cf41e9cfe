"""sample_logs/ is what the commands in sample_logs/README.md produce (decoded content)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from pedcli.simulate.study import simulate_study
from tests.conftest import SAMPLE_LOGS

RATES = {"crossings": 2, "tracker_rate_hz": 30.0, "eye_rate_hz": 60.0, "vehicle_rate_hz": 10.0}


def _messages(path: Path) -> list[tuple[str, int, object]]:
    with open(path, "rb") as fh:
        return [(ch.topic, msg.log_time, json.loads(msg.data))
                for _s, ch, msg in make_reader(fh).iter_messages(log_time_order=True)]


def test_sample_logs_match_the_readme_commands(tmp_path):
    if not (SAMPLE_LOGS / "mcap").is_dir():
        pytest.skip("sample_logs/ not present")
    readme = (SAMPLE_LOGS / "README.md").read_text()
    assert "--crossings 2" in readme and "--seed 7" in readme
    simulate_study(1, 7, tmp_path / "mcap", conditions=("defensive", "aggressive"), **RATES)
    simulate_study(1, 7, tmp_path / "csv", fmt="csv", conditions=("normal",), **RATES)
    for name in ("p01-defensive.mcap", "p01-aggressive.mcap"):
        assert _messages(SAMPLE_LOGS / "mcap" / name) == _messages(tmp_path / "mcap" / name)
    for f in sorted((tmp_path / "csv" / "p01-normal").iterdir()):
        assert (SAMPLE_LOGS / "csv" / "p01-normal" / f.name).read_bytes() == f.read_bytes()
