"""docs/write_results.py: docs/results.md is generated from the stored result files."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("write_results",
                                                  REPO / "docs" / "write_results.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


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
