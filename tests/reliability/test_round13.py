"""Round 13 (docs/reliability.md, round 13): a fresh round of cases by hand over every
command; the ones that broke a rule. Inputs are the repo's sample logs; no dataset is
fetched."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from tests.reliability.conftest import REPO, call
from tests.reliability.conftest import refused_one_line as _refused

CSV_SESSION = REPO / "sample_logs" / "csv" / "p01-normal"


def _session(tmp_path: Path, case: str) -> Path:
    session = tmp_path / case / "p01-normal"
    shutil.copytree(CSV_SESSION, session)
    return session


def _one_vehicle(session: Path, vehicle: str, **scale: float) -> None:
    """The rows of ``vehicle`` in ``vehicles.csv`` with columns multiplied by ``scale``."""
    df = pd.read_csv(session / "vehicles.csv", dtype={"vehicle_id": str})
    rows = df["vehicle_id"] == vehicle
    assert rows.sum() > 30
    for column, factor in scale.items():
        df.loc[rows, column] = df.loc[rows, column] * factor
    df.to_csv(session / "vehicles.csv", index=False)


@pytest.mark.parametrize(("case", "scale", "expected"), [
    ("kmh", {"speed_mps": 3.6},
     "vehicles: 1 vehicle(s) whose own speed column is not the speed of their positions: "
     "vehicle v0003's is 3.6 times it"),
    ("cm", {"x": 100.0, "y": 100.0},
     "vehicles: 1 of the 14 vehicles move faster than any road vehicle (150 m/s), vehicle "
     "v0003 at 15"),
])
def test_one_agent_in_other_units_than_the_others_is_refused(
        case: str, scale: dict[str, float], expected: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """One vehicle's rows of ``vehicles.csv`` in other units than the other 13 vehicles'
    (its speed column in km/h; its positions in centimetres): a file joined from two
    sources. On main c2a7f80 exit 0 without a word: the checks of round 7 look at the median
    vehicle, which the other 13 keep right; that vehicle's gaps got a speed 3.6 times too
    high, or a vehicle at 1573 m/s. Now every agent is held to the bounds the median is:
    one line naming the file and the vehicle. The untouched session reads without a
    warning (the real DUT clips: fastest pedestrian 2.8 m/s, vehicles' own ratios
    0.75-1.28)."""
    session = _session(tmp_path, case)
    _one_vehicle(session, "v0003", **scale)
    out = tmp_path / case / "tracks"
    line = _refused(call(["ingest", str(session), "--out", str(out)], capsys), out)
    assert line.startswith(f"pedcli: error: {session / 'vehicles.csv'}: {expected}"), line
    good = _session(tmp_path, "good")
    done = call(["ingest", str(good), "--out", str(tmp_path / "good-tracks")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


def test_features_refuses_a_tracks_table_with_one_agent_in_centimetres(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The same vehicle in centimetres in a ``vehicles.parquet`` made by another tool:
    features reads it through the same checks (on c2a7f80: read without a word)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    session = _session(tmp_path, "src")
    tracks = tmp_path / "tracks"
    assert call(["ingest", str(session), "--out", str(tracks), "--quiet"], capsys).code == 0
    table = pq.read_table(tracks / "vehicles.parquet").to_pandas()
    rows = table["vehicle_id"] == "v0003"
    table.loc[rows, ["x_m", "y_m"]] *= 100.0
    pq.write_table(pa.Table.from_pandas(table, preserve_index=False), tracks / "vehicles.parquet")
    out = tmp_path / "features"
    line = _refused(call(["features", str(tracks), "--out", str(out), "--quiet"], capsys), out)
    assert "vehicles.parquet: vehicles table: 1 of the 14 vehicles move faster than any " \
        "road vehicle" in line and "vehicle p01-normal v0003 at" in line, line


def _two_stages(tmp_path: Path, features_first: bool) -> tuple[Path, Path]:
    logs = tmp_path / "logs"
    shutil.copytree(REPO / "sample_logs", logs,
                    ignore=shutil.ignore_patterns("*.md", "params.json", "simulation.json"))
    ingest = ("  ingest:\n    command: ingest ${logs} --out ${out}\n    out: ${work}/tracks\n"
              "    deps: [\"${logs}\"]\n")
    features = ("  features:\n    command: features ${work}/tracks --out ${out}\n"
                "    out: ${work}/features\n")  # no deps: it reads ingest's out all the same
    pipe = tmp_path / "p.yaml"
    pipe.write_text(f"work: {tmp_path / 'work'}\nvars:\n  logs: {logs}\nstages:\n"
                    + (features + ingest if features_first else ingest + features),
                    encoding="utf-8")
    return pipe, logs


@pytest.mark.parametrize("features_first", [False, True])
def test_a_stage_reading_another_stages_out_depends_on_it_without_deps(
        features_first: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A stage whose command reads another stage's ``out`` (``features ${work}/tracks``)
    but whose ``deps`` leave it out. On main c2a7f80, with the stage second in the file,
    the logs losing two of their three sessions reran ingest and left features "up to
    date": a features folder of three sessions beside tracks of one, exit 0, not a word;
    with it first, the run failed (features ran before ingest). Now what a command reads
    inside another stage's out makes that stage upstream, as ``deps`` would."""
    import pyarrow.parquet as pq

    pipe, logs = _two_stages(tmp_path, features_first)
    done = call(["run", str(pipe), "--quiet"], capsys)
    assert done.code == 0, done.err
    shutil.rmtree(logs / "mcap")
    done = call(["run", str(pipe), "--quiet"], capsys)
    assert done.code == 0, done.err
    work = tmp_path / "work"
    tracks = set(pq.read_table(work / "tracks" / "sessions.parquet")
                 .column("session_id").to_pylist())
    features = set(pq.read_table(work / "features" / "actions.parquet")
                   .column("session_id").to_pylist())
    assert tracks == features == {"p01-normal"}
    done = call(["run", str(pipe), "--dry-run"], capsys)
    assert done.code == 0 and "would run" not in done.out, done.out


_GROW: dict[str, object] = {}  # the file the audit hook appends to at its first open
_HOOK: list[bool] = []


def _grow_hook(event: str, args: tuple[object, ...]) -> None:
    import os

    if event != "open" or not _GROW or not args or not isinstance(args[0], str | Path):
        return
    if os.path.realpath(args[0]) == _GROW.get("path"):
        path, data = str(_GROW.pop("path")), _GROW.pop("data")
        assert isinstance(data, bytes)
        with open(path, "ab") as fh:  # the hook is disarmed: this open passes
            fh.write(data)


def _grow_at_first_open(path: Path, data: bytes) -> None:
    """Append ``data`` to ``path`` when pedcli first opens it (a recorder or a logger
    still writing the file while ingest reads it)."""
    import os
    import sys

    if not _HOOK:
        sys.addaudithook(_grow_hook)  # audit hooks cannot be removed: armed per test
        _HOOK.append(True)
    _GROW.update(path=os.path.realpath(path), data=data)


@pytest.mark.parametrize("fmt", ["mcap", "csv"])
def test_a_log_that_grows_while_ingest_reads_it_is_refused(
        fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A log another program is still writing: the MCAP file grows by 200 kB (a
    recorder's next chunks) or ``pedestrian.csv`` by valid rows 60 s later (a logger's)
    as ingest opens it. On main c2a7f80 exit 0 without a word: the MCAP file was read
    with the size ingest saw before (the new bytes never looked at), the CSV's extra
    samples read as part of the session. Now ingest fingerprints every file it reads
    before the reads and checks them after (as features, evaluate, compare and train do):
    one line naming the file."""
    if fmt == "mcap":
        target = tmp_path / "logs" / "p01-aggressive.mcap"
        target.parent.mkdir()
        shutil.copy(REPO / "sample_logs" / "mcap" / target.name, target)
        data = target.read_bytes()[-200_000:]
        logs = target.parent
    else:
        logs = _session(tmp_path, "logs")
        target = logs / "pedestrian.csv"
        rows = pd.read_csv(target).tail(30)
        rows["t_s"] += 60.0
        data = rows.to_csv(header=False, index=False).encode()
    out = tmp_path / "tracks"
    _grow_at_first_open(target, data)
    try:
        done = call(["ingest", str(logs), "--out", str(out)], capsys)
    finally:
        _GROW.clear()
    line = _refused(done, out)
    assert line == (f"pedcli: error: {target}: changed while this run read it (another "
                    "program writing or replacing it?); its outputs would mix two versions "
                    "of it: run again once it is complete"), line
    done = call(["ingest", str(logs), "--out", str(out), "--quiet"], capsys)
    assert done.code == 0, done.err  # complete now: read


def test_a_stage_removed_from_the_pipeline_leaves_its_outputs_with_a_warning(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A pipeline run, then its ``features`` stage removed from the file and the pipeline
    run again. On main c2a7f80 exit 0 without a word: ``work/features`` stays from the
    earlier run beside this run's outputs (a report over the work folder shows it). Now
    one warning naming the stage and its outputs (left as they are: pedcli removes only
    what it knows it wrote and no longer writes, in the stage's own out)."""
    pipe, _ = _two_stages(tmp_path, features_first=False)
    assert call(["run", str(pipe), "--quiet"], capsys).code == 0
    text = pipe.read_text(encoding="utf-8")
    pipe.write_text(text[:text.index("  features:")], encoding="utf-8")
    done = call(["run", str(pipe), "--quiet"], capsys)
    assert done.code == 0, done.err
    assert done.err.strip() == (
        f"warning: {pipe}: stage 'features' of an earlier run is no longer in this pipeline; "
        f"its outputs {tmp_path / 'work' / 'features'}/ (5 files) are left from that run, not "
        "written by this one: remove them if they are not wanted"), done.err
    assert (tmp_path / "work" / "features" / "gaps.parquet").is_file()


def test_convert_tracks_refuses_one_pedestrian_in_centimetres(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """DUT clip 02 under a ``convert tracks`` spec, one pedestrian's positions in
    centimetres (its rows from another source): on main c2a7f80 converted without a word
    (the median pedestrian walks). Now one line naming the file and the pedestrian; the
    clip as it is converts."""
    from tests.reliability.test_round11 import LABELS, _clip02, _one_file, _spec

    ped, veh = _clip02(shared_data)
    rows = _one_file(ped, veh)
    one = rows["id"] == 3
    rows.loc[one, ["x_est", "y_est"]] *= 100.0
    spec = _spec(tmp_path, {"all.csv": rows}, [{"files": "all.csv", "agent": LABELS}])
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(spec), "--out", str(out)], capsys), out)
    assert "all.csv: sessions[0]: " in line and "pedestrian 3 at " in line, line
    assert "faster than anyone runs (12.5 m/s)" in line, line
    spec = _spec(tmp_path, {"all.csv": _one_file(ped, veh)},
                 [{"files": "all.csv", "agent": LABELS}])
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
