"""Every bad input gets one line naming the file and the problem and exit code 2, or is
repaired with a warning and a count; a failed ingest leaves --out untouched."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.writer import Writer

from pedcli.io.log_writer import write_csv_session, write_mcap_session
from pedcli.io.parquet import read_table
from pedcli.tables import GAZE, PEDESTRIANS, VEHICLES
from tests.conftest import REPO
from tests.ingest import scripted

FIXTURES = REPO / "tests" / "fixtures" / "ingest"


def _one_line_error(ans, *needles: str) -> None:  # type: ignore[no-untyped-def]
    assert ans.code == 2, (ans.code, ans.err)
    lines = [ln for ln in ans.err.splitlines() if ln.strip()]
    assert len(lines) == 1, ans.err
    assert lines[0].startswith("pedcli: error: ")
    assert "Traceback" not in ans.err
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.fixture
def csv_session(tmp_path: Path) -> Path:
    folder = tmp_path / "sess"
    shutil.copytree(FIXTURES / "mirrored_csv", folder)
    return folder


def _out_untouched(out: Path) -> None:
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())


@pytest.fixture
def out(tmp_path: Path) -> Path:
    o = tmp_path / "out"
    o.mkdir()
    (o / "keep.txt").write_text("previous output")
    return o


# --- errors ---------------------------------------------------------------------------------

def test_missing_path(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    ans = run_cli("ingest", tmp_path / "nope.mcap", "--out", out)
    _one_line_error(ans, "nope.mcap", "no such file")
    _out_untouched(out)


def test_empty_mcap(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "e.mcap").write_bytes(b"")
    _one_line_error(run_cli("ingest", tmp_path / "e.mcap", "--out", out), "e.mcap", "empty file")
    _out_untouched(out)


def test_text_named_mcap(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "t.mcap").write_text("t_s,x,y\n0,1,2\n")
    _one_line_error(run_cli("ingest", tmp_path / "t.mcap", "--out", out), "t.mcap",
                    "not an MCAP file")
    _out_untouched(out)


def test_failure_in_second_session_leaves_out_untouched(  # type: ignore[no-untyped-def]
        run_cli, tmp_path: Path, out: Path) -> None:
    (tmp_path / "t.mcap").write_text("not mcap")
    ans = run_cli("ingest", FIXTURES / "rotated.mcap", tmp_path / "t.mcap", "--out", out)
    _one_line_error(ans, "t.mcap")
    _out_untouched(out)


def _raw_mcap(path: Path, messages: list[tuple[str, bytes]]) -> None:
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        ids: dict[str, int] = {}
        for k, (topic, data) in enumerate(messages):
            if topic not in ids:
                sid = w.register_schema(topic, "jsonschema", b"{}")
                ids[topic] = w.register_channel(topic, "json", sid)
            w.add_message(ids[topic], log_time=1000 + k, data=data, publish_time=1000 + k)
        w.finish()


def test_mcap_without_scene(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    _raw_mcap(tmp_path / "ns.mcap", [("/pedestrian/state", b'{"pedestrian_id":"a","x":1,"y":2}')])
    _one_line_error(run_cli("ingest", tmp_path / "ns.mcap", "--out", out), "ns.mcap",
                    "no /scene message")
    _out_untouched(out)


@pytest.mark.parametrize(("change", "needle"), [
    ({"road": {"lanes": 0, "lane_width_m": 3.5}}, "road.lanes must be at least 1"),
    ({"road": {"lanes": 2, "lane_width_m": -3.5}}, "lane_width_m must be positive"),
    ({"crosswalk": {"origin_xy": [0, 0], "road_heading_rad": 0, "width_m": -1}},
     "width_m must be positive"),
])
def test_invalid_scene_mcap_and_csv(run_cli, tmp_path: Path, out: Path, csv_session: Path,  # type: ignore[no-untyped-def]
                                    change: dict, needle: str) -> None:
    scene = dict(scripted.scene("bad").to_dict(), **change)
    _raw_mcap(tmp_path / "bad.mcap", [("/scene", json.dumps(scene).encode())])
    _one_line_error(run_cli("ingest", tmp_path / "bad.mcap", "--out", out), "bad.mcap", needle)
    (csv_session / "scene.json").write_text(json.dumps(scene))
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "scene.json", needle)
    _out_untouched(out)


def test_scene_json_not_json(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (csv_session / "scene.json").write_text("{lanes: 2")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "scene.json", "not valid JSON")


def test_csv_without_scene_json(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (csv_session / "scene.json").unlink()
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "scene.json", "no scene.json")


def test_csv_missing_column(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    df = pd.read_csv(csv_session / "vehicles.csv").drop(columns=["speed_mps"])
    df.to_csv(csv_session / "vehicles.csv", index=False)
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "vehicles.csv",
                    "missing column(s) speed_mps")
    _out_untouched(out)


def test_csv_non_numeric_cell(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    lines = (csv_session / "pedestrian.csv").read_text().splitlines()
    parts = lines[4].split(",")
    parts[2] = "12,5m"
    lines[4] = ",".join(parts[:2]) + ',"12,5m",' + parts[3]
    (csv_session / "pedestrian.csv").write_text("\n".join(lines) + "\n")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "pedestrian.csv", "line 5",
                    "column x", "expected a number", "12,5m")
    _out_untouched(out)


def test_csv_wrong_field_count(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    with open(csv_session / "pedestrian.csv", "a") as fh:
        fh.write("9.0,ped1,1.0\n")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "pedestrian.csv", "line 15",
                    "expected 4 fields")


def test_csv_missing_id(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    with open(csv_session / "pedestrian.csv", "a") as fh:
        fh.write("9.0,,1.0,2.0\n")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "pedestrian.csv", "line 15",
                    "missing pedestrian_id")


def test_csv_bad_gaze_kind(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    with open(csv_session / "gaze.csv", "a") as fh:
        fh.write("2.0,phone,\n")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "gaze.csv", "line 8",
                    "'phone'", "expected one of vehicle")


@pytest.mark.parametrize("name", ["pedestrian.csv", "vehicles.csv", "gaze.csv"])
def test_csv_empty_file(run_cli, csv_session: Path, out: Path, name: str) -> None:  # type: ignore[no-untyped-def]
    (csv_session / name).write_text("")
    _one_line_error(run_cli("ingest", csv_session, "--out", out), name, "empty file")
    _out_untouched(out)


def test_csv_missing_pedestrian_file(run_cli, csv_session: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (csv_session / "pedestrian.csv").unlink()
    _one_line_error(run_cli("ingest", csv_session, "--out", out), "no pedestrian.csv")


def test_mcap_message_violates_schema(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    scene = json.dumps(scripted.scene("s").to_dict()).encode()
    good = b'{"pedestrian_id":"a","x":1.0,"y":2.0}'
    _raw_mcap(tmp_path / "v.mcap", [("/scene", scene), ("/pedestrian/state", good),
                                   ("/pedestrian/state", b'{"pedestrian_id":"a","x":"far","y":2}')])
    _one_line_error(run_cli("ingest", tmp_path / "v.mcap", "--out", out), "v.mcap",
                    "/pedestrian/state message 2", "x must be a number", "'far'")
    _raw_mcap(tmp_path / "w.mcap", [("/scene", scene), ("/pedestrian/state", b"[1, 2]")])
    _one_line_error(run_cli("ingest", tmp_path / "w.mcap", "--out", out), "w.mcap",
                    "message 1", "expected a JSON object")
    _raw_mcap(tmp_path / "x.mcap", [("/scene", scene), ("/pedestrian/state", b"{not json")])
    _one_line_error(run_cli("ingest", tmp_path / "x.mcap", "--out", out), "x.mcap",
                    "not valid JSON")
    _raw_mcap(tmp_path / "y.mcap", [("/scene", b"{}")])
    _one_line_error(run_cli("ingest", tmp_path / "y.mcap", "--out", out), "y.mcap", "scene")
    _out_untouched(out)


@pytest.mark.parametrize(("first", "second", "number"), [
    (b'{"pedestrian_id":"a","x":1,"y":2}{"pedestrian_id":"b","x":3,"y":4}', b"", "1"),
    (b'{"pedestrian_id":"a","x":1,"y":2} {"pedestrian_id":"b","x":3,"y":4}', b"  ", "1"),
    (b'{"pedestrian_id":"a","x":', b'1,"y":2}', "1"),
])
def test_payloads_that_would_decode_together_are_errors(  # type: ignore[no-untyped-def]
        run_cli, tmp_path: Path, out: Path, first: bytes, second: bytes, number: str) -> None:
    # joined, these payloads read as rows of another message's payload: each one alone is
    # not one JSON object, and the error names the first such message
    scene = json.dumps(scripted.scene("s").to_dict()).encode()
    good = b'{"pedestrian_id":"a","x":0,"y":0}'
    _raw_mcap(tmp_path / "v.mcap", [("/scene", scene), ("/pedestrian/state", first),
                                   ("/pedestrian/state", second), ("/pedestrian/state", good)])
    _one_line_error(run_cli("ingest", tmp_path / "v.mcap", "--out", out), "v.mcap",
                    f"/pedestrian/state message {number}", "not valid JSON")
    _out_untouched(out)


def test_braces_inside_strings_are_read_as_they_are(  # type: ignore[no-untyped-def]
        run_cli, tmp_path: Path) -> None:
    scene = json.dumps(scripted.scene("s").to_dict()).encode()
    _raw_mcap(tmp_path / "v.mcap", [("/scene", scene),
                                   ("/pedestrian/state", b'{"pedestrian_id":"{a}","x":1,"y":2}'),
                                   ("/pedestrian/state", b'{"pedestrian_id":"b}","x":3,"y":4}')])
    ans = run_cli("ingest", tmp_path / "v.mcap", "--out", tmp_path / "o")
    assert ans.code == 0, ans.err
    ped = read_table(tmp_path / "o" / "pedestrians.parquet", PEDESTRIANS)
    assert sorted(ped["pedestrian_id"]) == ["b}", "{a}"]


def test_duplicate_session_ids(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    shutil.copy(FIXTURES / "rotated.mcap", tmp_path / "copy.mcap")
    ans = run_cli("ingest", FIXTURES / "rotated.mcap", tmp_path / "copy.mcap", "--out", out)
    _one_line_error(ans, "copy.mcap", "p01-rotated")


def test_folder_without_sessions(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "empty").mkdir()
    _one_line_error(run_cli("ingest", tmp_path / "empty", "--out", out), "empty",
                    "no MCAP files")


# --- repairs --------------------------------------------------------------------------------

def _messy_log():  # type: ignore[no-untyped-def]
    log = scripted.session("p01-messy", mirrored=False)
    ped = log.pedestrians
    ped.loc[2, "x"] = np.nan
    ped.loc[5, "y"] = np.inf
    dup = ped.iloc[[7]]
    swapped = ped.iloc[[9, 8]]
    log.pedestrians = pd.concat([ped.iloc[:8], dup, swapped, ped.iloc[10:]], ignore_index=True)
    return log


def _check_repaired(out: Path) -> None:
    ped = read_table(out / "pedestrians.parquet", PEDESTRIANS)
    want = [p for i, p in enumerate(scripted.PED_CW) if i not in (2, 5)]
    assert list(ped["t_s"]) == [p[0] for p in want]
    assert np.abs(ped["x_m"].to_numpy() - [p[1] for p in want]).max() < 1e-3
    report = json.loads((out / "ingest_report.json").read_text())
    s = report["sessions"][0]
    rep = s["streams"]["pedestrians"]["repaired"]
    assert rep == {"nonfinite_dropped": 2, "duplicates_removed": 1, "unsorted_reordered": 1,
                   "implausible_dropped": 0}
    assert s["streams"]["pedestrians"]["read"] == 14 and s["streams"]["pedestrians"]["kept"] == 11
    assert s["repaired_records"] == 4
    assert len(report["warnings"]) == 3


def test_csv_repairs_counted_and_warned(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    write_csv_session(_messy_log(), tmp_path / "messy")
    ans = run_cli("ingest", tmp_path / "messy", "--out", tmp_path / "out")
    assert ans.code == 0, ans.err
    assert "dropped 2 sample(s)" in ans.err and "removed 1 duplicated" in ans.err
    assert "1 out-of-order" in ans.err and "pedestrian" in ans.err
    _check_repaired(tmp_path / "out")
    strict = run_cli("ingest", tmp_path / "messy", "--out", tmp_path / "o2", "--strict")
    _one_line_error(strict, "messy", "--strict")
    assert not (tmp_path / "o2").exists()


def test_mcap_repairs_counted_and_warned(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    log = _messy_log()
    # the MCAP writer orders by log time; write the swap and duplicate as raw messages
    write_mcap_session(log, tmp_path / "m.mcap")
    ans = run_cli("ingest", tmp_path / "m.mcap", "--out", tmp_path / "out")
    assert ans.code == 0, ans.err
    ped = read_table(tmp_path / "out" / "pedestrians.parquet", PEDESTRIANS)
    assert len(ped) == 11
    report = json.loads((tmp_path / "out" / "ingest_report.json").read_text())
    rep = report["sessions"][0]["streams"]["pedestrians"]["repaired"]
    assert rep["nonfinite_dropped"] == 2 and rep["duplicates_removed"] == 1


def test_mcap_unsorted_messages(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plain = dict(scripted.scene("s").to_dict(),
                 crosswalk={"origin_xy": [0.0, 0.0], "road_heading_rad": 0.0, "width_m": 3.0})
    scene = json.dumps(plain).encode()
    msgs = [("/scene", scene)] + [
        ("/pedestrian/state", json.dumps({"pedestrian_id": "a", "x": float(i), "y": 0.0}).encode())
        for i in range(6)]
    path = tmp_path / "u.mcap"
    with open(path, "wb") as fh:  # log times out of order within the file
        w = Writer(fh)
        w.start()
        ids = {}
        for topic in ("/scene", "/pedestrian/state"):
            ids[topic] = w.register_channel(topic, "json", w.register_schema(topic, "jsonschema",
                                                                              b"{}"))
        w.add_message(ids["/scene"], log_time=0, data=scene, publish_time=0)
        for t, (_, data) in zip([5, 1, 2, 2, 4, 3], msgs[1:], strict=True):
            w.add_message(ids["/pedestrian/state"], log_time=t * 10**9, data=data,
                          publish_time=0)
        w.finish()
    ans = run_cli("ingest", path, "--out", tmp_path / "out")
    assert ans.code == 0, ans.err
    ped = read_table(tmp_path / "out" / "pedestrians.parquet", PEDESTRIANS)
    assert list(ped["t_s"]) == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert list(ped["x_m"]) == [1.0, 2.0, 5.0, 4.0, 0.0]  # the first of the duplicates kept
    report = json.loads((tmp_path / "out" / "ingest_report.json").read_text())
    rep = report["sessions"][0]["streams"]["pedestrians"]["repaired"]
    # every sample after the first (t = 5 s) is earlier than it
    assert rep == {"nonfinite_dropped": 0, "duplicates_removed": 1, "unsorted_reordered": 5,
                   "implausible_dropped": 0}


def test_missing_optional_streams(tmp_path: Path) -> None:
    from pedcli.ingest import ingest

    folder = tmp_path / "s"
    shutil.copytree(FIXTURES / "mirrored_csv", folder)
    for name in ("vehicles.csv", "gaze.csv", "truth_actions.csv", "truth_gaps.csv"):
        (folder / name).unlink()
    res = ingest([folder], tmp_path / "out")
    assert res.warnings == []
    assert len(read_table(tmp_path / "out" / "vehicles.parquet", VEHICLES)) == 0
    assert len(read_table(tmp_path / "out" / "gaze.parquet", GAZE)) == 0
    assert res.sessions[0]["reader"]["absent_files"] == [
        "vehicles.csv", "gaze.csv", "truth_actions.csv", "truth_gaps.csv"]


def test_unknown_topic_and_encoding(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    scene = json.dumps(scripted.scene("s").to_dict()).encode()
    good = b'{"pedestrian_id":"a","x":1.0,"y":2.0}'
    _raw_mcap(tmp_path / "u.mcap", [("/scene", scene), ("/pedestrian/state", good),
                                   ("/camera/info", b'{"fx": 500}')])
    ans = run_cli("ingest", tmp_path / "u.mcap", "--out", tmp_path / "o")
    assert ans.code == 0 and "ignored 1 message(s) on topic /camera/info" in ans.err
    _one_line_error(run_cli("ingest", tmp_path / "u.mcap", "--out", out, "--strict"),
                    "u.mcap", "/camera/info")
    path = tmp_path / "cdr.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        ch = w.register_channel("/scene", "json", w.register_schema("s", "jsonschema", b"{}"))
        w.add_message(ch, log_time=0, data=scene, publish_time=0)
        ch = w.register_channel("/pedestrian/state", "cdr", w.register_schema("p", "ros2msg",
                                                                              b"float64 x"))
        w.add_message(ch, log_time=1, data=b"\x00\x01", publish_time=1)
        w.finish()
    _one_line_error(run_cli("ingest", path, "--out", out), "cdr.mcap", "message encoding 'cdr'")
    _out_untouched(out)


def test_mcap_from_a_pipe(tmp_path: Path) -> None:
    import subprocess
    import sys

    from tests.conftest import REPO as ROOT

    data = (FIXTURES / "rotated.mcap").read_bytes()
    res = subprocess.run([sys.executable, "-m", "pedcli", "ingest", "-", "--out",
                          str(tmp_path / "o"), "--quiet"], input=data, capture_output=True,
                         cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr.decode()
    report = json.loads((tmp_path / "o" / "ingest_report.json").read_text())
    s = report["sessions"][0]
    assert s["source_path"] == "<stdin>" and s["reader"]["mode"] == "sequential"
    assert s["streams"]["pedestrians"]["kept"] == len(scripted.PED_CW)
    bad = subprocess.run([sys.executable, "-m", "pedcli", "ingest", "-", "--out",
                          str(tmp_path / "o2")], input=b"not mcap", capture_output=True,
                         cwd=ROOT, timeout=120)
    assert bad.returncode == 2 and b"<stdin>: not an MCAP file" in bad.stderr
    assert b"Traceback" not in bad.stderr


def test_mcap_without_pedestrian_topic(run_cli, tmp_path: Path, out: Path) -> None:  # type: ignore[no-untyped-def]
    scene = json.dumps(scripted.scene("s").to_dict()).encode()
    _raw_mcap(tmp_path / "np.mcap", [("/scene", scene), ("/gaze", b'{"target_kind":"road"}')])
    ans = run_cli("ingest", tmp_path / "np.mcap", "--out", tmp_path / "o")
    assert ans.code == 0 and "no /pedestrian/state messages" in ans.err
    _one_line_error(run_cli("ingest", tmp_path / "np.mcap", "--out", out, "--strict"),
                    "np.mcap", "no /pedestrian/state messages")
