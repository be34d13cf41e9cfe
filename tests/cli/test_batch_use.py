"""The CLI in a batch job: progress lines on a non-terminal stderr, tables that keep ids whole
at 80 columns, -h, shell completion, --json summaries."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from pedcli.cli import common
from pedcli.cli.progress import PlainProgress
from tests.conftest import REPO, SAMPLE_LOGS


def _pedcli(*args: str, env: dict[str, str] | None = None,
            stderr: object = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pedcli", *args], cwd=REPO, text=True,
                          stdout=subprocess.PIPE, stderr=stderr,
                          env={**os.environ, **(env or {})}, timeout=300)


def test_simulate_with_stderr_to_a_file_shows_progress_lines(tmp_path: Path) -> None:
    log = tmp_path / "stderr.txt"
    with open(log, "w") as fh:
        done = _pedcli("simulate", "-n", "2", "--conditions", "normal", "--crossings", "1",
                       "--out", str(tmp_path / "logs"), stderr=fh)
    assert done.returncode == 0
    lines = log.read_text().splitlines()
    assert lines and all(re.fullmatch(r"simulate: \d/2 \(\d+%\) after \d+\.\d s", ln)
                         for ln in lines[:-1])
    assert re.fullmatch(r"simulate: done 2/2 \(100%\) in \d+\.\d s", lines[-1])
    assert not any("\x1b" in ln or "\r" in ln for ln in lines)  # no terminal codes
    with open(log, "w") as fh:
        _pedcli("simulate", "-n", "1", "--conditions", "normal", "--crossings", "1",
                "--out", str(tmp_path / "q"), "--quiet", stderr=fh)
    assert log.read_text() == ""


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_plain_progress_reports_tenths_and_renamed_steps() -> None:
    out, clock = io.StringIO(), _Clock()
    with PlainProgress(out, clock=clock) as prog:
        task = prog.add_task("train", total=None)
        for k in range(1, 101):
            clock.t = 0.1 * k  # the first 2 s stay quiet
            prog.update(task, completed=k, total=100, description=f"fit {k}")
    lines = out.getvalue().splitlines()
    assert [ln.split()[1] for ln in lines[:-1]] == [f"{k}/100" for k in range(20, 101, 10)]
    assert lines[0] == "train: 20/100 (20%) [fit 20] after 2.0 s"
    assert lines[-1] == "train: done 100/100 (100%) in 10.0 s"


def test_plain_progress_is_silent_when_the_command_fails() -> None:
    out, clock = io.StringIO(), _Clock()
    with pytest.raises(ValueError), PlainProgress(out, clock=clock) as prog:
        task = prog.add_task("ingest", total=3)
        clock.t = 0.5
        prog.advance(task)
        raise ValueError("bad input")
    assert out.getvalue() == ""


def test_tables_keep_ids_whole_at_80_columns(monkeypatch: pytest.MonkeyPatch) -> None:
    buf = io.StringIO()
    monkeypatch.setattr(common, "console", Console(file=buf, width=80))
    ids = ["p01-aggressive-long", "p02-conservative", "p10-normal"]
    common.render_table("features: counts per session",
                        ["session", "peds", "samples", "passings", "gaps", "accepted",
                         "crossings", "gaze NaN"],
                        [[s, 1, 20115, 55, 40, 12, 6, 0.5] for s in ids])
    text = buf.getvalue()
    assert all(len(ln) <= 80 for ln in text.splitlines())
    assert "…" not in text
    for sid in ids:
        assert sid in text
    row = next(ln for ln in text.splitlines() if "p10-normal" in ln)
    assert row.startswith("│ p10-normal ")  # text left, numbers right
    assert row.rstrip().endswith("0.500 │")


def test_tables_fold_rather_than_cut_when_too_wide(monkeypatch: pytest.MonkeyPatch) -> None:
    buf = io.StringIO()
    monkeypatch.setattr(common, "console", Console(file=buf, width=40))
    sid = "participant-0123456789-very-long-session-name"
    common.render_table("t", ["session", "a", "b", "c"], [[sid, 1.0, 2.0, 3.0]])
    lines = buf.getvalue().splitlines()
    assert "…" not in buf.getvalue() and all(len(ln) <= 40 for ln in lines)
    body = lines[next(i for i, ln in enumerate(lines) if ln.startswith("┡")) + 1:]
    first_cells = [ln.split("│")[1].strip() for ln in body if ln.startswith("│")]
    assert "".join(first_cells) == sid  # folded over lines, every character kept


def test_dash_h_and_completion() -> None:
    for args in (["-h"], ["ingest", "-h"], ["convert", "dut", "-h"]):
        done = _pedcli(*args, env={"COLUMNS": "120"})
        assert done.returncode == 0, done.stderr
        assert "Usage: pedcli" in done.stdout
    done = _pedcli(env={"_PEDCLI_COMPLETE": "complete_bash", "COMP_WORDS": "pedcli fea",
                        "COMP_CWORD": "1"})
    assert done.returncode == 0 and done.stdout.split() == ["features"]
    shown = _pedcli("--show-completion", "bash")
    assert shown.returncode == 0 and "_pedcli_completion" in shown.stdout


def test_json_summaries_of_the_stage_commands(tmp_path: Path) -> None:
    tracks, feats = tmp_path / "tracks", tmp_path / "features"
    done = _pedcli("ingest", str(SAMPLE_LOGS / "csv"), "--out", str(tracks), "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["command"] == "ingest" and summary["out"] == str(tracks)
    assert {s["session_id"] for s in summary["sessions"]} >= {"p01-normal"}
    assert all(s["kept"]["pedestrians"] > 0 for s in summary["sessions"])
    done = _pedcli("features", str(tracks), "--out", str(feats), "--json", "--quiet")
    summary = json.loads(done.stdout)
    assert summary["command"] == "features" and "gaps.parquet" in summary["files"]
    assert summary["totals"]["pedestrian_samples"] > 0
    done = _pedcli("compare", str(feats), "--out", str(tmp_path / "cmp"), "--bootstrap", "20",
                   "--json")
    summary = json.loads(done.stdout)
    assert summary["command"] == "compare" and "comparison.json" in summary["files"]
    assert "kl_divergence" in summary
