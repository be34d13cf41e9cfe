"""The features stage on files: outputs, determinism across workers, bad input, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli.errors import InputError, SchemaError
from pedcli.features.stage import run_features
from pedcli.io.outdir import MANIFEST
from pedcli.io.parquet import read_table, write_table
from pedcli.tables import ACTIONS_TABLE, CROSSINGS, GAPS, GAZE, PEDESTRIANS, SESSIONS, VEHICLES
from tests.features.scripted import base_scene

SPECS = {"pedestrians": PEDESTRIANS, "vehicles": VEHICLES, "gaze": GAZE, "sessions": SESSIONS}
OUTPUTS = ["actions.parquet", "gaps.parquet", "crossings.parquet", "features_report.json",
           "params.json"]


def write_tracks(folder: Path, tables: dict[str, pd.DataFrame]) -> Path:
    for name, spec in SPECS.items():
        write_table(tables[name], spec, folder / f"{name}.parquet")
    return folder


def three_sessions() -> dict[str, pd.DataFrame]:
    scenes = [base_scene(seed=i, session_id=f"s{i}", mirror_y=bool(i % 2), gaze=i != 2)
              for i in range(3)]
    return {name: pd.concat([getattr(s, name) for s in scenes], ignore_index=True)
            for name in SPECS}


@pytest.fixture
def tracks(tmp_path: Path) -> Path:
    return write_tracks(tmp_path / "tracks", three_sessions())


def test_writes_every_output_in_schema(tracks: Path, tmp_path: Path) -> None:
    out = tmp_path / "features"
    res = run_features(tracks, out)
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUTS, MANIFEST])
    gaps = read_table(out / "gaps.parquet", GAPS)
    acts = read_table(out / "actions.parquet", ACTIONS_TABLE)
    cr = read_table(out / "crossings.parquet", CROSSINGS)
    # per base scene: one gap evaluated at zone entry, three at their start, one accepted
    assert len(gaps) == 12 and gaps["accepted"].sum() == 3
    assert (gaps["evaluated_at"] == "zone_entry").sum() == 3
    assert len(cr) == 3 and set(acts["action"]) == {"approach", "wait", "cross", "walkaway"}
    assert pq.read_schema(out / "crossings.parquet").equals(CROSSINGS.schema)
    rep = json.loads((out / "features_report.json").read_text())
    assert rep["sessions_without_gaze"] == ["s2"]
    assert [s["gaps_evaluated"] for s in rep["sessions"]] == [4, 4, 4]
    assert rep["totals"]["gaps_evaluated_at_zone_entry"] == 3
    assert rep["totals"]["crossings"] == 3 and rep["truth_check"] is None
    assert res.report["sessions"][2]["gaps_gaze_ratio_nan"] == 4
    params = json.loads((out / "params.json").read_text())
    assert params["params"]["guards"]["wait_speed_mps"] == 0.3
    assert set(params["inputs"]) == set(SPECS)


def test_output_identical_with_workers(tracks: Path, tmp_path: Path) -> None:
    run_features(tracks, tmp_path / "w1", workers=1)
    run_features(tracks, tmp_path / "w2", workers=2)
    for name in OUTPUTS:
        assert (tmp_path / "w1" / name).read_bytes() == (tmp_path / "w2" / name).read_bytes(), name


def test_missing_table_names_the_folder(tracks: Path, tmp_path: Path) -> None:
    (tracks / "gaze.parquet").unlink()
    with pytest.raises(InputError, match=r"gaze\.parquet"):
        run_features(tracks, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_schema_mismatch_names_the_file(tracks: Path, tmp_path: Path) -> None:
    df = pq.read_table(tracks / "vehicles.parquet").to_pandas().drop(columns=["speed_mps"])
    pq.write_table(pa.Table.from_pandas(df), tracks / "vehicles.parquet")
    with pytest.raises(SchemaError) as err:
        run_features(tracks, tmp_path / "out")
    assert "vehicles.parquet" in str(err.value) and "speed_mps" in str(err.value)


def test_unknown_session_is_an_error(tmp_path: Path) -> None:
    tables = three_sessions()
    tables["sessions"] = tables["sessions"].iloc[:2]
    tracks = write_tracks(tmp_path / "t", tables)
    with pytest.raises(SchemaError, match="s2"):
        run_features(tracks, tmp_path / "out")


def test_cli_runs_and_fails_cleanly(tracks: Path, tmp_path: Path, cli) -> None:
    out = tmp_path / "cli"
    ok = cli("features", tracks, "--out", out)
    assert ok.code == 0, ok.err
    assert "counts per session" in ok.out and "s1" in ok.out
    assert (out / "gaps.parquet").exists()
    bad = cli("features", tmp_path / "nope", "--out", out, "--quiet")
    assert bad.code == 2 and "Traceback" not in bad.err
    assert "nope" in bad.err and len(bad.err.strip().splitlines()) == 1
