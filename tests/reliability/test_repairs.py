"""Records that can be kept are repaired: a warning naming the file, a count in
ingest_report.json, exit code 0; under --strict the same input is a one-line exit-2 error."""

from __future__ import annotations

import json
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.reliability.conftest import call

Edit = Callable[[list[str]], None]


def _nonfinite(lines: list[str]) -> None:
    lines[10] = "1.0,ped1,nan,2.0"
    lines[11] = "1.1,ped1,inf,-2.0"


def _unsorted(lines: list[str]) -> None:
    lines[20], lines[21] = lines[21], lines[20]


def _duplicated(lines: list[str]) -> None:
    lines.insert(30, lines[30])


def _huge(lines: list[str]) -> None:
    lines[10] = "1.0,ped1,1e308,2.0"
    lines[11] = "1.1,ped1,2.0,-1.7e308"


def _million_times(lines: list[str]) -> None:
    """Ten samples in micrometres read as metres (a million times too large)."""
    for k in range(40, 50):
        t, pid, x, y = lines[k].split(",")
        lines[k] = f"{t},{pid},{float(x) * 1e6},{float(y) * 1e6}"


def _time_in_nanoseconds(lines: list[str]) -> None:
    t, pid, x, y = lines[60].split(",")
    lines[60] = f"{float(t) * 1e9},{pid},{x},{y}"


CASES: list[tuple[str, Edit, str, int]] = [
    ("positions of 1e308 m", _huge, "implausible_dropped", 2),
    ("positions a million times too large", _million_times, "implausible_dropped", 10),
    ("a time a billion times too large", _time_in_nanoseconds, "implausible_dropped", 1),
    ("NaN and inf positions", _nonfinite, "nonfinite_dropped", 2),
    ("unsorted timestamps", _unsorted, "unsorted_reordered", 1),
    ("duplicated timestamps", _duplicated, "duplicates_removed", 1),
]


@pytest.mark.parametrize(("name", "edit", "counter", "count"), CASES,
                         ids=[c[0] for c in CASES])
def test_repairable_pedestrian_samples_are_counted_and_warned(
        name: str, edit: Edit, counter: str, count: int, tmp_path: Path,
        valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    session = tmp_path / "s"
    shutil.copytree(valid["csv_session"], session)
    ped = session / "pedestrian.csv"
    lines = ped.read_text().splitlines()
    edit(lines)
    ped.write_text("\n".join(lines) + "\n")

    result = call(["ingest", str(session), "--out", str(tmp_path / "out")], capsys)
    assert result.code == 0, result.err
    warnings = [w for w in result.err.splitlines() if w.startswith("warning:")]
    assert len(warnings) == 1 and str(session) in warnings[0], result.err
    assert "Traceback" not in result.err
    report = json.loads((tmp_path / "out" / "ingest_report.json").read_text())
    repaired = report["sessions"][0]["streams"]["pedestrians"]["repaired"]
    assert repaired[counter] == count
    assert sum(repaired.values()) == count == report["repaired_records"]

    strict = call(["ingest", str(session), "--out", str(tmp_path / "strict"), "--strict"],
                  capsys)
    lines_err = strict.err.strip().splitlines()
    assert strict.code == 2 and len(lines_err) == 1 and str(session) in lines_err[0]
    assert not (tmp_path / "strict").exists()


def test_session_without_pedestrian_samples_is_kept_with_a_warning(
        tmp_path: Path, valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """A header-only pedestrian.csv is a valid, empty stream: warned, error under --strict."""
    session = tmp_path / "s"
    shutil.copytree(valid["csv_session"], session)
    (session / "pedestrian.csv").write_text("t_s,pedestrian_id,x,y\n")
    result = call(["ingest", str(session), "--out", str(tmp_path / "out")], capsys)
    assert result.code == 0
    assert "no pedestrian samples" in result.err and str(session) in result.err
    strict = call(["ingest", str(session), "--out", str(tmp_path / "strict"), "--strict"],
                  capsys)
    assert strict.code == 2 and len(strict.err.strip().splitlines()) == 1
    assert not (tmp_path / "strict").exists()


def test_implausible_positions_never_reach_features(
        tmp_path: Path, valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """ingest drops them (counted), so features runs without numpy overflow warnings."""
    session = tmp_path / "s"
    shutil.copytree(valid["csv_session"], session)
    ped = session / "pedestrian.csv"
    lines = ped.read_text().splitlines()
    _huge(lines)
    ped.write_text("\n".join(lines) + "\n")
    assert call(["ingest", str(session), "--out", str(tmp_path / "t"), "--quiet"],
                capsys).code == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # an overflow would fail the run
        result = call(["features", str(tmp_path / "t"), "--out", str(tmp_path / "f"),
                       "--quiet"], capsys)
    assert result.code == 0 and result.err == "", result.err


def test_csv_cut_short_is_read_with_a_warning_and_refused_under_strict(
        tmp_path: Path, valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """A CSV cut inside its last row (no line end after it) may still parse: its last value
    may have lost digits. Read as it is with a warning naming the file; --strict refuses."""
    session = tmp_path / "session"
    shutil.copytree(valid["csv_session"], session)
    ped = session / "pedestrian.csv"
    ped.write_bytes(ped.read_bytes()[:-4])  # '...,-36.18\n' -> '...,-36.'
    ok = call(["ingest", str(session), "--out", str(tmp_path / "out")], capsys)
    assert ok.code == 0, ok.err
    warned = [ln for ln in ok.err.splitlines() if ln.startswith("warning: ")]
    assert any("pedestrian.csv" in ln and "cut short" in ln for ln in warned), ok.err
    strict = call(["ingest", str(session), "--out", str(tmp_path / "strict"), "--strict"],
                  capsys)
    assert strict.code == 2 and "cut short" in strict.err, strict.err
    assert not (tmp_path / "strict").exists()
