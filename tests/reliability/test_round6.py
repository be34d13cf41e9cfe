"""Round 6 of the hostile-input generator: what it found, each fixed in the library and
pinned here (docs/reliability.md, round 6)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pedcli.io.parquet import read_filtered
from tests.reliability.conftest import SAMPLE_LOGS, call


def test_dictionary_encoded_ids_are_read_by_session(tmp_path: Path) -> None:
    """A table whose session_id another writer dictionary-encoded (pandas' category, Spark):
    predict refused it (`Array type doesn't match type of values set: string vs
    dictionary<...>`); the filtered read now decodes the key column first."""
    ids = [f"s{i % 3}" for i in range(90)]
    table = pa.table({"session_id": pa.array(ids).dictionary_encode(),
                      "t_s": [0.1 * i for i in range(90)]})
    path = tmp_path / "t.parquet"
    pq.write_table(table, path, row_group_size=20)
    got = read_filtered(path, [("session_id", "in", ["s1"])])
    assert got.num_rows == 30
    assert set(got.column("session_id").cast(pa.string()).to_pylist()) == {"s1"}
    assert read_filtered(path, [("session_id", "==", "s2")]).num_rows == 30


@pytest.mark.slow
def test_spaces_after_the_separators_give_the_same_ids(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """A CSV session written with ``", "`` between its cells (numpy.savetxt, hand edits):
    ingest read the ids as `` p01`` -- other pedestrians and vehicles than the file's, the
    gaze target `` `` instead of empty -- without a word. Text cells are trimmed now: the
    same tables as the file without the spaces."""
    plain, spaced = tmp_path / "plain", tmp_path / "spaced"
    shutil.copytree(SAMPLE_LOGS / "csv" / "p01-normal", plain)
    shutil.copytree(plain, spaced)
    for name in ("pedestrian.csv", "vehicles.csv", "gaze.csv"):
        p = spaced / name
        p.write_text(p.read_text().replace(",", ", "))
    for src in (plain, spaced):
        result = call(["ingest", str(src), "--out", str(tmp_path / f"{src.name}-out"),
                       "--quiet"], capsys)
        assert result.code == 0, result.err
    for table in ("pedestrians", "vehicles", "gaze"):
        a = pq.read_table(tmp_path / "plain-out" / f"{table}.parquet")
        b = pq.read_table(tmp_path / "spaced-out" / f"{table}.parquet")
        assert a.equals(b), table
    ids = pq.read_table(tmp_path / "spaced-out" / "gaze.parquet").column("target_id")
    assert pc.sum(pc.equal(ids, "")).as_py() in (None, 0)


@pytest.fixture(scope="module")
def predictions(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from pedcli.cli import main

    root = tmp_path_factory.mktemp("r6-pred")
    for argv in (["ingest", str(SAMPLE_LOGS / "mcap" / "p01-aggressive.mcap"), "--out",
                  str(root / "tracks")],
                 ["predict", str(root / "tracks"), "--out", str(root / "pred"), "--horizon-s",
                  "2", "--stride-s", "2", "--samples", "1"]):
        try:
            main([*argv, "--quiet"])
        except SystemExit as exc:
            assert exc.code in (0, None), argv
    return root / "pred"


@pytest.mark.slow
def test_float32_predictions_are_scored(predictions: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Predictions another tool stored as float32: evaluate ended in an internal error
    (exit 70: the origin key's int64 view of a float32 array had half its length); the
    columns are read as float64 now, and score as the float64 file does to float32
    precision."""
    import json

    copy = tmp_path / "pred32"
    shutil.copytree(predictions, copy)
    t = pq.read_table(copy / "predictions.parquet")
    t = pa.table({n: t.column(n).cast(pa.float32()) if pa.types.is_float64(
        t.schema.field(n).type) else t.column(n) for n in t.column_names})
    pq.write_table(t, copy / "predictions.parquet")
    for src, out in ((predictions, "ev64"), (copy, "ev32")):
        result = call(["evaluate", str(src), "--out", str(tmp_path / out), "--quiet"], capsys)
        assert result.code == 0, result.err
    a, b = (json.loads((tmp_path / o / "trajectory_metrics.json").read_text())["rows"]
            for o in ("ev64", "ev32"))
    assert len(a) == len(b) > 0
    for ra, rb in zip(a, b, strict=True):
        assert ra["n"] == rb["n"] and abs(ra["ade_m"] - rb["ade_m"]) < 1e-3


@pytest.mark.slow
def test_params_json_a_broken_link_is_refused_not_absent(predictions: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    """predict's params.json beside the predictions replaced by a link to nothing: evaluate
    read it as absent (no history, no gap model named) without a word."""
    copy = tmp_path / "pred"
    shutil.copytree(predictions, copy)
    (copy / "params.json").unlink()
    (copy / "params.json").symlink_to(copy / "moved" / "params.json")
    result = call(["evaluate", str(copy), "--out", str(tmp_path / "ev"), "--quiet"], capsys)
    assert result.code == 2 and "params.json: broken symbolic link" in result.err, result.err
    assert not (tmp_path / "ev").exists()


DUT = Path(__file__).resolve().parents[3] / "shared" / "data" / "dut"


@pytest.mark.skipif(not (DUT / "intersection_02_traj_ped_filtered.csv").exists(),
                    reason="../shared/data/dut absent")
@pytest.mark.slow
@pytest.mark.parametrize(("name", "factor"), [("ped", 100.0), ("veh", 1000.0)])
def test_a_track_file_in_other_units_is_named_not_the_ratio(
        name: str, factor: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """DUT-style tracks of one file in centimetres or millimetres: the error named the ratio
    file and called its ratio inverted; now it names the track file and says why."""
    import csv

    clip = tmp_path / "dut"
    clip.mkdir()
    for p in DUT.glob("intersection_02_*"):
        shutil.copy(p, clip / p.name)
        (clip / p.name).chmod(0o644)
    target = clip / f"intersection_02_traj_{name}_filtered.csv"
    rows = list(csv.reader(target.read_text().splitlines()))
    cols = [rows[0].index(c) for c in ("x_est", "y_est")]
    for r in rows[1:]:
        for i in cols:
            r[i] = repr(float(r[i]) * factor)
    with open(target, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    result = call(["convert", "dut", str(clip), "--out", str(tmp_path / "out"), "--quiet"],
                  capsys)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert f"{target}: its positions span" in lines[0] and "other units" in lines[0], lines[0]


@pytest.mark.parametrize(("text", "needle"), [
    ('{"a": 1, "a": 2}', "'a' appear more than once"),
    ('{"a": NaN}', "NaN is not JSON"), ('{"a": [1, -Infinity]}', "-Infinity is not JSON"),
    ('{"a": 1e400}', "beyond a float")])
def test_strict_json_refuses_what_json_loads_reads_silently(text: str, needle: str) -> None:
    """json.loads keeps the last of a key given twice and reads NaN / Infinity / 1e400 as
    floats; the readers of predict's params.json, comparison.json and the report's result
    files refuse them (pedcli never writes them: jsonio.dumps writes null)."""
    from pedcli.io.jsonio import loads_strict

    with pytest.raises(ValueError, match=needle):
        loads_strict(text)
    assert loads_strict('{"a": [1.5, {"b": null}]}') == {"a": [1.5, {"b": None}]}


def test_a_comparison_json_with_a_nan_token_is_refused(tmp_path: Path) -> None:
    from pedcli.compare.result import ComparisonResult
    from pedcli.errors import InputError

    p = tmp_path / "comparison.json"
    p.write_text('{"ks": NaN}')
    with pytest.raises(InputError, match="NaN is not JSON") as info:
        ComparisonResult.load(p)
    assert str(info.value).startswith(str(p))


def _tracks_dataset(root: Path, veh_rows: int = 20) -> Path:
    import pandas as pd
    import yaml

    t = [0.1 * i for i in range(20)]
    pd.DataFrame({"t": t, "id": 1, "x": 0.0, "y": [-5 + 0.5 * i for i in range(20)]}).to_csv(
        root / "ped.csv", index=False)
    tv = [0.1 * i for i in range(veh_rows)]
    pd.DataFrame({"t": tv, "id": 7, "x": [-20 + 1.0 * i for i in range(veh_rows)],
                  "y": 1.5}).to_csv(root / "veh.csv", index=False)
    spec = {"columns": {"time": "t", "id": "id", "x": "x", "y": "y"},
            "scene": {"crosswalk_centre_m": [0.0, 0.0], "road_heading_rad": 0.0, "lanes": 2,
                      "lane_width_m": 3.5, "crosswalk_width_m": 3.0},
            "sessions": [{"id": "s1", "sources": [
                {"files": "ped.csv", "agent": "pedestrian"},
                {"files": "veh.csv", "agent": "vehicle"}]}]}
    (root / "spec.yaml").write_text(yaml.safe_dump(spec))
    return root / "spec.yaml"


def test_convert_tracks_checks_out_and_writes_a_manifest(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    """convert tracks never checked --out (the dataset's own folder was written into) and
    wrote no manifest (a second run's sessions were added to the first's)."""
    from pedcli.io.outdir import MANIFEST

    spec = _tracks_dataset(tmp_path)
    result = call(["convert", "tracks", str(spec), "--out", str(tmp_path), "--quiet"], capsys)
    assert result.code == 2 and "--out holds the input" in result.err, result.err
    assert not (tmp_path / "s1").exists()
    out = tmp_path / "sessions"
    assert call(["convert", "tracks", str(spec), "--out", str(out), "--quiet"],
                capsys).code == 0
    assert (out / MANIFEST).is_file() and (out / "s1" / "pedestrian.csv").is_file()


@pytest.mark.parametrize(("edit", "needle"), [
    (lambda t: t.replace("\n0.0,1,", "\n0.0,,", 1), "column id: no id"),
    (lambda t: t + t.split("\n", 1)[1], "has two samples"),
])
def test_convert_tracks_refuses_empty_ids_and_twice_seen_vehicles(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: object, needle: str) -> None:
    """An empty id cell became an agent named ""; vehicle samples given twice were kept
    (a speed of inf, NumPy warnings on stderr). Both refused in one line naming the file."""
    spec = _tracks_dataset(tmp_path)
    target = tmp_path / ("ped.csv" if "no id" in needle else "veh.csv")
    target.write_text(edit(target.read_text()))  # type: ignore[operator]
    result = call(["convert", "tracks", str(spec), "--out", str(tmp_path / "out"),
                   "--quiet"], capsys)
    lines = result.err.strip().splitlines()
    assert result.code == 2 and len(lines) == 1, result.err
    assert str(target) in lines[0] and needle in lines[0], lines[0]
