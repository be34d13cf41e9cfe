"""The README's walk-through runs as written on sample_logs/ and writes what it says."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from pedcli.cli import main

REPO = Path(__file__).resolve().parents[2]


def _walkthrough() -> list[list[str]]:
    """The ``pedcli`` commands of the README's walk-through code block, as argument lists."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    section = text.split("## Walk-through on the sample logs", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block is not None, "the walk-through has no bash block"
    lines = [ln.split("#", 1)[0].strip() for ln in block.group(1).splitlines()]
    return [shlex.split(ln)[1:] for ln in lines if ln.startswith("pedcli ")]


@pytest.mark.slow
def test_readme_walkthrough(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "sample_logs").symlink_to(REPO / "sample_logs")
    monkeypatch.chdir(tmp_path)
    commands = _walkthrough()
    assert [c[0] for c in commands] == ["ingest", "features", "train", "predict", "evaluate",
                                        "report"]
    for args in commands:
        try:
            main([*args, "--quiet"])
        except SystemExit as exc:
            assert not exc.code, f"pedcli {' '.join(args)} exited {exc.code}"
    out = tmp_path / "out"
    for f in ("tracks/pedestrians.parquet", "features/gaps.parquet", "model/gap_model.skops",
              "model/classifier_metrics.json", "predictions/predictions.parquet",
              "evaluation/trajectory_metrics.json", "evaluation/error_vs_horizon.png",
              "report/report.html", "report/report.md"):
        assert (out / f).is_file(), f
    report = (out / "report" / "report.md").read_text(encoding="utf-8")
    assert "### Fig. 6 — evaluation (simulated: a check of the pipeline, not evidence)" in report
    assert "(real" not in report  # the sample logs are simulated: nothing says real
