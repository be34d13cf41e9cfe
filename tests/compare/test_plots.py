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


def test_clips_are_counted_as_sessions_not_participants(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """DUT clips (and other top-view recordings) give each session its own participant id:
    the figures count sessions; a study of people in several sessions counts participants."""
    from pedcli.compare.gaps import participant_unit
    from tests.compare.scripted import scripted_crossings
    from tests.compare.test_stage import write_study

    people = scripted_crossings(n_participants=3, per_participant=4)
    clips = people.assign(session_id=lambda d: "dut-" + d["participant_id"],
                          participant_id=lambda d: "dut-" + d["participant_id"])
    assert participant_unit(people) == "participant" and participant_unit(clips) == "session"
    study = write_study(tmp_path / "people", people)
    dut = write_study(tmp_path / "dut", clips)
    seen = _legends(monkeypatch)
    run_compare(study, tmp_path / "out", bootstrap=5, hdv=dut)
    gap = "\n".join(seen["gap_cdf.png"])
    assert "this study (n = 12 gaps, 3 participants)" in gap
    # the other study named by its data (round 6: "HDV study" for DUT clips said nothing)
    names = sorted(clips["session_id"].unique())
    assert f"HDV study ({names[0]}, {names[1]}, {names[2]}), same measure (n = 12 gaps, " \
        "3 sessions)" in gap, gap
    assert "3 participants)" in "\n".join(seen["walking_speed.png"])
    assert "95% participant-bootstrap band" in seen["acceptance_curve.png"]
    unit = ComparisonResult.load(tmp_path / "out" / "comparison.json").participant_unit
    assert unit == {"study": "participant", "hdv_study": "session"}
    seen.clear()
    run_compare(dut, tmp_path / "out_dut", bootstrap=5)
    assert "this study (n = 12 gaps, 3 sessions)" in "\n".join(seen["gap_cdf.png"])
    assert "12 crossings, 3 sessions)" in "\n".join(seen["walking_speed.png"])
    assert "95% session-bootstrap band" in seen["acceptance_curve.png"]
    boot = ComparisonResult.load(tmp_path / "out_dut" / "comparison.json").bootstrap
    assert boot["unit"] == "session" and "over sessions" in boot["method"]
    people_boot = ComparisonResult.load(tmp_path / "out" / "comparison.json").bootstrap
    assert people_boot["unit"] == "participant"
