"""Round 12 (docs/reliability.md, round 12): what round 11 left not caught, and a fresh
round of cases over every command a researcher runs. MCAP logs are the sample session
``p01-aggressive`` rewritten with the ``mcap`` package's writer (:func:`write_json_mcap`);
no dataset is fetched."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import CliResult, write_json_mcap
from tests.reliability.conftest import REPO, call
from tests.reliability.conftest import refused_one_line as _refused

SAMPLE_MCAP = REPO / "sample_logs" / "mcap" / "p01-aggressive.mcap"
S = 1_000_000_000  # ns


def _messages() -> list[tuple[str, int, bytes]]:
    from mcap.reader import make_reader

    with open(SAMPLE_MCAP, "rb") as fh:
        return [(ch.topic, m.log_time, m.data)
                for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


def _ingest(tmp_path: Path, name: str, msgs: list[tuple[str, int, bytes]],
            capsys: pytest.CaptureFixture[str]) -> tuple[CliResult, Path]:
    path = write_json_mcap(tmp_path / f"{name}.mcap", msgs)
    out = tmp_path / f"{name}-tracks"
    return call(["ingest", str(path), "--out", str(out)], capsys), out


def test_a_clock_set_back_is_named_as_such_not_as_other_units(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every topic's log times step back 20 s half-way through the log (a recorder whose
    clock was set back). On main 7a5370f refused, but blamed on units: "the median
    pedestrian moves at 18.63 m/s ...: positions in other units than metres ...?". Now the
    line names the step back (in the file's order: a recorder's own reordering, or a topic
    written backwards, steps back one message at a time and is put in order as before)."""
    msgs = _messages()
    half = msgs[len(msgs) // 2][1]
    back = [(topic, t - (20 * S if t >= half else 0), d) for topic, t, d in msgs]
    done, out = _ingest(tmp_path, "back", back, capsys)
    line = _refused(done, out)
    assert "back.mcap: pedestrians: the times step back by 19.9" in line
    assert "(the clock was set back?)" in line and "other units" not in line
    ped = [m for m in msgs if m[0] == "/pedestrian/state"]
    reversed_ped = [m for m in msgs if m[0] != "/pedestrian/state"] + ped[::-1]
    done, out = _ingest(tmp_path, "reversed", reversed_ped, capsys)
    assert done.code == 0, done.err
    assert "pedestrians: put 1312 out-of-order sample(s) back in time order\n" in done.err
    assert "clock set back" not in done.err


@pytest.mark.parametrize("topic", ["/vehicle/state", "/pedestrian/state"])
@pytest.mark.parametrize("step", [5, -3])
def test_one_topic_whose_clock_steps_is_refused(
        topic: str, step: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """One topic's log times step 5 s forward (or 3 s back) half-way through the log, the
    others' not (that sensor's clock), the messages written as they arrived. On main
    7a5370f exit 0 without a word (the features found 4 gaps, vehicles stepped, or 5,
    pedestrian stepped, instead of the log's 6), or the 3 s back put in order with a
    warning of out-of-order samples. The pedestrian waits at the step: its track cannot
    tell; the file's order does (pedcli.io.clock): one line naming the topic. A real 5 s
    dropout of the same topic (the messages lost) is read as before."""
    msgs = _messages()
    half = msgs[len(msgs) // 2][1]
    stepped = [(tp, t + (step * S if tp == topic and t >= half else 0), d) for tp, t, d in msgs]
    done, out = _ingest(tmp_path, "stepped", stepped, capsys)
    line = _refused(done, out)
    moved = re.search(rf"stepped\.mcap: the times of {topic} move ([-+][0-9.]+) s against", line)
    assert moved and abs(float(moved.group(1)) - step) < 0.05, line
    assert "in the file their messages come in turn, as they arrived: one topic's clock " \
        "stepped?" in line
    lost = [(tp, t, d) for tp, t, d in msgs if not (tp == topic and half <= t < half + 5 * S)]
    done, out = _ingest(tmp_path, "lost", lost, capsys)
    assert done.code == 0 and "stepped" not in done.err and "jump" not in done.err, done.err


def test_the_whole_logs_clock_stepping_an_hour_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Every topic's log times step an hour forward half-way (same gaps, shifted; a
    crossing over the step would last an hour). On main 7a5370f exit 0 without a word.
    Every topic moves alike, so the file's order cannot tell; the tracks do: vehicles that
    drive at 15 m/s up to a hole of an hour and are then where they were."""
    msgs = _messages()
    half = msgs[len(msgs) // 2][1]
    done, out = _ingest(tmp_path, "hour", [(tp, t + (3600 * S if t >= half else 0), d)
                                           for tp, t, d in msgs], capsys)
    line = _refused(done, out)
    assert "hour.mcap: vehicles: 5 time jump(s) in the vehicles' samples: " in line
    assert "is not seen for 3600." in line
    done, out = _ingest(tmp_path, "same", msgs, capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


@pytest.mark.parametrize("name", ["vehicles.csv", "pedestrian.csv"])
def test_a_csv_session_whose_times_jump_forward_is_refused(
        name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A CSV session (no file order across streams) whose ``vehicles.csv`` or
    ``pedestrian.csv`` times jump 5 s forward from a row on, while the agents move. On main
    7a5370f exit 0 without a word. Now the agents that move before and after a hole of 5 s
    but are found again where they were are a time jump: one line naming the file. The
    same rows left out (a dropout) are read."""
    import shutil

    import pandas as pd

    src = REPO / "sample_logs" / "csv" / "p01-normal"
    for case in ("jump", "drop"):
        session = tmp_path / case / "p01-normal"
        shutil.copytree(src, session)
        df = pd.read_csv(session / name)
        t = df["t_s"].to_numpy()
        if name == "pedestrian.csv":
            v = np.hypot(np.gradient(df["x"].to_numpy(), t), np.gradient(df["y"].to_numpy(), t))
            at = float(t[int(np.flatnonzero((v > 1.0) & (t > t[len(t) // 3]))[30])])
        else:
            at = float(t[len(t) // 2])
        if case == "jump":
            df.loc[df["t_s"] >= at, "t_s"] += 5.0
        else:
            df = df[(df["t_s"] < at) | (df["t_s"] >= at + 5.0)]
        df.to_csv(session / name, index=False)
        out = tmp_path / case / "tracks"
        done = call(["ingest", str(session), "--out", str(out)], capsys)
        if case == "jump":
            line = _refused(done, out)
            kind = name.split(".")[0].rstrip("s")
            assert f"p01-normal/{name}: {kind}s: " in line, line
            assert f"time jump(s) in the {kind}s' samples" in line and "is not seen for 5." in line
        else:
            assert done.code == 0 and "jump" not in done.err, done.err


# --- pipelines: a dependency rewritten with its size and modification time kept -------------

def _pipeline(tmp_path: Path) -> tuple[Path, Path]:
    import shutil

    logs = tmp_path / "logs"
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", logs / "p01-normal")
    pipe = tmp_path / "p.yaml"
    pipe.write_text(f"work: {tmp_path / 'work'}\nvars:\n  logs: {logs}\nstages:\n  ingest:\n"
                    "    command: ingest ${logs} --out ${out}\n    out: ${work}/tracks\n"
                    "    deps: [\"${logs}\"]\n", encoding="utf-8")
    return pipe, logs / "p01-normal" / "pedestrian.csv"


def _same_size_other_bytes(path: Path) -> None:
    """``path`` rewritten with other bytes of the same length, its modification time put
    back (``cp -p``, ``rsync -t``, ``touch -r``)."""
    st = path.stat()
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    head, body = lines[0], lines[1:]
    # the last two samples swap places: same bytes, other order; then one digit changed
    body[-1], body[-2] = body[-2], body[-1]
    new = head + "".join(body)
    k = new.rindex("5") if "5" in new[len(head):] else None
    assert k is not None
    new = new[:k] + "6" + new[k + 1:]
    assert len(new.encode()) == st.st_size and new != text
    path.write_text(new, encoding="utf-8")
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert path.stat().st_size == st.st_size and path.stat().st_mtime_ns == st.st_mtime_ns


def test_a_dependency_rewritten_with_its_size_and_time_kept_reruns_its_stage(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A logs file rewritten with other bytes of the same size and its modification time
    put back. On main 7a5370f ``pedcli run --dry-run`` said "up to date" and the tracks kept
    the old numbers (doit's checker trusts an unchanged modification time). Now the change
    time (which every write moves and no program sets) is in the check: the stage reruns.
    A file only touched or chmod-ed (same bytes) is hashed and found the same."""
    pipe, ped = _pipeline(tmp_path)
    assert call(["run", str(pipe), "--quiet"], capsys).code == 0
    tracks = tmp_path / "work" / "tracks" / "pedestrians.parquet"
    before = tracks.read_bytes()
    os.chmod(ped, 0o600)
    done = call(["run", str(pipe), "--dry-run"], capsys)
    assert done.code == 0 and "up to date" in done.out, done.out
    _same_size_other_bytes(ped)
    done = call(["run", str(pipe), "--dry-run"], capsys)
    assert done.code == 0, done.err
    assert "would run" in done.out and "input changed" in done.out, done.out
    assert call(["run", str(pipe), "--quiet"], capsys).code == 0
    assert tracks.read_bytes() != before
    done = call(["run", str(pipe), "--dry-run"], capsys)
    assert "up to date" in done.out, done.out


def test_an_output_rewritten_with_its_size_and_time_kept_reruns_its_stage(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The same for an output (the stage's record of what it wrote): on main 7a5370f a
    ``ingest_report.json`` rewritten with its size and time kept was taken as the stage's."""
    pipe, _ = _pipeline(tmp_path)
    assert call(["run", str(pipe), "--quiet"], capsys).code == 0
    report = tmp_path / "work" / "tracks" / "ingest_report.json"
    st = report.stat()
    text = report.read_text(encoding="utf-8")
    swapped = text.replace('"kept"', '"kEpt"', 1)
    assert swapped != text
    report.write_text(swapped, encoding="utf-8")
    os.utime(report, ns=(st.st_atime_ns, st.st_mtime_ns))
    from pedcli.pipeline import engine
    from pedcli.pipeline.spec import load_pipeline

    row, = engine.plan(load_pipeline(pipe, root=tmp_path))
    assert row.status == "would run" and row.reason.startswith(
        "output changed since the stage wrote it: "), row
    assert row.reason.endswith("tracks/ingest_report.json"), row


# --- convert tracks: a tracker reusing an id inside one file ---------------------------------

def test_an_id_not_seen_for_seconds_inside_one_file_is_warned(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """DUT clip 02's pedestrians again 400 frames (16.7 s) later under the same ids, in the
    same file: a tracker that recycles ids. On main 7a5370f exit 0 without a word (each id
    one pedestrian walking back to where it started at a walking pace). Now a warning
    naming the ids and the longest absence; every row is still written (a person lost
    behind a bus is one person); clip 02 as it is: no warning."""
    import pandas as pd

    from tests.reliability.test_round11 import _clip02, _spec

    ped, veh = _clip02(shared_data)
    twice = pd.concat([ped, ped.assign(frame=ped["frame"] + 400)])
    sources = [{"files": "p.csv", "agent": "pedestrian"}, {"files": "v.csv", "agent": "vehicle"}]
    spec = _spec(tmp_path, {"p.csv": twice, "v.csv": veh}, sources)
    out = tmp_path / "logs"
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1, done.err
    assert "pedestrian id(s) 0, 1, 2, 3 are not seen for 5 s or longer inside one file" in \
        warned[0], warned[0]
    assert "if the tracker gives a lost id to a new agent, give the later rows other ids" in \
        warned[0]
    assert len(pd.read_csv(out / "s1" / "pedestrian.csv")) == 2 * len(ped)
    spec = _spec(tmp_path, {"p.csv": ped}, sources)
    done = call(["convert", "tracks", str(spec), "--out", str(tmp_path / "logs2")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


# --- ROS 2 bags (CDR) through a topic map, as ros2 bag record writes them -------------------

def _ros2_bag(path: Path, ped_step_s: float = 0.0, messages: int | None = None) -> Path:
    """A pedestrian's PoseStamped at 30 Hz and a car's Odometry at 10 Hz for 20 s, written
    as they arrive (log time = the header stamp + a few ms: ros2 bag record), in 4 kB
    chunks; the pedestrian's header stamps step ``ped_step_s`` at 10 s (that sensor's
    clock); ``messages``: the recorder killed after that many (no summary, no footer)."""
    from mcap_ros2.writer import Writer

    from tests.ingest.ros2_bag import ODOMETRY, POSE_STAMPED, SCENE, T0_NS, _stamp

    still = {"orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    rows: list[tuple[int, str, int, dict]] = []
    for k in range(600):
        t = T0_NS + round(k * 1e9 / 30)
        stamp = t + (round(ped_step_s * S) if k >= 300 else 0)
        rows.append((t + 5_000_000, "/ped/pose", k, {
            "header": {"stamp": _stamp(stamp), "frame_id": "map"},
            "pose": {"position": {"x": 10.0 + 0.1 * k / 30, "y": 9.0 - 1.2 * k / 30, "z": 0.0},
                     **still}}))
    for k in range(200):
        t = T0_NS + k * 100_000_000
        twist = {"linear": {"x": 0.0, "y": 8.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0,
                                                                      "z": 0.0}}
        rows.append((t + 2_000_000, "/av/odom", k, {
            "header": {"stamp": _stamp(t), "frame_id": "map"}, "child_frame_id": "av1",
            "pose": {"pose": {"position": {"x": 11.75, "y": -20.0 + 0.8 * k, "z": 0.0}, **still},
                     "covariance": [0.0] * 36},
            "twist": {"twist": twist, "covariance": [0.0] * 36}}))
    rows.sort(key=lambda r: r[0])
    fh = open(path, "wb")  # noqa: SIM115 (a killed recorder does not close it properly)
    w = Writer(fh, chunk_size=4096)
    schemas = {"/ped/pose": w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED),
               "/av/odom": w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY)}
    for log_time, topic, _, msg in rows[:messages]:
        w.write_message(topic, schemas[topic], msg, log_time=log_time)
    if messages is None:
        w.finish()
    fh.close()
    path.with_name(f"{path.stem}.scene.json").write_text(json.dumps(SCENE), encoding="utf-8")
    return path


def test_a_ros2_bag_whose_sensor_clock_steps_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A ROS 2 bag whose pedestrian tracker's header stamps (the time the topic map reads)
    step 5 s forward half-way, the recorder's log times not. On main 7a5370f exit 0
    without a word (a 5 s hole in the walk). Now one line naming both topics (two streams:
    either clock may have stepped)."""
    from tests.ingest.ros2_bag import TOPIC_MAP

    tmap = tmp_path / "map.yaml"
    tmap.write_text(TOPIC_MAP, encoding="utf-8")
    bag = _ros2_bag(tmp_path / "stepped.mcap", ped_step_s=5.0)
    out = tmp_path / "tracks"
    line = _refused(call(["ingest", str(bag), "--topics", str(tmap), "--out", str(out)],
                         capsys), out)
    assert "stepped.mcap: the times of /ped/pose and /av/odom move 4.9" in line
    assert "(streams of the topic map map.yaml)" in line
    done = call(["ingest", str(_ros2_bag(tmp_path / "ok.mcap")), "--topics", str(tmap),
                 "--out", str(out)], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


def test_a_ros2_bag_of_a_killed_recorder_is_read_with_a_warning(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``ros2 bag record`` killed after 400 of 800 messages: complete chunks, no summary,
    no footer. On main 7a5370f ``--topics`` refused the whole bag (``cannot read this MCAP
    file (RecordLengthLimitExceeded ...)``) while the default contract's reader recovers
    such files. Now the complete chunks' messages are read, with one warning counting
    them; ``--strict`` refuses."""
    import pyarrow.parquet as pq

    from tests.ingest.ros2_bag import TOPIC_MAP

    tmap = tmp_path / "map.yaml"
    tmap.write_text(TOPIC_MAP, encoding="utf-8")
    bag = _ros2_bag(tmp_path / "killed.mcap", messages=400)
    out = tmp_path / "tracks"
    done = call(["ingest", str(bag), "--topics", str(tmap), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if "truncated or corrupt MCAP" in ln]
    assert len(warned) == 1 and "killed.mcap: truncated or corrupt MCAP: recovered " in \
        warned[0], done.err
    n = int(re.search(r"recovered (\d+) complete", warned[0]).group(1))  # type: ignore[union-attr]
    assert 300 < n < 400
    rows = (pq.read_metadata(out / "pedestrians.parquet").num_rows
            + pq.read_metadata(out / "vehicles.parquet").num_rows)
    assert rows == n
    strict = tmp_path / "strict"
    line = _refused(call(["ingest", str(bag), "--topics", str(tmap), "--out", str(strict),
                          "--strict"], capsys), strict)
    assert "truncated or corrupt MCAP" in line


# --- part 2: a fresh round (logs folders, DUT folders and gaps tables by hand) --------------

def test_archives_and_streams_saved_in_other_formats_are_warned(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A logs folder holding one MCAP session, a ZIP of more sessions, and a CSV session
    whose vehicles were saved as ``vehicles.xlsx`` and gaze as ``gaze.txt``. On main 7a5370f
    exit 0: the session read without vehicles or gaze, the archive skipped, not a word (the
    same with the CSV session given itself). Now one warning naming each file and why
    (``--strict`` refuses)."""
    import shutil

    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(SAMPLE_MCAP, logs / "p01.mcap")
    shutil.make_archive(str(logs / "more"), "zip", REPO / "sample_logs" / "csv")
    session = logs / "p02-normal"
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", session)
    (session / "vehicles.csv").rename(session / "vehicles.xlsx")
    (session / "gaze.csv").rename(session / "gaze.txt")
    out = tmp_path / "tracks"
    done = call(["ingest", str(logs), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if "not read" in ln]
    assert len(warned) == 1, done.err
    for part in ("3 file(s) found here hold data that is not read",
                 "more.zip (an archive: ingest does not open archives; unpack it)",
                 "p02-normal/vehicles.xlsx (a CSV session reads vehicles.csv, not vehicles.xlsx)",
                 "p02-normal/gaze.txt (a CSV session reads gaze.csv, not gaze.txt)"):
        assert part in warned[0], warned[0]
    done = call(["ingest", str(session), "--out", str(tmp_path / "one")], capsys)
    assert done.code == 0 and "2 file(s) found here hold data that is not read" in done.err, \
        done.err
    strict = tmp_path / "strict"
    line = _refused(call(["ingest", str(session), "--out", str(strict), "--strict"], capsys),
                    strict)
    assert "p02-normal: 2 file(s) found here hold data that is not read" in line
    done = call(["ingest", str(REPO / "sample_logs" / "csv" / "p01-normal"), "--out",
                 str(tmp_path / "sample")], capsys)
    assert done.code == 0 and "not read" not in done.err, done.err


def test_dut_clip_files_convert_dut_does_not_read_are_warned(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A DUT folder holding clip 01, clip 02 in a subfolder, clip 03 named ``Intersection_03_*``
    (a file system or a download that capitalised it) and clip 04 in a ZIP. On main 7a5370f
    exit 0 with clip 01 alone, not a word. Now one warning naming the files not read and
    why; the clips read convert as before; the shared folder: no warning."""
    import shutil
    import zipfile

    dut = shared_data / "dut"
    root = tmp_path / "dut"
    (root / "more").mkdir(parents=True)
    with zipfile.ZipFile(root / "clip04.zip", "w") as z:
        for f in sorted(dut.glob("intersection_04_*")):
            z.write(f, f.name)
    for f in sorted(dut.glob("intersection_0[123]_*")):
        clip = f.name[len("intersection_"):len("intersection_") + 2]
        if clip == "01":
            shutil.copy(f, root / f.name)
        elif clip == "02":
            shutil.copy(f, root / "more" / f.name)
        else:
            shutil.copy(f, root / f.name.replace("intersection", "Intersection"))
    out = tmp_path / "logs"
    done = call(["convert", "dut", str(root), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1, done.err
    for part in ("3 clip(s) or archive(s) found here look like DUT clips but are not read: ",
                 "Intersection_03_* (4 file(s), named in other case than intersection_NN_*)",
                 "clip04.zip (an archive: convert dut does not open archives; unpack it)",
                 "more/intersection_02_* (4 file(s), in a subfolder: convert dut reads the DUT "
                 "folder's own files)"):
        assert part in warned[0], warned[0]
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["dut-01"]
    done = call(["convert", "dut", str(dut), "--out", str(tmp_path / "all")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err


def test_participant_ids_that_differ_by_spaces_are_refused(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The shared VR table with every second row of p03 written ``p03 `` (a trailing space
    from a spreadsheet edit: invisible there). On main 7a5370f exit 0: 11 participants, p03
    on both sides of the participant-grouped folds, no word. Now one line naming both ids;
    ``P03`` against ``p03`` (letter case only) is a warning."""
    import pandas as pd

    gaps = pd.read_csv(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    half = (gaps["participant_id"] == "p03") & (gaps.index % 2 == 0)
    for name, other in (("space", "p03 "), ("case", "P03")):
        table = gaps.copy()
        table.loc[half, "participant_id"] = other
        path = tmp_path / f"{name}.csv"
        table.to_csv(path, index=False)
        out = tmp_path / name
        argv = ["train", str(path), "--out", str(out), "--split", "participant", "--repeats",
                "1", "--no-ranking", "--models", "svm"]
        if name == "space":
            line = _refused(call(argv, capsys), out)
            assert ("space.csv: gaps table: column participant_id: 'p03' and 'p03 ' differ "
                    "only by spaces around them") in line
        else:
            done = call(argv, capsys)
            assert done.code == 0, done.err
            assert "'P03' and 'p03' differ only in letter case: read as different ids" in \
                done.err


def test_compare_against_itself_is_warned(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``compare F --hdv F`` (or ``--hdv`` a copy of F): on main 7a5370f exit 0, every KL
    divergence 0 and one study drawn twice under two labels, no word. Now one warning
    naming the file (pedcli's own tests compare a study with itself on purpose)."""
    import shutil

    tracks, feats = tmp_path / "tracks", tmp_path / "features"
    assert call(["ingest", str(REPO / "sample_logs"), "--out", str(tracks)], capsys).code == 0
    assert call(["features", str(tracks), "--out", str(feats)], capsys).code == 0
    shutil.copytree(feats, tmp_path / "copy")
    for k, (other, what) in enumerate(((feats, "is the study's own"), (
            tmp_path / "copy", "holds the same bytes as the study's "))):
        done = call(["compare", str(feats), "--hdv", str(other), "--out",
                     str(tmp_path / f"cmp{k}"), "--bootstrap", "10"], capsys)
        assert done.code == 0, done.err
        warned = [ln for ln in done.err.splitlines() if "--hdv" in ln]
        assert len(warned) == 1, done.err
        assert f"crossings.parquet: --hdv: this crossings table {what}" in warned[0]
        assert "the study is compared with itself (every KL divergence 0)" in warned[0]
