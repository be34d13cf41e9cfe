"""Parquet files describe themselves: pedcli version, table, frame, units, column meanings."""

from __future__ import annotations

import json

import numpy as np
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


def _peds() -> pd.DataFrame:
    t = np.sort(np.random.default_rng(0).uniform(0.0, 50.0, 50))  # incompressible values
    return pd.DataFrame({"session_id": ["s"] * 50, "pedestrian_id": ["p"] * 50,
                         "t_s": t, "x_m": 1.0, "y_m": 2.0})


def test_a_flipped_byte_in_a_data_page_is_refused_not_read(tmp_path) -> None:
    """A bit flipped among the stored values still decodes (zstd, Parquet) to other times;
    the page's CRC, written and checked by pedcli, refuses it."""
    from pedcli.errors import SchemaError
    from pedcli.io.parquet import read_table

    path = tmp_path / "pedestrians.parquet"
    write_table(_peds(), PEDESTRIANS, path)
    good = path.read_bytes()
    col = pq.ParquetFile(path).metadata.row_group(0).column(2)  # t_s
    for offset in range(col.data_page_offset, col.data_page_offset + col.total_compressed_size):
        raw = bytearray(good)
        raw[offset] ^= 0x01
        path.write_bytes(bytes(raw))
        try:
            times = pq.read_table(path).column("t_s").to_pylist()  # no CRC check
        except (OSError, pa.ArrowException):
            continue
        if times != _peds()["t_s"].tolist():
            break  # a flip an unchecked reader takes for other times
    else:
        pytest.fail("no silent flip found")
    with pytest.raises(SchemaError, match="CRC checksum verification failed"):
        read_table(path, PEDESTRIANS)


def test_optional_column_absent_from_a_parquet_table_is_warned(tmp_path) -> None:
    from pedcli.errors import PedcliWarning
    from pedcli.io.parquet import read_table
    from pedcli.tables import VEHICLES

    path = tmp_path / "vehicles.parquet"
    pq.write_table(pa.table({"session_id": ["s"], "vehicle_id": ["v"], "t_s": [0.0],
                             "x_m": [1.0], "y_m": [2.0], "speed_mps": [3.0]}), path)
    with pytest.warns(PedcliWarning, match=r"vehicles.parquet: vehicles table without "
                      r"column\(s\) lane: read as empty"):
        df = read_table(path, VEHICLES)
    assert df["lane"].isna().all()


def _two_sessions(path) -> pd.DataFrame:
    """Two sessions in two row groups (as ingest writes a study)."""
    from pedcli.io.parquet import parquet_writer
    from pedcli.tables import validate_arrow

    df = pd.concat([_peds().assign(session_id=s) for s in ("s1", "s2")], ignore_index=True)
    table = validate_arrow(df, PEDESTRIANS, path).replace_schema_metadata(None)
    with parquet_writer(path, table.schema, PEDESTRIANS) as writer:
        for s in ("s1", "s2"):
            writer.write_table(table.filter(pa.compute.equal(table["session_id"], s)))
    return df


def _footer_flips(good: bytes):
    """Every file with one bit of its footer flipped, with the flipped offset."""
    import struct

    size = struct.unpack("<I", good[-8:-4])[0]
    for offset in range(len(good) - 8 - size, len(good) - 8):
        raw = bytearray(good)
        raw[offset] ^= 0x01
        yield offset, bytes(raw)


def test_a_flipped_byte_in_the_footer_never_gives_other_rows_or_metadata(tmp_path) -> None:
    """The page CRCs do not cover the footer: a flip in the units or column texts gave
    other metadata, one in a column name an absent column. pedcli checks them against
    pedcli_metadata_sha256: every flip is refused (one InputError naming the file) or
    reads the same rows and metadata."""
    from pedcli.errors import PedcliError
    from pedcli.io.parquet import META_DIGEST, read_table

    path = tmp_path / "pedestrians.parquet"
    df = _two_sessions(path)
    good = path.read_bytes()
    want = read_table(path, PEDESTRIANS)
    meta = read_metadata(path)
    assert META_DIGEST in meta and len(want) == 100
    unchecked_meta = refused = 0
    for offset, raw in _footer_flips(good):
        path.write_bytes(raw)
        try:  # what an unchecked reader gets (not the statistics: pyarrow aborts or
            # hangs on some of these footers when it reads them, e.g. to prune row groups)
            other = pq.read_metadata(path).metadata != pq.read_metadata(
                pa.BufferReader(good)).metadata
        except (OSError, pa.ArrowException):
            other = False
        unchecked_meta += other
        try:
            got = read_table(path, PEDESTRIANS)
            got_meta = read_metadata(path)
        except PedcliError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
            refused += 1
            continue
        assert got.equals(want), offset
        # or none at all (the key-value list itself lost: read as another tool's file)
        assert got_meta in (meta, {}), offset
    assert unchecked_meta and refused  # the flips this test is about
    assert len(df) == 100
