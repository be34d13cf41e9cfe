"""Parquet files describe themselves: pedcli version, table, frame, units, column meanings."""

from __future__ import annotations

import json

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli import __version__
from pedcli.io.parquet import read_metadata, table_metadata, write_table
from pedcli.tables import ALL_TABLES, PEDESTRIANS, column_unit


@pytest.mark.parametrize("name", sorted(ALL_TABLES))
def test_every_column_of_every_table_has_a_meaning(name: str) -> None:
    spec = ALL_TABLES[name]
    docs = json.loads(table_metadata(spec)["columns"])
    assert list(docs) == spec.columns, f"columns without a line in tables.COLUMN_DOCS: " \
        f"{sorted(set(spec.columns) - set(docs))}"
    assert all(d and "\n" not in d for d in docs.values())


def test_units_follow_the_column_names() -> None:
    assert [column_unit(c) for c in ("t_s", "x_m", "av_speed_mps", "road_heading_rad",
                                     "start_time_ns", "gaze_ratio", "lanes")] == \
        ["s", "m", "m/s", "rad", "ns", None, None]


def test_written_file_carries_the_metadata_and_same_bytes(tmp_path) -> None:
    df = pd.DataFrame({"session_id": ["s"], "pedestrian_id": ["p"], "t_s": [0.5],
                       "x_m": [1.0], "y_m": [-2.0]})
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    write_table(df, PEDESTRIANS, a)
    write_table(df, PEDESTRIANS, b)
    assert a.read_bytes() == b.read_bytes()
    meta = read_metadata(a)
    assert meta["pedcli_version"] == __version__
    assert meta["pedcli_table"] == "pedestrians"
    assert meta["units"] == {"t_s": "s", "x_m": "m", "y_m": "m"}
    assert "crosswalk" in meta["columns"]["x_m"]
    raw = pq.read_metadata(a).metadata
    assert raw[b"pedcli_version"] == __version__.encode()
    assert not any(k.startswith(b"ARROW:") or k == b"pandas" for k in raw)


def test_metadata_of_a_foreign_file_is_empty(tmp_path) -> None:
    pq.write_table(pa.table({"a": [1]}), tmp_path / "x.parquet")
    assert read_metadata(tmp_path / "x.parquet") == {}
