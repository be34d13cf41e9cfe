"""Round 7 of the reliability work: the leftovers of round 6 and what the extended
hostile-input generator found, each fixed in the library and pinned here
(docs/reliability.md, round 7)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from tests.reliability.conftest import REPO, call


@pytest.mark.parametrize("table", ["pedestrians", "vehicles"])
def test_a_listed_session_without_rows_is_warned_and_named(
        table: str, valid: dict[str, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """A session of sessions.parquet with no rows in pedestrians.parquet (or
    vehicles.parquet): features read it without a word, its crossings and gaps simply
    absent. Now one warning naming it, and the report lists it."""
    tracks = tmp_path / "tracks"
    shutil.copytree(valid["tracks"], tracks)
    path = tracks / f"{table}.parquet"
    t = pq.read_table(path)
    gone = sorted(set(t.column("session_id").to_pylist()))[0]
    pq.write_table(t.filter(pc.not_equal(t.column("session_id"), gone)), path)
    result = call(["features", str(tracks), "--out", str(tmp_path / "f")], capsys)
    assert result.code == 0, result.err
    warnings = [ln for ln in result.err.splitlines() if ln.startswith("warning:")]
    what = "pedestrian" if table == "pedestrians" else "vehicle"
    hits = [ln for ln in warnings if f"without {what} rows" in ln]
    assert len(hits) == 1 and gone in hits[0], warnings
    rep = json.loads((tmp_path / "f" / "features_report.json").read_text())
    assert rep[f"sessions_without_{table}"] == [gone]
    other = "vehicles" if table == "pedestrians" else "pedestrians"
    assert rep[f"sessions_without_{other}"] == []
    gaps = pq.read_table(tmp_path / "f" / "gaps.parquet").column("session_id").to_pylist()
    assert gone not in gaps
    # the valid tracks: neither list has a session, no such warning
    ok = call(["features", str(valid["tracks"]), "--out", str(tmp_path / "g")], capsys)
    assert ok.code == 0 and "rows (no" not in ok.err
    rep = json.loads((tmp_path / "g" / "features_report.json").read_text())
    assert rep["sessions_without_pedestrians"] == rep["sessions_without_vehicles"] == []


def _scaled_session(src: Path, dst: Path, **scale: float) -> Path:
    """A copy of a CSV session with columns multiplied (x=100: centimetres)."""
    import pandas as pd

    shutil.copytree(src, dst)
    for name in ("pedestrian.csv", "vehicles.csv"):
        df = pd.read_csv(dst / name)
        for col, f in scale.items():
            if col in df.columns and (col != "speed_mps" or name == "vehicles.csv"):
                df[col] = df[col] * f
        df.to_csv(dst / name, index=False)
    return dst


@pytest.mark.parametrize(("scale", "answer"), [
    ({"x": 100.0, "y": 100.0, "speed_mps": 100.0}, "faster than anyone runs"),
    ({"x": 1000.0, "y": 1000.0, "speed_mps": 1000.0}, "faster than anyone runs"),
    ({"speed_mps": 3.6}, "the speed column is 3.6 times"),
    ({"t_s": 1000.0}, "the speed column is 1e+03 times"),  # the positions crawl
], ids=["centimetres", "millimetres", "speeds in km/h", "times in milliseconds"])
def test_ingest_tells_other_units_by_physics(scale: dict[str, float], answer: str,
                                             valid: dict[str, Path], tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A CSV session in centimetres or millimetres stays inside the 100 km limit and was
    read as metres; speeds in km/h and times in ms too. People faster than anyone runs and
    speeds that are not the positions' are refused naming the file; people slower than anyone
    walks are warned (refused under --strict; the gaze stream in milliseconds, on its own, is
    warned as times that do not overlap the pedestrians')."""
    session = _scaled_session(valid["csv_session"], tmp_path / "s", **scale)
    result = call(["ingest", str(session), "--out", str(tmp_path / "o")], capsys)
    lines = result.err.strip().splitlines()
    hit = [ln for ln in lines if answer in ln]
    assert len(hit) == 1, lines
    if "slowest" in answer:
        assert result.code == 0 and hit[0].startswith("warning: ") and "pedestrian.csv" in hit[0]
        strict = call(["ingest", str(session), "--out", str(tmp_path / "st"), "--strict"],
                      capsys)
        assert strict.code == 2 and answer in strict.err and not (tmp_path / "st").exists()
    else:
        assert result.code == 2 and lines == hit and not (tmp_path / "o").exists()
        assert ("vehicles.csv" if "speed column" in answer else "pedestrian.csv") in hit[0]
    ok = call(["ingest", str(valid["csv_session"]), "--out", str(tmp_path / "v")], capsys)
    assert ok.code == 0 and "moves at" not in ok.err and "speed column" not in ok.err


def test_features_and_predict_refuse_tracks_in_centimetres(
        valid: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Tracks another tool wrote in centimetres: features and predict read them as metres
    (a 20 m scene is 2 km, inside the 100 km limit). Refused now, naming the table."""
    tracks = tmp_path / "tracks"
    shutil.copytree(valid["tracks"], tracks)
    path = tracks / "pedestrians.parquet"
    t = pq.read_table(path)
    for c in ("x_m", "y_m"):
        t = t.set_column(t.schema.get_field_index(c), c, pc.multiply(t.column(c), 100.0))
    pq.write_table(t, path)
    for argv in (["features", str(tracks)], ["predict", str(tracks), "--horizon-s", "2",
                                             "--stride-s", "2", "--samples", "1"]):
        result = call([*argv, "--out", str(tmp_path / argv[0])], capsys)
        assert result.code == 2, result.err
        assert "pedestrians.parquet" in result.err and "faster than anyone runs" in result.err
        assert len(result.err.strip().splitlines()) == 1
        assert not (tmp_path / argv[0]).exists()


def _tracks_dataset(root: Path, t_scale: float = 1.0, t_offset: float = 0.0,
                    xy_scale: float = 1.0, speed: float | None = None) -> Path:
    """A `convert tracks` dataset: a pedestrian crossing at 1.3 m/s, a car at 10 m/s, 25 Hz."""
    import numpy as np
    import pandas as pd
    import yaml

    root.mkdir()
    t = np.arange(0, 8, 0.04)
    pd.DataFrame({"t": t * t_scale + t_offset, "id": 1, "x": 0.2 * xy_scale,
                  "y": (-5 + 1.3 * t) * xy_scale}).to_csv(root / "ped.csv", index=False)
    car = pd.DataFrame({"t": t * t_scale + t_offset, "id": 2, "x": (-40 + 10 * t) * xy_scale,
                        "y": 1.5 * xy_scale})
    if speed is not None:
        car["v"] = speed
    car.to_csv(root / "veh.csv", index=False)
    cols = {"time": "t", "id": "id", "x": "x", "y": "y"}
    veh = {"files": "veh.csv", "agent": "vehicle"}
    if speed is not None:
        veh["columns"] = {"speed": "v"}
    spec = {"columns": cols, "unit_scale": 1.0,
            "scene": {"crosswalk_centre_m": [0.0, 0.0], "road_heading_rad": 0.0, "lanes": 2,
                      "lane_width_m": 3.5, "crosswalk_width_m": 3.0},
            "sessions": [{"id": "s1", "sources": [{"files": "ped.csv", "agent": "pedestrian"},
                                                  veh]}]}
    (root / "spec.yaml").write_text(yaml.safe_dump(spec))
    return root / "spec.yaml"


@pytest.mark.parametrize(("kw", "code", "answer", "file"), [
    ({}, 0, None, None),
    ({"speed": 10.0}, 0, None, None),
    ({"xy_scale": 100.0}, 2, "faster than anyone runs", "ped.csv"),
    ({"speed": 36.0}, 2, "the speed column is 3.6 times", "veh.csv"),
    ({"t_scale": 1000.0}, 0, "under half the slowest walking pace", "ped.csv"),
    ({"t_offset": 1.7e9}, 0, "Unix time: 2023-11-14", "ped.csv"),
], ids=["valid", "valid speed column", "centimetres", "km/h", "milliseconds",
        "Unix time stamps"])
def test_convert_tracks_tells_other_units_by_physics(
        kw: dict[str, float], code: int, answer: str | None, file: str | None,
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`convert tracks` took centimetres silently (only a 100 km bound) and wrote Unix time
    stamps that ingest then dropped as implausible. Other units are refused or warned by
    physics; time stamps beyond pedcli's session times are written from the session's start
    (the offset in convert_report.json) with a warning."""
    spec = _tracks_dataset(tmp_path / "d", **kw)
    result = call(["convert", "tracks", str(spec), "--out", str(tmp_path / "o")], capsys)
    assert result.code == code, result.err
    lines = result.err.strip().splitlines()
    if answer is None:
        assert not [ln for ln in lines if ln.startswith(("warning", "pedcli"))], lines
        return
    hit = [ln for ln in lines if answer in ln]
    assert len(hit) == 1 and file in hit[0], lines
    if code == 2:
        assert lines == hit and not (tmp_path / "o").exists()
        return
    rep = json.loads((tmp_path / "o" / "convert_report.json").read_text())
    if "t_offset" in kw:
        assert rep["sessions"][0]["time_offset_s"] == 1.7e9
        ing = call(["ingest", str(tmp_path / "o"), "--out", str(tmp_path / "tr")], capsys)
        assert ing.code == 0 and "dropped" not in ing.err, ing.err
        t = pq.read_table(tmp_path / "tr" / "pedestrians.parquet").column("t_s").to_pylist()
        assert len(t) == 200 and abs(t[0]) < 1e-6 and abs(t[-1] - 7.96) < 1e-6


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "/dev/null"])
@pytest.mark.parametrize("target", ["csv_session/scene.json", "csv_session/pedestrian.csv",
                                    "tracks/pedestrians.parquet", "mcap"])
def test_a_pipe_or_device_in_place_of_an_input_is_one_line(
        special: str, target: str, valid: dict[str, Path], tmp_path: Path) -> None:
    """A named pipe blocked the reader for ever (ingest of a session whose scene.json or
    pedestrian.csv is a FIFO); /dev/zero filled the memory (MemoryError, exit 70). Now: one
    line naming the file, exit 2, at once. Real processes, each with a time limit."""
    import os
    import subprocess
    import sys

    folder, _, name = target.partition("/")
    if folder == "mcap":
        src = tmp_path / "run.mcap"
        argv = ["ingest", str(src)]
        place = src
    else:
        src = tmp_path / folder
        shutil.copytree(valid[folder], src)
        argv = ["ingest" if folder == "csv_session" else "features", str(src)]
        place = src / name
        place.unlink()
    if special == "fifo":
        os.mkfifo(place)
    else:
        place.symlink_to(special)
    done = subprocess.run([sys.executable, "-m", "pedcli", *argv, "--out", str(tmp_path / "o"),
                           "--quiet"], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert place.name in lines[0]
    if special != "/dev/null":
        assert "not a regular file" in lines[0]
    assert not (tmp_path / "o").exists()


def test_strict_json_refuses_lone_surrogates_and_nul() -> None:
    """JSON may escape what no text holds: a lone UTF-16 surrogate (it cannot be written
    back as UTF-8: a Parquet id, a report) or a NUL. scene.json, params.json and result
    files read through loads_strict refuse both; valid escapes (an emoji's surrogate pair)
    are read."""
    from pedcli.io.jsonio import loads_strict

    for text in ('{"session_id": "\\ud800x"}', '{"a": ["a\\u0000b"]}', '{"\\udfff": 1}'):
        with pytest.raises(ValueError, match=r"surrogate|NUL"):
            loads_strict(text)
    assert loads_strict('{"id": "\\ud83d\\udeb6 p\\u00e9"}') == {"id": "🚶 pé"}


def test_gaze_on_another_clock_is_warned(valid: dict[str, Path], tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """gaze.csv in milliseconds (the other streams in seconds): its samples lay after the
    session and every gaze ratio was left out, without a word. Now a warning naming it."""
    import pandas as pd

    session = tmp_path / "s"
    shutil.copytree(valid["csv_session"], session)
    g = pd.read_csv(session / "gaze.csv")
    g["t_s"] = g["t_s"] * 1000.0
    g.to_csv(session / "gaze.csv", index=False)
    result = call(["ingest", str(session), "--out", str(tmp_path / "o")], capsys)
    hits = [ln for ln in result.err.splitlines() if "overlap" in ln]
    assert result.code == 0 and len(hits) == 1 and "gaze.csv" in hits[0], result.err
    strict = call(["ingest", str(session), "--out", str(tmp_path / "st"), "--strict"], capsys)
    assert strict.code == 2 and "overlap" in strict.err


def test_a_control_character_or_inner_bom_in_a_csv_is_refused(tmp_path: Path) -> None:
    """gaze.csv with a byte-order mark in the middle (two files joined) or a form feed in a
    cell: read, the mark or the control character inside a target id. Refused now, naming
    the line, as a NUL byte is; a leading BOM, tabs and CR line ends stay text."""
    from pedcli.errors import SchemaError
    from pedcli.io.csv_reader import damage_note

    p = tmp_path / "g.csv"
    for raw, line in ((b"a,b\n1,\xef\xbb\xbf2\n", 2), (b"a,b\n1,2\n3,\x0c4\n", 3),
                      (b"a,b\n1,\x0b2\n", 2)):
        p.write_bytes(raw)
        with pytest.raises(SchemaError, match=f"line {line}: a "):
            damage_note(p)
    for raw in (b"\xef\xbb\xbfa,b\n1,2\n", b"a\tb\r\n1\t2\r\n", "a,b\né,2\n".encode()):
        p.write_bytes(raw)
        assert damage_note(p) is None
