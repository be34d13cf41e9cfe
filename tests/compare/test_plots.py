"""The compare figures name the study as what it is: simulated data says so in every legend."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pedcli.compare import plots, run_compare
from pedcli.compare.result import ComparisonResult
from tests.compare.test_stage import features  # noqa: F401 (fixture)


def _legends(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[str]]:
    seen: dict[str, list[str]] = {}

    def save(fig: Any, path: Path) -> None:
        seen[path.name] = [t.get_text() for leg in fig.legends for t in leg.get_texts()] + [
            ax.get_title() for ax in fig.axes]
    monkeypatch.setattr(plots, "_save", save)
    return seen


def test_study_label_says_simulated() -> None:
    assert plots.study_label("simulated") == "this study (simulated)"
    assert plots.study_label("recorded") == "this study"
    assert plots.study_label("unknown") == "this study"


@pytest.mark.parametrize("simulated", [False, True])
def test_figures_and_result_say_simulated_when_told(features: Path, tmp_path: Path,  # noqa: F811
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     simulated: bool) -> None:
    seen = _legends(monkeypatch)
    run_compare(features, tmp_path / "out", bootstrap=0, simulated=simulated)
    assert set(seen) == {"gap_cdf.png", "acceptance_curve.png", "walking_speed.png"}
    for name, texts in seen.items():
        said = [t for t in texts if "this study" in t]
        assert said, (name, texts)
        assert all(("this study (simulated)" in t) == simulated for t in said), (name, said)
    origin = ComparisonResult.load(tmp_path / "out" / "comparison.json").data_origin
    assert origin == ("simulated" if simulated else "unknown")
