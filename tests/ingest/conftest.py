"""Helpers for the ingest tests: the in-process CLI runner of tests/helpers.py."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from tests.helpers import CliResult
from tests.helpers import run_cli as _run_cli

Answer = CliResult


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    return lambda *args: _run_cli(capsys, *args)
