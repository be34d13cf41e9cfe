"""Session 13: round 9's open cases, each fixed and pinned here (docs/reliability.md, round 9
and round 10). The train case (its gaps table replaced mid-run) is in
``test_round9.py::test_an_input_replaced_while_the_stage_reads_it_is_refused``."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.helpers import CliResult
from tests.reliability.conftest import REPO, call

PAPER = REPO / "pipelines" / "paper.yaml"


def _one_line(done: CliResult) -> str:
    lines = done.err.strip().splitlines()
    assert done.code == 2 and len(lines) == 1, done.err
    assert lines[0].startswith("pedcli: error: ")
    return lines[0]


def test_run_dry_run_refuses_a_simulator_format_that_is_not_a_choice(
        capsys: pytest.CaptureFixture[str]) -> None:
    """``simulate --format`` was free text, checked when the stage ran: on main 7c95e2f
    ``pedcli run paper.yaml --dry-run --set sim.format=csvx`` listed the stages, exit 0."""
    line = _one_line(call(["run", str(PAPER), "--dry-run", "--set", "sim.format=csvx"], capsys))
    assert "paper.yaml: stages.sim:" in line and "'--format'" in line and "csvx" in line
    assert "'mcap', 'csv'" in line
    done = call(["run", str(PAPER), "--dry-run", "--set", "sim.format=csv"], capsys)
    assert done.code == 0, done.err


@pytest.mark.parametrize("fmt", ["csvx", "MCAP", ""])
def test_simulate_refuses_another_format_before_any_work(
        fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line(call(["simulate", "-n", "1", "--out", str(tmp_path / "o"), "--format",
                           fmt], capsys))
    assert "'--format'" in line
    assert not (tmp_path / "o").exists()


def test_a_warning_before_a_refusal_is_part_of_the_one_error_line(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A ``convert tracks`` source whose line breaks were lost: its warning (no line end) and
    the refusal (no pedestrian samples) were two stderr lines on main 7c95e2f. Now one line:
    the refusal, then the warnings it came after."""
    from tests.reliability.hostile import TRACKS_SPEC

    for kind in ("ped", "veh"):
        shutil.copy(shared_data / "dut" / f"intersection_02_traj_{kind}_filtered.csv",
                    tmp_path / f"{kind}.csv")
    ped = tmp_path / "ped.csv"
    ped.write_bytes(ped.read_bytes().replace(b"\r", b"").replace(b"\n", b" ") + b" " * 100)
    (tmp_path / "spec.yaml").write_text(TRACKS_SPEC)
    line = _one_line(call(["convert", "tracks", str(tmp_path / "spec.yaml"), "--out",
                           str(tmp_path / "out")], capsys))
    assert re.search(r"spec\.yaml: sessions\[0\]: no pedestrian samples .*\(warned before: "
                     rf"{re.escape(str(ped))}: the last line \(1\) has no line end", line), line
    assert not (tmp_path / "out").exists()


def test_warnings_of_a_run_that_succeeds_are_still_printed(
        valid: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The warnings are kept until the command ends, not dropped: an ingest of a session
    with a sample twice repairs it, warns (a line naming the session) and exits 0."""
    session = tmp_path / "session"
    shutil.copytree(valid["csv_session"], session)
    lines = (session / "pedestrian.csv").read_text().splitlines(keepends=True)
    lines.insert(30, lines[30])
    (session / "pedestrian.csv").write_text("".join(lines))
    done = call(["ingest", str(session), "--out", str(tmp_path / "t")], capsys)
    assert done.code == 0, done.err
    warned = [x for x in done.err.splitlines() if x.startswith("warning:")]
    assert any(f"{session}: pedestrians: removed 1 duplicated sample" in x for x in warned)


def _fifo(folder: Path) -> Path:
    os.mkfifo(folder / "fifo.csv")
    return folder / "fifo.csv"


def _dangling(folder: Path) -> Path:
    os.symlink(folder / "gone.csv", folder / "l.csv")
    return folder / "l.csv"


@pytest.mark.parametrize("make, said", [
    (lambda _p: Path("/dev/zero"), "is a character device, not a file"),
    (_fifo, "is a named pipe (FIFO), not a file"),
    (_dangling, "is a broken symbolic link"),
], ids=["character device", "named pipe", "broken symlink"])
def test_a_pipeline_input_that_is_no_file_says_what_it_is(
        make: Callable[[Path], Path], said: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """``--set vavi=/dev/zero`` said "'/dev/zero' does not exist and no stage writes it" on
    main 7c95e2f. Now it says what the path is."""
    path = make(tmp_path)
    line = _one_line(call(["run", str(PAPER), "--dry-run", "--set", f"vavi={path}"], capsys))
    assert f"'{path}' {said}" in line and "does not exist" not in line.split(said)[0]


_HASH = re.compile(r"(?<![0-9a-zA-Z/])(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,12}"
                   r"(?![0-9a-zA-Z])")


def test_every_commit_docs_reliability_cites_is_on_main() -> None:
    """docs/reliability.md cited round 9's after-measurement as branch 26bd4c9 (its landing
    rebased it to 2e568e0) and round 8's before as 617c039 (6e6407f): commits no clone of
    main holds. Every commit the page names must be in the history of this checkout."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    shallow = subprocess.run(["git", "rev-parse", "--is-shallow-repository"], cwd=REPO,
                             capture_output=True, text=True)
    if shallow.returncode or shallow.stdout.strip() != "false":
        pytest.skip("a shallow clone does not hold the history")
    text = (REPO / "docs" / "reliability.md").read_text(encoding="utf-8")
    cited = sorted(set(_HASH.findall(text)))
    assert cited, "the page cites no commit (the pattern is wrong)"
    off = [h for h in cited if subprocess.run(
        ["git", "merge-base", "--is-ancestor", h, "HEAD"], cwd=REPO,
        capture_output=True).returncode != 0]
    assert not off, f"commits cited in docs/reliability.md not in HEAD's history: {off}"
