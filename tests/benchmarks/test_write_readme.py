"""benchmarks/write_readme.py: the benchmark page is generated from the results JSON."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("write_readme",
                                                  REPO / "benchmarks" / "write_readme.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_page_holds_the_figures_of_the_results_files(tmp_path: Path) -> None:
    (tmp_path / "bench_predict.json").write_text(json.dumps({
        "protocol": "CPU seconds", "hybrid_to_cv_cost_ratio": 2.5467, "origins": 185684,
        "origins_s": {"cv": 4.8556}}))
    page = _module().render(tmp_path)
    assert "| hybrid cost / constant-velocity cost | 2.547 | <= 3 | `bench_predict.json` |" in page
    assert "| origins_s.cv | 4.856 |" in page and "| origins | 185,684 |" in page
    assert "- **protocol**: CPU seconds" in page
    # a goal whose results file is absent is said to be unmeasured, never filled in
    assert "| train --workers 2 against --workers 1 | not measured |" in page


def test_shipped_page_is_current() -> None:
    page = _module().render(REPO / "benchmarks" / "results")
    assert (REPO / "benchmarks" / "README.md").read_text(encoding="utf-8") == page, \
        "benchmarks/README.md is stale: run python benchmarks/write_readme.py"
