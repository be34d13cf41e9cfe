"""Round 8 of the reliability work: what the round-8 hostile inputs found (where the outputs
go, what else a command reads), each fixed in the library and pinned here
(docs/reliability.md, round 8)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pedcli.errors import ParameterError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.outdir import MANIFEST, check_out
from tests.reliability.conftest import REPO, call

SIMULATE = ["simulate", "-n", "1", "--conditions", "normal", "--crossings", "1", "--format",
            "csv", "--quiet"]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() and not p.is_symlink()
                                       else b"<other>")
            for p in sorted(root.rglob("*"))}


def test_a_symlinked_folder_inside_out_is_refused_and_nothing_it_points_at_changes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The previous run's session folder swapped for a symbolic link to a folder elsewhere
    (a user saving space, another tool): the next run moved its files through the link,
    overwriting the files there, and removed the previous run's files there (measured:
    the outside folder's pedestrian.csv replaced, its other files deleted). Now: one line
    naming --out and the link, exit 2, before any work; nothing changes on either side."""
    out = tmp_path / "sim"
    first = call([*SIMULATE, "--out", str(out)], capsys)
    assert first.code == 0, first.err
    session = next(p for p in out.iterdir() if p.is_dir())
    elsewhere = tmp_path / "elsewhere"
    shutil.move(str(session), elsewhere)
    (elsewhere / "notes.txt").write_text("the user's\n")
    session.symlink_to(elsewhere)
    before_out, before_elsewhere = _tree(out), _tree(elsewhere)
    second = call([*SIMULATE, "--out", str(out)], capsys)
    lines = second.err.strip().splitlines()
    assert second.code == 2 and len(lines) == 1, second.err
    assert str(out) in lines[0] and "symbolic link" in lines[0] and session.name in lines[0]
    assert _tree(elsewhere) == before_elsewhere
    assert _tree(out) == before_out
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]


def test_a_link_made_during_the_run_is_not_written_or_removed_through(tmp_path: Path) -> None:
    """The same link made after check_out (while the stage works): the move refuses it
    before anything is moved, and the removal of stale files never follows it."""
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    with atomic_outputs(out, "convert tracks") as stage:
        (stage / "s1").mkdir()
        (stage / "s1" / "a.csv").write_text("run 1\n")
        (stage / "s1" / "old.csv").write_text("run 1\n")
    elsewhere.mkdir()
    (elsewhere / "a.csv").write_text("the user's\n")
    (elsewhere / "old.csv").write_text("the user's\n")
    check_out(out, "convert tracks")  # nothing in the way yet
    shutil.rmtree(out / "s1")
    (out / "s1").symlink_to(elsewhere)
    with pytest.raises(ParameterError, match="symbolic link 's1'"), \
            atomic_outputs(out, "convert tracks") as stage:
        (stage / "s1").mkdir()
        (stage / "s1" / "a.csv").write_text("run 2\n")
    with atomic_outputs(out, "convert tracks") as stage:  # s1 is stale: not followed
        (stage / "report.json").write_text("{}\n")
    assert (elsewhere / "a.csv").read_text() == "the user's\n"
    assert (elsewhere / "old.csv").read_text() == "the user's\n"


@pytest.mark.parametrize("entry", ["../victim.txt", "ABSOLUTE", "a/../../victim.txt", "./x",
                                   ""])
def test_a_manifest_listing_a_file_outside_out_is_refused(
        entry: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The manifest (.pedcli-outputs.json) lists the files the next run removes. One that
    names ``../victim.txt`` or an absolute path (hand-edited, copied from elsewhere, another
    tool's) made the next run delete that file outside --out. Now refused with one line
    naming --out and the manifest, exit 2; nothing removed."""
    out = tmp_path / "sim"
    assert call([*SIMULATE, "--out", str(out)], capsys).code == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    manifest = json.loads((out / MANIFEST).read_text())
    manifest["files"].append(str(victim) if entry == "ABSOLUTE" else entry)
    (out / MANIFEST).write_text(json.dumps(manifest))
    before = _tree(out)
    again = call([*SIMULATE, "--out", str(out)], capsys)
    lines = again.err.strip().splitlines()
    assert again.code == 2 and len(lines) == 1, again.err
    assert str(out) in lines[0] and MANIFEST in lines[0]
    assert victim.read_text() == "precious\n"
    assert _tree(out) == before


def test_a_second_run_into_the_same_out_while_one_runs_is_refused(tmp_path: Path) -> None:
    """Two runs writing one --out at once each moved their files in: the folder could end
    with some files of each and a manifest listing one run's. Now the run that starts while
    another holds the folder's staging lock is refused (one line naming --out and the other
    run's pid) and writes nothing; the first completes alone."""
    out = tmp_path / "out"
    with atomic_outputs(out, "features") as first:
        (first / "a.txt").write_text("first\n")
        with pytest.raises(ParameterError, match=r"being written by another pedcli run "
                                                 rf"\(pid {os.getpid()};"), \
                atomic_outputs(out, "features") as second:
            (second / "a.txt").write_text("second\n")
    assert (out / "a.txt").read_text() == "first\n"
    assert json.loads((out / MANIFEST).read_text())["files"] == ["a.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_run_in_another_process_holds_out_until_it_ends(tmp_path: Path) -> None:
    """The lock is the kernel's (flock on the staging folder): a run in another process is
    seen while it lasts; once that process is gone (killed: its staging folder left), the
    next run proceeds and removes the left folder. A sibling ``out.1`` being written does
    not hold ``out``."""
    out = tmp_path / "out"
    code = ("import sys, time\nfrom pedcli.io.atomic import atomic_outputs\n"
            f"with atomic_outputs({str(out) + '.1'!r}, 'features'):\n"
            f" with atomic_outputs({str(out)!r}, 'features') as s:\n"
            "  print('holding', flush=True); sys.stdin.readline()\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "holding"
        with pytest.raises(ParameterError, match=rf"pid {child.pid};"), \
                atomic_outputs(out, "features"):
            pass
        with atomic_outputs(tmp_path / "out.2", "features") as other:  # a sibling: free
            (other / "b.txt").write_text("b\n")
    finally:
        child.kill()
        child.wait(timeout=60)
    left = [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
    assert len(left) == 2  # the killed child's staging folders of out and out.1
    with atomic_outputs(out, "features") as stage:
        (stage / "a.txt").write_text("after\n")
    assert (out / "a.txt").read_text() == "after\n"
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".out.")
            and not p.name.startswith(".out.1.")] == []


@pytest.fixture(scope="module")
def comparison(valid: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A compare run's output folder (a results folder for report)."""
    from pedcli.compare.stage import run_compare

    out = tmp_path_factory.mktemp("round8") / "comparison"
    run_compare(valid["features"], out, bootstrap=0)
    return out


@pytest.mark.parametrize("name", ["gap_cdf.png", "walking_speed.csv", "params.json"])
@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
def test_report_refuses_a_pipe_or_device_named_like_a_result(
        name: str, special: str, comparison: Path, tmp_path: Path) -> None:
    """report hashed (and embedded) every result file it found: a FIFO named gap_cdf.png
    blocked it for ever, a link to /dev/zero never ended (round 7 checked the JSON results
    only). Now every collected file is checked first: one line naming it, exit 2, at once.
    Real processes with a time limit."""
    res = tmp_path / "results"
    shutil.copytree(comparison, res / "comparison")
    place = res / "comparison" / name
    place.unlink()
    if special == "fifo":
        os.mkfifo(place)
    else:
        place.symlink_to(special)
    done = subprocess.run([sys.executable, "-m", "pedcli", "report", str(res), "--out",
                           str(tmp_path / "rep"), "--quiet"], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert name in lines[0] and "not a regular file" in lines[0]
    assert not (tmp_path / "rep").exists()


def test_a_run_into_an_out_being_written_is_refused_before_any_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """check_out (every stage, before its work) asks as well: train refused such an --out
    only after training, its progress lines printed before the error (two stderr lines,
    found by the round-8 generator)."""
    import fcntl

    out = tmp_path / "sim"
    staging = tmp_path / f".sim.{os.getpid()}.abcd1234.partial"
    staging.mkdir()
    fd = os.open(staging, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ParameterError, match="being written by another pedcli run"):
            check_out(out, "simulate")
        result = call([*SIMULATE[:-1], "--out", str(out)], capsys)
    finally:
        os.close(fd)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert str(out) in lines[0] and staging.name in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["ingest", "LOGS", "--out", ""], ["features", "", "--out", "OUT"],
    ["report", "", "--out", "OUT"], ["simulate", "-n", "1", "--out", ""],
    ["predict", "TRACKS", "--model", "", "--out", "OUT"],
    ["compare", "FEATURES", "--reference", "", "--out", "OUT"],
    ["run", ""]], ids=lambda a: " ".join(x or repr(x) for x in a))
def test_an_empty_path_is_refused_not_taken_for_the_current_folder(
        argv: list[str], valid: dict[str, Path], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """An empty argument (a shell variable that was never set: ``--out "$OUT"``) is "." to
    pathlib: ``simulate --out ''`` wrote its sessions and a manifest into the current folder
    (which then counted as simulate's output folder), ``report ''`` searched it, ``features
    ''`` read it. Now every path option and argument refuses it: one line, exit 2, nothing
    written."""
    here = tmp_path / "here"
    here.mkdir()
    (here / "notes.txt").write_text("the user's\n")
    monkeypatch.chdir(here)
    subs = {"LOGS": str(valid["csv_session"]), "TRACKS": str(valid["tracks"]),
            "FEATURES": str(valid["features"]), "OUT": str(tmp_path / "out")}
    result = call([subs.get(a, a) for a in argv], capsys)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert "empty" in lines[0]
    assert sorted(p.name for p in here.iterdir()) == ["notes.txt"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("what", ["fifo", "folder", "/dev/zero"])
def test_compare_refuses_a_features_report_that_is_not_a_file(
        what: str, valid: dict[str, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """compare reads features_report.json beside the tables for the study's origin
    (simulated or recorded: every figure's label). A pipe, a device or a folder in its place
    was taken for an absent report: exit 0, the study labelled "unknown origin" (found by
    the round-8 generator). Now refused, naming it."""
    features = tmp_path / "features"
    shutil.copytree(valid["features"], features)
    place = features / "features_report.json"
    place.unlink()
    if what == "fifo":
        os.mkfifo(place)
    elif what == "folder":
        place.mkdir()
    else:
        place.symlink_to(what)
    result = call(["compare", str(features), "--bootstrap", "0", "--out",
                   str(tmp_path / "c")], capsys)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert "features_report.json" in lines[0]
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("damage", ["cut at 30 %", "cut at 90 %", "a byte flipped",
                                    "bytes appended"])
def test_report_refuses_a_damaged_figure(damage: str, comparison: Path, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """report checked a figure's first 8 bytes only: gap_cdf.png cut at 30 % or 90 % was
    embedded as a broken image in report.html and copied to figures/, exit 0, no word (found
    by the round-8 generator). Now every chunk is walked (length, CRC-32, IEND at the end)."""
    res = tmp_path / "results"
    shutil.copytree(comparison, res / "comparison")
    png = res / "comparison" / "gap_cdf.png"
    data = png.read_bytes()
    if damage.startswith("cut"):
        data = data[:int(len(data) * int(damage.split()[2]) / 100)]
    elif damage == "a byte flipped":
        data = data[:len(data) // 2] + bytes([data[len(data) // 2] ^ 1]) + data[len(data) // 2 + 1:]
    else:
        data += b"junk"
    png.write_bytes(data)
    result = call(["report", str(res), "--out", str(tmp_path / "rep")], capsys)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert "gap_cdf.png" in lines[0] and "PNG" in lines[0]
    assert not (tmp_path / "rep").exists()
