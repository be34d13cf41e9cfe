"""Round 11: real-world data from other datasets through ``pedcli convert tracks`` and
recorder-written MCAP logs (docs/reliability.md, round 11). The dataset shapes are built
from DUT clip 02 of ../shared/data (no other dataset is fetched): one file holding every
agent with a class label (the layout of drone datasets such as inD or SDD), per-scene files
that each number their agents from 0 (ETH/UCY-like), a tracker whose class flickers, and an
``exclude_ids`` list that matches nothing."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from tests.helpers import write_json_mcap
from tests.reliability.conftest import REPO, call
from tests.reliability.conftest import refused_one_line as _refused

SCENE_02 = {"crosswalk_centre_m": [16.0467, 9.3846], "road_heading_rad": 1.6041,
            "crosswalk_width_m": 6.0672, "lanes": 2, "lane_width_m": 6.3268, "one_way": False}
LABELS = {"pedestrian": ["ped"], "vehicle": ["veh"]}


def _clip02(shared: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    dut = shared / "dut"
    return (pd.read_csv(dut / "intersection_02_traj_ped_filtered.csv"),
            pd.read_csv(dut / "intersection_02_traj_veh_filtered.csv"))


def _one_file(ped: pd.DataFrame, veh: pd.DataFrame) -> pd.DataFrame:
    """Both kinds in one file, by label, vehicles numbered from 1000 (inD / SDD layout)."""
    cols = ["id", "frame", "label", "x_est", "y_est"]
    return (pd.concat([ped[cols], veh[cols].assign(id=veh["id"] + 1000)])
            .sort_values(["frame", "id"], kind="stable"))


def _spec(root: Path, files: dict[str, pd.DataFrame], sources: list[dict]) -> Path:
    for name, df in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(root / name, index=False)
    spec = {"columns": {"id": "id", "frame": "frame", "x": "x_est", "y": "y_est",
                        "label": "label"},
            "fps": 23.98, "condition": "hdv",
            "sessions": [{"id": "s1", "scene": SCENE_02, "sources": sources}]}
    path = root / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.parametrize("other", ["veh", "bike"])
def test_an_id_whose_label_flickers_between_kinds_is_refused(
        other: str, shared_data: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A tracker labelling pedestrian 3 ``veh`` (or an ignored ``bike``) on every seventh
    frame. On main 7cca1ee exit 0: ``veh`` made a vehicle 3 of two samples beside
    pedestrian 3, ``bike`` left those two samples out, neither with a word."""
    ped, veh = _clip02(shared_data)
    rows = _one_file(ped, veh)
    flicker = (rows["id"] == 3) & (rows["frame"] % 7 == 0)
    assert flicker.sum() == 2
    rows.loc[flicker, "label"] = other
    spec = _spec(tmp_path, {"all.csv": rows}, [{"files": "all.csv", "agent": {
        **LABELS, "ignore": ["bike"]}}])
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(spec), "--out", str(out)], capsys), out)
    assert "all.csv: line " in line and "column label: id 3 is labelled" in line
    assert f"{other!r}" in line and "'ped' (pedestrian)" in line
    # the same file with the labels made constant converts every row
    rows.loc[flicker, "label"] = "ped"
    spec = _spec(tmp_path, {"all.csv": rows}, [{"files": "all.csv", "agent": LABELS}])
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    assert len(pd.read_csv(out / "s1" / "pedestrian.csv")) == len(ped)
    assert len(pd.read_csv(out / "s1" / "vehicles.csv")) == len(veh)


@pytest.mark.parametrize("ids", [[77, 78], [0, 1]])
def test_exclude_ids_that_match_no_agent_are_refused(
        ids: list[int], shared_data: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """``exclude_ids`` meant to leave parked cars out: a typo (77, 78), or ids the file
    writes otherwise (``0.0``, ``1.0``, as a pandas export of float ids does). On main
    7cca1ee exit 0 with the cars kept and no word."""
    ped, veh = _clip02(shared_data)
    if ids == [0, 1]:
        veh = veh.assign(id=veh["id"].astype(float))
    spec = _spec(tmp_path, {"p.csv": ped, "veh.csv": veh}, [
        {"files": "p.csv", "agent": "pedestrian"},
        {"files": "veh.csv", "agent": "vehicle", "exclude_ids": ids}])
    out = tmp_path / "logs"
    line = _refused(call(["convert", "tracks", str(spec), "--out", str(out)], capsys), out)
    assert "spec.yaml: sessions[0].sources[1].exclude_ids: " in line
    assert f"{ids[0]}, {ids[1]} match no id of its files (veh.csv; ids there: " in line


def test_ids_numbered_apart_in_several_files_are_warned(
        shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two scene files that each number their pedestrians from 0 (ETH/UCY-like), globbed
    into one source: each id is read as one pedestrian jumping from one file's track to the
    other's. On main 7cca1ee exit 0 without a word; now a warning naming the ids and files
    (right for one recording split in parts, so not an error), and every row written."""
    ped, veh = _clip02(shared_data)
    later = ped.assign(frame=ped["frame"] + 400)
    spec = _spec(tmp_path, {"scenes/a.csv": ped, "scenes/b.csv": later, "veh.csv": veh}, [
        {"files": "scenes/*.csv", "agent": "pedestrian"},
        {"files": "veh.csv", "agent": "vehicle"}])
    out = tmp_path / "logs"
    done = call(["convert", "tracks", str(spec), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 1, done.err
    assert "pedestrian id(s) 0, 1, 2, 3 appear in more than one file (a.csv, b.csv)" in warned[0]
    assert len(pd.read_csv(out / "s1" / "pedestrian.csv")) == 2 * len(ped)
    # one source per file with its own prefix: four pedestrians a file, no warning
    spec = _spec(tmp_path, {}, [
        {"files": "scenes/a.csv", "agent": "pedestrian", "id_prefix": "a-"},
        {"files": "scenes/b.csv", "agent": "pedestrian", "id_prefix": "b-"},
        {"files": "veh.csv", "agent": "vehicle"}])
    done = call(["convert", "tracks", str(spec), "--out", str(tmp_path / "logs2")], capsys)
    assert done.code == 0 and "warning" not in done.err, done.err
    assert pd.read_csv(tmp_path / "logs2" / "s1" / "pedestrian.csv")["pedestrian_id"].nunique() == 8


# --- MCAP logs as recorders write them ------------------------------------------------------

SAMPLE_MCAP = REPO / "sample_logs" / "mcap" / "p01-aggressive.mcap"


def _rewrite(path: Path, insert: dict[int, bytes] | None = None, chunk_size: int = 1 << 20
             ) -> int:
    """The sample MCAP session rewritten with the mcap package's writer, ``insert`` adding a
    ``/scene`` message (payload) before message k at its log time; returns the messages."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(SAMPLE_MCAP, "rb") as src:
        msgs = [(sc, ch, m) for sc, ch, m in make_reader(src).iter_messages(log_time_order=False)]
    scene_sc, scene_ch = next((sc, ch) for sc, ch, _ in msgs if ch.topic == "/scene")
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size)
        w.start("", "round11")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}

        def channel(sc, ch) -> int:  # type: ignore[no-untyped-def]
            if sc.id not in schemas:
                schemas[sc.id] = w.register_schema(sc.name, sc.encoding, sc.data)
            if ch.id not in channels:
                channels[ch.id] = w.register_channel(ch.topic, ch.message_encoding,
                                                     schemas[sc.id])
            return channels[ch.id]

        for k, (sc, ch, m) in enumerate(msgs):
            if insert and k in insert:
                w.add_message(channel(scene_sc, scene_ch), m.log_time, insert[k], m.log_time)
            w.add_message(channel(sc, ch), m.log_time, m.data, m.publish_time)
        w.finish()
    return len(msgs)


def _scene_payload(**change: object) -> bytes:
    import json

    from mcap.reader import make_reader

    with open(SAMPLE_MCAP, "rb") as fh:
        payload = next(m.data for _, ch, m in make_reader(fh).iter_messages(topics=["/scene"]))
    obj = json.loads(payload)
    for key, value in change.items():
        obj["crosswalk"][key] = value
    return json.dumps(obj).encode()


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_scene_message_that_moves_the_crosswalk_mid_log_is_refused(
        workers: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A second ``/scene`` message half-way through the log whose crosswalk lies 5 m further
    along the road. On main 7cca1ee exit 0, the second scene ignored with the warning any
    repeated (latched) scene gets, every later sample in the first scene's frame. Now one
    line naming the message, its time and what changed; a repeat of the same scene is still
    read with that warning. Small chunks and ``--workers 2``: the chunk-range readers too."""
    import json

    x, y = json.loads(_scene_payload())["crosswalk"]["origin_xy"]
    n = _rewrite(tmp_path / "moved.mcap", {3000: _scene_payload(origin_xy=[x + 5.0, y])},
                 chunk_size=16_384)
    assert n > 3000
    out = tmp_path / "tracks"
    line = _refused(call(["ingest", str(tmp_path / "moved.mcap"), "--out", str(out),
                          "--workers", workers], capsys), out)
    assert "moved.mcap: /scene message 2 (t = " in line
    assert (f"is another scene than the first (crosswalk.origin_xy {[x, y]!r} -> "
            f"{[x + 5.0, y]!r})") in line
    _rewrite(tmp_path / "same.mcap", {3000: _scene_payload(), 4000: _scene_payload()},
             chunk_size=16_384)
    done = call(["ingest", str(tmp_path / "same.mcap"), "--out", str(out), "--workers",
                 workers], capsys)
    assert done.code == 0, done.err
    assert "ignored 2 /scene message(s) after the first" in done.err


def test_a_changed_scene_topic_message_under_a_topic_map_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A lab's JSON log whose scene topic is published again with another road heading
    (``--topics``: the scene from a topic). On main 7cca1ee exit 0 and not a word: every
    scene message after the first was skipped uncounted. Now a changed one is refused
    naming it; the same scene again is a warning counting the repeats."""
    import json

    scene = json.loads(_scene_payload())
    tmap = tmp_path / "lab.yaml"
    tmap.write_text("scene: {topic: /lab/scene}\nstreams:\n  pedestrians:\n"
                    "    topic: /lab/people\n    fields: {pedestrian_id: who, x: 'p[0]', "
                    "y: 'p[1]'}\n", encoding="utf-8")
    for name, heading in (("turned", 0.8), ("same", scene["crosswalk"]["road_heading_rad"])):
        later = {**scene, "crosswalk": {**scene["crosswalk"], "road_heading_rad": heading}}
        messages: list[tuple[str, int, object]] = []
        for k in range(40):
            t = 1_000 + k * 100_000_000
            if k in (0, 20):
                messages.append(("/lab/scene", t, scene if k == 0 else later))
            messages.append(("/lab/people", t, {"who": 7, "p": [112.0 + 0.12 * k, -36.0]}))
        path = write_json_mcap(tmp_path / f"{name}.mcap", messages)
        out = tmp_path / f"{name}-tracks"
        done = call(["ingest", str(path), "--topics", str(tmap), "--out", str(out)], capsys)
        if name == "turned":
            line = _refused(done, out)
            assert "turned.mcap: /lab/scene message 2 (t = 2.000 s) is another scene than the " \
                   "first (crosswalk.road_heading_rad " in line and "-> 0.8)" in line
        else:
            assert done.code == 0, done.err
            assert "ignored 1 /lab/scene message(s) after the first (the same scene)" in done.err


# --- what a search of a logs folder meets ----------------------------------------------------

def test_recordings_ingest_does_not_read_are_warned(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A logs folder as a recorder and a lab leave it: one MCAP session, a second recorded
    with file compression (``*.mcap.zstd``), a ROS 2 SQLite bag, a session folder whose gaze
    file was saved as ``Gaze.csv``, a loose track CSV. On main 7cca1ee exit 0 with the first
    session (and the CSV session without gaze), nothing said of the rest. Now one warning
    naming each file and why (``ingest_report.json`` too); ``--strict`` refuses."""
    import json
    import shutil

    logs = tmp_path / "logs"
    (logs / "bag_p02").mkdir(parents=True)
    shutil.copy(SAMPLE_MCAP, logs / "p01.mcap")
    (logs / "bag_p02" / "bag_p02_0.mcap.zstd").write_bytes(b"\x28\xb5\x2f\xfd" + b"\0" * 64)
    (logs / "p03.db3").write_bytes(b"SQLite format 3\0")
    session = REPO / "sample_logs" / "csv" / "p01-normal"
    shutil.copytree(session, logs / "p04-normal")
    (logs / "p04-normal" / "gaze.csv").rename(logs / "p04-normal" / "Gaze.csv")
    shutil.copy(session / "vehicles.csv", logs / "stray.csv")
    out = tmp_path / "tracks"
    done = call(["ingest", str(logs), "--out", str(out)], capsys)
    assert done.code == 0, done.err
    warned = [ln for ln in done.err.splitlines() if "not read" in ln]
    assert len(warned) == 1, done.err
    for part in ("4 file(s) found here hold data that is not read",
                 "bag_p02/bag_p02_0.mcap.zstd (a compressed MCAP file",
                 "p03.db3 (a ROS 2 SQLite bag", "p04-normal/Gaze.csv (not a file of a CSV "
                 "session", "stray.csv (a CSV file outside a CSV session folder"):
        assert part in warned[0], warned[0]
    report = json.loads((out / "ingest_report.json").read_text())
    assert any("hold data that is not read" in w for w in report["warnings"])
    strict = tmp_path / "strict"
    line = _refused(call(["ingest", str(logs), "--out", str(strict), "--strict"], capsys),
                    strict)
    assert "logs: 4 file(s) found here hold data that is not read" in line
    # the contract's files: nothing to say
    from pedcli.ingest.core import _CONTRACT_CSV
    from pedcli.io.log_writer import CSV_FILES

    assert set(CSV_FILES.values()) == _CONTRACT_CSV
    done = call(["ingest", str(REPO / "sample_logs"), "--out", str(tmp_path / "t2")], capsys)
    assert done.code == 0 and "not read" not in done.err, done.err


def test_a_folder_linked_into_the_logs_folder_is_read_and_is_a_dependency(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Sessions linked into a logs folder (``logs/more -> ../store/more``, a CSV session
    ``logs/p01-normal -> ../store/p01-normal``, and a link back to the parent). On main
    7cca1ee ingest left out the MCAP session of the linked folder without a word (its
    search did not enter linked folders) and a pipeline did not count the linked session's
    files among the stage's dependencies: after its ``pedestrian.csv`` was cut, ``pedcli run
    --dry-run`` said "up to date" and the tracks kept the old rows. Now both follow linked
    folders (each real folder once)."""
    import shutil

    import pyarrow.parquet as pq

    store, logs = tmp_path / "store", tmp_path / "logs"
    (store / "more").mkdir(parents=True)
    logs.mkdir()
    shutil.copy(SAMPLE_MCAP, logs / "p01-aggressive.mcap")
    shutil.copy(REPO / "sample_logs" / "mcap" / "p01-defensive.mcap", store / "more")
    shutil.copytree(REPO / "sample_logs" / "csv" / "p01-normal", store / "p01-normal")
    (logs / "more").symlink_to("../store/more")
    (logs / "p01-normal").symlink_to("../store/p01-normal")
    (logs / "up").symlink_to("..")
    pipe = tmp_path / "p.yaml"
    pipe.write_text(f"work: {tmp_path / 'work'}\nvars:\n  logs: {logs}\nstages:\n  ingest:\n"
                    "    command: ingest ${logs} --out ${out}\n    out: ${work}/tracks\n"
                    "    deps: [\"${logs}\"]\n", encoding="utf-8")
    done = call(["run", str(pipe), "--quiet"], capsys)
    assert done.code == 0, done.err
    tracks = tmp_path / "work" / "tracks"
    sessions = pq.read_table(tracks / "sessions.parquet").column("session_id").to_pylist()
    assert sorted(sessions) == ["p01-aggressive", "p01-defensive", "p01-normal"]
    ped = store / "p01-normal" / "pedestrian.csv"
    lines = ped.read_text().splitlines(keepends=True)
    ped.write_text("".join(lines[:200]))
    done = call(["run", str(pipe), "--dry-run"], capsys)
    assert done.code == 0, done.err
    assert "would run" in done.out and "up to date" not in done.out, done.out
    done = call(["run", str(pipe), "--quiet"], capsys)
    assert done.code == 0, done.err
    rows = pq.read_table(tracks / "pedestrians.parquet").to_pandas()
    assert (rows["session_id"] == "p01-normal").sum() == 199
