"""benchmarks/write_readme.py: the benchmark page is generated from the results JSON."""

from __future__ import annotations

import json
from pathlib import Path

from tests.benchmarks.scripts import REPO, load_script


def _module():  # type: ignore[no-untyped-def]
    return load_script("benchmarks/write_readme.py")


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
