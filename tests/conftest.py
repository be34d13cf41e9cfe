"""Shared fixtures: paths to the repository, the sample logs and the shared real data."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.helpers import CliResult, run_cli

REPO = Path(__file__).resolve().parents[1]
# ../shared/data beside the repository; PEDCLI_SHARED_DATA overrides (e.g. for a git worktree).
SHARED_DATA = Path(os.environ.get("PEDCLI_SHARED_DATA", REPO.parent / "shared" / "data"))
SAMPLE_LOGS = REPO / "sample_logs"


@pytest.fixture
def shared_data() -> Path:
    """../shared/data, or skip the test when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data not found at {SHARED_DATA} (tests on real data need it)")
    return SHARED_DATA


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """``cli("ingest", path, "--out", out)``: pedcli in-process (see tests/helpers.py)."""
    return lambda *args: run_cli(capsys, *args)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark ``slow`` the tests listed in tests/slow_tests.txt (see tools/slow_tests.py)."""
    listed = REPO / "tests" / "slow_tests.txt"
    slow = {line.strip() for line in listed.read_text(encoding="utf-8").splitlines()
            if line.strip() and not line.startswith("#")} if listed.exists() else set()
    for item in items:
        if item.nodeid.split("[")[0] in slow:
            item.add_marker(pytest.mark.slow)
