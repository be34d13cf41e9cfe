"""Shared tiny inputs for the reliability tests: the repo's sample logs run once through
ingest and features (session-scoped), plus an in-process CLI runner."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.helpers import CliResult, run_cli

REPO = Path(__file__).resolve().parents[2]
SAMPLE_LOGS = REPO / "sample_logs"


Result = CliResult


def refused_one_line(done: CliResult, out: Path) -> str:
    """Assert the bad-input rule on a finished command: exit 2, one ``pedcli: error:`` line
    on stderr, no traceback, no output folder ``out``; the line."""
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err
    assert lines[0].startswith("pedcli: error: ") and "Traceback" not in done.err
    assert not out.exists()
    return lines[0]


def call(argv: list[str], capsys: pytest.CaptureFixture[str]) -> CliResult:
    """Run ``pedcli argv`` in-process (pedcli.cli.main) and return exit code and output."""
    return run_cli(capsys, *argv)


@pytest.fixture(scope="session")
def valid(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Valid inputs of every stage: sample logs, their tracks, features and a gaps CSV."""
    from pedcli.features.stage import run_features
    from pedcli.ingest import ingest

    root = tmp_path_factory.mktemp("valid")
    logs = root / "logs"
    shutil.copytree(SAMPLE_LOGS, logs, ignore=shutil.ignore_patterns("*.py", "*.md"))
    tracks = root / "tracks"
    ingest([logs / "mcap" / "p01-aggressive.mcap", logs / "csv" / "p01-normal"], tracks)
    features = root / "features"
    run_features(tracks, features)
    return {"logs": logs, "csv_session": logs / "csv" / "p01-normal",
            "mcap": logs / "mcap" / "p01-aggressive.mcap", "tracks": tracks,
            "features": features}
