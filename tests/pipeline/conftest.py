"""Fixtures for pipeline tests: a project folder with logs and a pipeline file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from pedcli.pipeline import Pipeline, load_pipeline
from tests.pipeline.helpers import CHAIN


@pytest.fixture
def project(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder with logs/ and chain.yaml; the current directory; calls logged to calls.log."""
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "s1.csv").write_text("t_s,x\n0,1\n", encoding="utf-8")
    (tmp_path / "logs" / "s2.csv").write_text("t_s,x\n0,2\n", encoding="utf-8")
    (tmp_path / "chain.yaml").write_text(CHAIN, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FAKE_PEDCLI_LOG", str(tmp_path / "calls.log"))
    return tmp_path


@pytest.fixture
def load(project: Path) -> Callable[..., Pipeline]:
    def _load(*overrides: str, name: str = "chain.yaml") -> Pipeline:
        return load_pipeline(project / name, overrides=overrides)
    return _load
