"""One long MCAP file read as chunk ranges by parallel workers: the same bytes as one reader.

``ingest --workers N`` splits an indexed MCAP file bigger than its share of the study into
contiguous ranges of its chunk index; the ranges are joined in file order. These tests check
byte-identical outputs against ``--workers 1`` (clean files, repairs spanning the cut, files
without a chunk index, truncated and corrupt files, errors in a later range) and, for every
possible cut of a messy file, that joining either gives exactly the single reader's result or
declines (the file is then re-read sequentially).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pytest
from mcap.writer import CompressionType, Writer

from pedcli.ingest import ingest
from pedcli.ingest.core import discover, plan_splits
from pedcli.ingest.session import combine_ranges, mcap_result, read_mcap, read_mcap_range
from pedcli.ingest.streams import read_part
from pedcli.io import log_schemas as ls
from pedcli.io.log_writer import write_mcap_session
from pedcli.io.mcap_reader import plan_chunk_ranges
from pedcli.scene import parse_scene
from tests.io.sessions import small_log

OUTPUTS = ("pedestrians.parquet", "vehicles.parquet", "gaze.parquet", "sessions.parquet",
           "truth_actions.parquet", "truth_gaps.parquet", "ingest_report.json")
T0 = 1_700_000_000_000_000_000


def _bytes(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in OUTPUTS}


def _same_as_one_worker(inputs: list[Path], tmp_path: Path, workers: tuple[int, ...] = (2, 3)
                        ) -> dict[str, Any]:
    ingest(inputs, tmp_path / "w1", workers=1)
    one = _bytes(tmp_path / "w1")
    for w in workers:
        ingest(inputs, tmp_path / f"w{w}", workers=w)
        got = _bytes(tmp_path / f"w{w}")
        assert [k for k in OUTPUTS if got[k] != one[k]] == [], f"--workers {w}"
    report: dict[str, Any] = json.loads(one["ingest_report.json"])
    return report


@pytest.fixture(scope="module")
def long_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("long") / "long.mcap"
    write_mcap_session(small_log(900, session_id="p01-long"), path, chunk_size=4096)
    return path


def test_long_file_is_split_and_identical(long_log: Path, tmp_path: Path) -> None:
    plan = plan_chunk_ranges(long_log, 3, ls.SCENE)
    assert plan is not None and len(plan.ranges) == 3 and plan.chunks > 10
    assert plan.ranges[0][0] == 0 and plan.ranges[-1][1] == plan.chunks
    assert all(a[1] == b[0] for a, b in zip(plan.ranges, plan.ranges[1:], strict=False))
    assert 0 in plan_splits(discover([long_log]), 2)  # ingest --workers 2 would split it
    report = _same_as_one_worker([long_log], tmp_path)
    assert report["sessions"][0]["reader"]["mode"] == "indexed"
    assert report["warnings"] == []


def test_study_of_similar_sessions_is_not_split(tmp_path: Path) -> None:
    for i in range(3):
        write_mcap_session(small_log(200, session_id=f"p{i:02d}-x"), tmp_path / f"{i}.mcap",
                           chunk_size=2048)
    assert plan_splits(discover([tmp_path]), 2) == {}
    long = tmp_path / "long" / "9.mcap"
    long.parent.mkdir()
    write_mcap_session(small_log(2000, session_id="p09-x"), long, chunk_size=2048)
    assert list(plan_splits(discover([tmp_path]), 2)) == [3]  # the big one only


def test_file_without_chunk_index_is_read_sequentially(tmp_path: Path) -> None:
    path = tmp_path / "plain.mcap"
    write_mcap_session(small_log(600, session_id="p01-plain"), path, chunk_size=4096,
                       summary=False)
    assert plan_chunk_ranges(path, 2, ls.SCENE) is None
    report = _same_as_one_worker([path], tmp_path, workers=(2,))
    assert report["sessions"][0]["reader"]["mode"] == "sequential"


def test_truncated_file_keeps_warnings_and_counts(long_log: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(long_log.read_bytes()[: int(long_log.stat().st_size * 0.6)])
    assert plan_chunk_ranges(cut, 2, ls.SCENE) is None  # no footer: no index
    report = _same_as_one_worker([cut], tmp_path, workers=(2,))
    assert "truncated or corrupt MCAP: recovered" in report["warnings"][0]
    assert report["sessions"][0]["reader"]["mode"] == "sequential"


def test_corrupt_chunk_in_a_later_range_keeps_warnings(long_log: Path, tmp_path: Path) -> None:
    data = bytearray(long_log.read_bytes())
    data[int(len(data) * 0.7)] ^= 0xFF  # inside a chunk of the last range
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    plan = plan_chunk_ranges(bad, 2, ls.SCENE)
    assert plan is not None  # the summary is intact: the file is split
    report = _same_as_one_worker([bad], tmp_path, workers=(2,))
    reader = report["sessions"][0]["reader"]
    assert reader["mode"] == "indexed" and reader["skipped_chunks"] >= 1
    assert reader["messages_lost"] > 0 and "flip.mcap" in report["warnings"][0]


def test_error_in_a_later_range_is_the_sequential_error(tmp_path: Path) -> None:
    log = small_log(900, session_id="p01-bad")
    log.pedestrians["pedestrian_id"] = log.pedestrians["pedestrian_id"].astype(object)
    log.pedestrians.loc[800, "pedestrian_id"] = None  # record 801: missing id
    path = tmp_path / "bad.mcap"
    write_mcap_session(log, path, chunk_size=4096)
    assert 0 in plan_splits(discover([path]), 2)
    errors = []
    for w in (1, 2):
        with pytest.raises(Exception) as info:
            ingest([path], tmp_path / f"w{w}", workers=w)
        errors.append((type(info.value), str(info.value)))
    assert errors[0] == errors[1]
    assert "message 801" in errors[0][1]


# --- every cut of a messy file ----------------------------------------------------------------

def _messy_mcap(path: Path) -> None:
    """Two pedestrians and a vehicle at shared log times, with duplicates, a NaN position, an
    out-of-order truth gap, an unknown topic and a second /scene message."""
    scene = small_log(2).scene.to_dict()
    scene["session_id"] = "p05-messy"
    msgs: list[tuple[str, int, dict[str, Any]]] = [("/scene", 0, scene)]
    for k in range(240):
        t = k * 33_000_000
        for pid in (("a", "b") if k % 2 else ("b", "a")):  # id order alternates
            msgs.append((ls.PEDESTRIAN_STATE, t, {"pedestrian_id": pid, "x": 110.0 + k * 0.01,
                                                  "y": -30.0 + (pid == "b")}))
        msgs.append((ls.VEHICLE_STATE, t, {"vehicle_id": "v1", "x": 60.0 + 0.33 * k, "y": -31.0,
                                           "speed_mps": 10.0, "lane": 1}))
        if k % 37 == 5:  # duplicated sample (same id and time)
            msgs.append((ls.PEDESTRIAN_STATE, t, {"pedestrian_id": "a", "x": 0.0, "y": 0.0}))
        if k % 53 == 7:
            msgs.append((ls.VEHICLE_STATE, t, {"vehicle_id": "v1", "x": None, "y": -31.0,
                                               "speed_mps": 10.0}))
        if k % 40 == 20:  # truth gaps logged late, out of gap-start order across pedestrians
            msgs.append((ls.TRUTH_GAP, t, {"pedestrian_id": "a", "gap_start_s": k * 0.033 - 1.0,
                                           "accepted": True}))
            msgs.append((ls.TRUTH_GAP, t, {"pedestrian_id": "b", "gap_start_s": k * 0.033 - 2.5,
                                           "accepted": False}))
        if k == 150:  # a gap of "a" earlier than its previous ones: unsorted
            msgs.append((ls.TRUTH_GAP, t, {"pedestrian_id": "a", "gap_start_s": 0.5,
                                           "accepted": False}))
        if k == 100:
            msgs.append(("/debug", t, {"note": "not in the contract"}))
            msgs.append(("/scene", t, scene))
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1500, compression=CompressionType.ZSTD)
        w.start(profile="", library="test")
        ids = {}
        for topic in ("/scene", ls.PEDESTRIAN_STATE, ls.VEHICLE_STATE, ls.TRUTH_GAP, "/debug"):
            sid = w.register_schema(name=topic, encoding="jsonschema", data=b"{}")
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for topic, t, obj in msgs:
            w.add_message(channel_id=ids[topic], log_time=T0 + t, publish_time=T0 + t,
                          data=json.dumps(obj).encode())
        w.finish()


def _tables(parts: dict[str, list[str]]) -> dict[str, pa.Table]:
    return {k: pa.concat_tables([read_part(Path(p)) for p in v]) for k, v in parts.items()}


def test_every_cut_joins_exactly_or_declines(tmp_path: Path) -> None:
    path = tmp_path / "messy.mcap"
    _messy_mcap(path)
    whole = mcap_result(0, "m", read_mcap(path, "m", tmp_path / "whole"), False)
    assert whole.counts["pedestrians"].duplicates > 0 and whole.counts["vehicles"].nonfinite
    assert whole.counts["truth_gaps"].unsorted == 1
    plan = plan_chunk_ranges(path, 2, ls.SCENE)
    assert plan is not None
    scene = parse_scene(json.loads(plan.first_payload), "m")
    outcomes = {"appended": 0, "merged": 0, "declined": 0}
    for cut in range(1, plan.chunks):
        reads = [read_mcap_range(path, "m", tmp_path / f"c{cut}" / str(i), scene,
                                 plan.first_log_time_ns, rng)
                 for i, rng in enumerate(((0, cut), (cut, plan.chunks)))]
        joined = combine_ranges("m", scene, reads, plan.expected, tmp_path / f"c{cut}")
        if joined is None:
            outcomes["declined"] += 1
            continue
        res = mcap_result(0, "m", joined, False)
        assert res.report() == whole.report(), f"cut before chunk {cut}"
        got, want = _tables(res.parts), _tables(whole.parts)
        assert got.keys() == want.keys()
        for k in want:
            assert got[k].equals(want[k]), f"cut before chunk {cut}: {k}"
        merged = any(p.endswith(".merged.arrows") for v in res.parts.values() for p in v)
        outcomes["merged" if merged else "appended"] += 1
    assert all(outcomes.values()), outcomes  # each way of joining was exercised


def test_messy_file_identical_with_workers(tmp_path: Path) -> None:
    path = tmp_path / "messy.mcap"
    _messy_mcap(path)
    report = _same_as_one_worker([path], tmp_path, workers=(2, 4))
    assert report["repaired_records"] > 0 and report["sessions"][0]["ignored"]["topics"]


def test_declined_join_reads_the_file_again(long_log: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import pedcli.ingest.core as core

    calls = []

    def decline(*args: Any) -> None:
        calls.append(args)
        return None

    monkeypatch.setattr(core, "combine_ranges", decline)
    _same_as_one_worker([long_log], tmp_path, workers=(2,))
    assert len(calls) == 1


def test_chunk_ranges_on_dask(long_log: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    ingest([long_log], tmp_path / "w1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        ingest([long_log], tmp_path / "dask", workers=2, dask_address=cluster.scheduler_address)
    assert _bytes(tmp_path / "w1") == _bytes(tmp_path / "dask")


def test_strict_error_is_the_same_when_split(long_log: Path, tmp_path: Path) -> None:
    data = bytearray(long_log.read_bytes())
    data[int(len(data) * 0.7)] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    errors = []
    for w in (1, 2):
        with pytest.raises(Exception) as info:
            ingest([bad], tmp_path / f"w{w}", strict=True, workers=w)
        errors.append((type(info.value).__name__, str(info.value)))
        assert not (tmp_path / f"w{w}").exists()
    assert errors[0] == errors[1] and "--strict" in errors[0][1]
