"""Helpers for the ingest tests: run the CLI in-process and capture its answer."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pytest

from pedcli.cli import main


@dataclass
class Answer:
    code: int
    out: str
    err: str


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., Answer]:
    def run(*args: str) -> Answer:
        code = 0
        try:
            main([str(a) for a in args])
        except SystemExit as exc:
            code = int(exc.code or 0)
        cap = capsys.readouterr()
        return Answer(code, cap.out, cap.err)

    return run
