"""docs/write_results.py: docs/results.md is generated from the stored result files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.benchmarks.scripts import REPO, load_script


def _module():  # type: ignore[no-untyped-def]
    return load_script("docs/write_results.py")


def test_sections_render_the_stored_figures(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _module()
    monkeypatch.setattr(mod, "STORE", tmp_path)
    (tmp_path / "vr_random.json").write_text(json.dumps({
        "protocol": {"description": "random 80/20, 10 seeds", "n_rows": 939, "n_accepted": 180,
                     "n_participants": 10},
        "models": {"svm": {"f1": 0.6812, "f1_sd": 0.051, "accuracy": 0.88}}}))
    page = mod.render()
    assert "| svm | 0.880 | – | – | 0.681 ± 0.05 |" in page
    assert "939 gaps, 180 accepted, 10 participants" in page
    # a run not made is said to be missing, never filled in
    assert page.count("Not produced") == len(mod.RUNS) - 1


def test_shipped_page_is_current() -> None:
    assert (REPO / "docs" / "results.md").read_text(encoding="utf-8") == _module().render(), \
        "docs/results.md is stale: run python docs/write_results.py"
