"""Same seed -> byte-identical files, whatever --workers; different seeds differ."""

from __future__ import annotations

import hashlib
from pathlib import Path

from pedcli.simulate.study import simulate_study


def _digests(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes_independent_of_workers(tmp_path):
    opts = {"conditions": ("normal", "aggressive"), "crossings": 1}
    simulate_study(2, 3, tmp_path / "a", workers=1, **opts)
    simulate_study(2, 3, tmp_path / "b", workers=2, **opts)
    da, db = _digests(tmp_path / "a"), _digests(tmp_path / "b")
    assert len(da) == 7  # 4 sessions + params.json + simulation.json + .pedcli-outputs.json
    assert da == db


def test_csv_same_bytes_and_other_seed_differs(tmp_path):
    opts = {"conditions": ("defensive",), "crossings": 1, "fmt": "csv"}
    simulate_study(1, 3, tmp_path / "a", **opts)
    simulate_study(1, 3, tmp_path / "b", **opts)
    simulate_study(1, 4, tmp_path / "c", **opts)
    da, db, dc = (_digests(tmp_path / x) for x in "abc")
    assert da == db
    assert {k for k in da if k.endswith(".csv")} >= {"p01-defensive/pedestrian.csv",
                                                      "p01-defensive/vehicles.csv",
                                                      "p01-defensive/gaze.csv",
                                                      "p01-defensive/truth_gaps.csv"}
    assert da["p01-defensive/pedestrian.csv"] != dc["p01-defensive/pedestrian.csv"]


def test_session_independent_of_other_sessions(tmp_path):
    """A session's bytes depend only on (seed, participant, condition)."""
    simulate_study(2, 9, tmp_path / "a", conditions=("normal",), crossings=1)
    simulate_study(2, 9, tmp_path / "b", conditions=("aggressive", "normal"), crossings=1)
    da, db = _digests(tmp_path / "a"), _digests(tmp_path / "b")
    assert da["p02-normal.mcap"] == db["p02-normal.mcap"]
