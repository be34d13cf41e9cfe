"""`pedcli run` from the command line: errors are one line with exit code 2; --dry-run."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def pedcli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "pedcli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(("text", "match"), [
    ("work: w\nstages:\n  a: {command: version, outputs: [o], typo: 1}\n",
     "unknown key 'typo' in stage 'a'"),
    ("work: w\nstages:\n  a: {command: frobnicate, outputs: [o]}\n",
     "unknown pedcli command 'frobnicate'"),
    ("work: w\nstages:\n  a: {command: version, deps: [o], outputs: [o]}\n",
     "dependency cycle a -> a"),
    ("work: [\n", "not valid YAML"),
])
def test_bad_pipeline_files_give_one_line_and_exit_2(tmp_path: Path, text: str,
                                                      match: str) -> None:
    (tmp_path / "p.yaml").write_text(text)
    out = pedcli("run", "p.yaml", cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert lines[0].startswith("pedcli: error: p.yaml: ") and match in lines[0]


def test_set_unknown_variable_and_missing_file(tmp_path: Path) -> None:
    (tmp_path / "p.yaml").write_text("work: w\nstages:\n  a: {command: version, outputs: [o]}\n")
    out = pedcli("run", "p.yaml", "--set", "nope=1", cwd=tmp_path)
    assert out.returncode == 2 and "--set nope: no such variable" in out.stderr
    out = pedcli("run", "missing.yaml", cwd=tmp_path)
    assert out.returncode == 2 and "missing.yaml: no such pipeline file" in out.stderr


def test_dry_run_and_a_failing_stage(tmp_path: Path) -> None:
    # `pedcli version` writes no files: the stage runs, then fails for its missing output
    (tmp_path / "p.yaml").write_text(
        "work: w\nstages:\n  v:\n    command: version\n    outputs: [w/version.txt]\n")
    out = pedcli("run", "p.yaml", "--dry-run", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "would run" in out.stdout and "never ran" in out.stdout
    assert not (tmp_path / "w").exists()
    out = pedcli("run", "p.yaml", "--quiet", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1].startswith(
        "pedcli: error: p.yaml: stage 'v' failed: finished but did not write")
    assert "failed" in out.stdout  # the status table


def test_jobs_option_runs_two_ingests_side_by_side(tmp_path: Path) -> None:
    logs = REPO / "sample_logs"
    stage = "    command: ingest {logs} --out ${{out}}\n    out: ${{work}}/{name}\n" \
            "    deps: [{logs}]\n"
    (tmp_path / "p.yaml").write_text("work: w\nstages:\n  a:\n" + stage.format(logs=logs, name="a")
                                     + "  b:\n" + stage.format(logs=logs, name="b"))
    out = pedcli("run", "p.yaml", "--jobs", "2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    record = json.loads((tmp_path / "w" / "pipeline_run.json").read_text())
    assert record["jobs"] == 2
    a, b = record["stages"]
    assert a["status"] == b["status"] == "ran"
    assert b["start_s"] < a["end_s"] and a["start_s"] < b["end_s"]
    assert sorted(re.findall(r"^--- stage (\w+): ", out.stderr, re.M)) == ["a", "b"]
    for name in ("pedestrians.parquet", "ingest_report.json"):
        assert (tmp_path / "w/a" / name).read_bytes() == (tmp_path / "w/b" / name).read_bytes()
    bad = pedcli("run", "p.yaml", "--jobs", "0", cwd=tmp_path)
    assert bad.returncode == 2 and "--jobs" in bad.stderr


@pytest.mark.parametrize(("param", "match"), [
    ("workers: abc", "stages.a: Invalid value for '--workers': Input should be a valid "
                     "integer"),
    ("workers: 0", "stages.a: --workers must be in [1, 1024], found 0"),
    ("colour: red", "stages.a: No such option: --colour"),
])
def test_a_stage_parameter_the_command_refuses_is_refused_by_dry_run_and_run(
        tmp_path: Path, param: str, match: str) -> None:
    """--dry-run parses each stage's command line as the stage will; the run refuses it
    before its first stage (it used to run the stages before it, then fail)."""
    logs = REPO / "sample_logs"
    (tmp_path / "p.yaml").write_text(
        f"work: w\nstages:\n  i:\n    command: ingest {logs} --out ${{out}}\n"
        f"    out: ${{work}}/tracks\n    deps: [{logs}]\n"
        "  a:\n    command: features ${work}/tracks --out ${out}\n    out: ${work}/features\n"
        f"    deps: ['${{work}}/tracks']\n    params: {{{param}}}\n")
    for extra in (["--dry-run"], []):
        out = pedcli("run", "p.yaml", *extra, cwd=tmp_path)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1, out.stderr
        assert lines[0].startswith("pedcli: error: p.yaml: ") and match in lines[0], lines
        assert not (tmp_path / "w").exists()  # no stage ran
    if param.startswith("workers"):  # the same stage with a value it takes
        ok = pedcli("run", "p.yaml", "--dry-run", "--set", "a.workers=2", cwd=tmp_path)
        assert ok.returncode == 0, ok.stderr
