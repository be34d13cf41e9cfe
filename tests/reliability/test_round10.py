"""Session 13: round 9's open cases, each fixed and pinned here (the train case, its gaps
table replaced mid-run, is in
``test_round9.py::test_an_input_replaced_while_the_stage_reads_it_is_refused``), and round
10: real data shaped like the data we do not have (``tests/reliability/realdata10.py``:
more VR participants, other DUT clip numbers and counts, other ratio files), through the
real-data paths and the pipelines (docs/reliability.md, round 10)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.helpers import CliResult
from tests.reliability import realdata10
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


# ------------------------------------------------------------------ round 10: unseen real data
# (tests/reliability/realdata10.py; docs/reliability.md, round 10)

_VR: dict[str, realdata10.VrCase] = {}


def _vr_case(name: str, shared: Path, factory: pytest.TempPathFactory) -> realdata10.VrCase:
    if name not in _VR:
        _VR.update(realdata10.vr_cases(shared, factory.mktemp("vr10"), only=[name]))
    return _VR[name]


# quick: the case holding most of the others, and the refusal; the rest are slow (1-4 s each)
_VR_QUICK = (realdata10.COMBINED, "three rows without a participant id")
_DUT_QUICK = ("one clip", "ratio file: CRLF", "ratio file: two numbers",
              "ratio file: metres per pixel")


def _params(names: list[str], quick: tuple[str, ...]) -> list[object]:
    return [pytest.param(n, marks=() if n in quick else pytest.mark.slow) for n in names]


@pytest.mark.parametrize("name", _params(realdata10.VR_NAMES, _VR_QUICK))
def test_vr_gap_tables_of_other_shapes_are_read_whole(
        name: str, shared_data: Path, tmp_path_factory: pytest.TempPathFactory) -> None:
    """36-40 participants, other id spellings, column orders, extra columns, a participant
    with no accepted gap or one row, other labels and conditions, shuffled rows, Parquet:
    every row read with its features, the wait made causal row by row as in the shared
    table, every row in one participant / crossing fold (or a one-line refusal naming the
    column)."""
    case = _vr_case(name, shared_data, tmp_path_factory)
    assert not realdata10.check_vr(case)


@pytest.mark.parametrize("name", _params(realdata10.DUT_NAMES, _DUT_QUICK))
def test_dut_folders_of_other_shapes_convert_whole(
        name: str, shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
        ) -> None:
    """Clips numbered 11-17, 001-010, 101-103, 1-9; 1, 3 or 14 clips; a clip twice or a
    quarter as long, every third frame, frames from 0; ratio files in other shapes: every
    clip a session, every sample written or listed as left out, through ingest and
    features (or one line naming the ratio file)."""
    case = realdata10.dut_cases(shared_data, tmp_path / "src", only=[name])[name]
    assert not realdata10.check_dut(case, tmp_path / "work", lambda *a: call(list(a), capsys))


def test_paper_pipeline_plans_on_other_real_data(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``pedcli run pipelines/paper.yaml --dry-run`` pointed at a 37-participant VR table and
    DUT clips 11-17: every stage planned, none refused."""
    vr = realdata10.vr_cases(shared_data, tmp_path / "vr", only=[realdata10.COMBINED])
    dut = realdata10.dut_cases(shared_data, tmp_path / "dut", only=["clips numbered 11-17"])
    done = call(["run", str(PAPER), "--dry-run", "--set", f"vavi={vr[realdata10.COMBINED].path}",
                 "--set", f"dut={dut['clips numbered 11-17'].folder}", "--set",
                 f"work={tmp_path / 'work'}"], capsys)
    assert done.code == 0, done.err
    assert "dut-convert" in done.out and "vr-participant" in done.out
    assert not (tmp_path / "work" / "vr").exists()


@pytest.mark.slow
def test_dut_pipeline_runs_on_three_digit_clips_and_a_13_participant_table(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``pedcli run pipelines/dut.yaml`` on clips 101-103 and a gaps table of 13 participants
    (one without an accepted gap, one with a single row): every stage runs, every clip is
    predicted and held out (the pipeline's tuning clips 01-05 are not here: one warning),
    the report names no tuning clip."""
    vr = realdata10.vr_cases(shared_data, tmp_path / "vr", only=[realdata10.SMALL])
    dut = realdata10.dut_cases(shared_data, tmp_path / "dut", only=["clips numbered 101-103"])
    work = tmp_path / "work"
    done = call(["run", str(REPO / "pipelines" / "dut.yaml"), "--quiet",
                 "--set", f"gaps={vr[realdata10.SMALL].path}",
                 "--set", f"dut={dut['clips numbered 101-103'].folder}",
                 "--set", f"work={work}"], capsys)
    assert done.code == 0, done.err
    params = json.loads((work / "model" / "classifier_metrics.json").read_text())["protocol"]
    assert (params["n_participants"], params["n_rows"]) == (
        vr[realdata10.SMALL].participants, vr[realdata10.SMALL].rows)
    breakdown = json.loads((work / "breakdown" / "dut_breakdown.json").read_text())
    assert breakdown["held_out"]["sessions"] == ["dut-101", "dut-102", "dut-103"]
    report = (work / "report" / "report.md").read_text()
    assert "chosen on ;" not in report and "no clip here" in report
