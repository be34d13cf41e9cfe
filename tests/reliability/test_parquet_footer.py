"""Round 6: a damaged Parquet footer is refused before pyarrow reads it
(pedcli/io/parquet_footer.py).

Measured before the check (pedcli 6af7f3c, the sample logs' pedestrians.parquet, every footer
byte set to 0, 127, 128 or flipped): a column chunk's physical type changed to BOOLEAN or an
unknown number made ``pedcli features`` hang for ever (pyarrow's row-group pruning by
statistics waits on a failed task) and pyarrow's statistics abort the process (SIGABRT,
``terminate called after throwing ... ColumnMetaData type does not match ColumnDescriptor
physical type``): neither a pedcli error line nor an exit code 2.
"""

from __future__ import annotations

import io
import json
import os
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pedcli.errors import SchemaError
from pedcli.io.parquet import write_table
from pedcli.io.parquet_footer import (
    FooterError,
    _Reader,
    check_footer_bytes,
    footer_bytes,
    verify_parquet,
)
from pedcli.tables import PEDESTRIANS

REPO = Path(__file__).resolve().parents[2]


def _pedestrians(path: Path, sessions: int = 2, rows: int = 60) -> Path:
    df = pd.DataFrame({
        "session_id": [f"s{k}" for k in range(sessions) for _ in range(rows)],
        "pedestrian_id": "p0",
        "t_s": [0.1 * i for _ in range(sessions) for i in range(rows)],
        "x_m": 1.0, "y_m": [0.05 * i for _ in range(sessions) for i in range(rows)]})
    write_table(df, PEDESTRIANS, path)
    return path


def _type_byte(path: Path, group: int = 0, column: int = 0) -> int:
    """The file offset of the byte holding a column chunk's physical type (found by
    decoding the footer with each byte changed: the one that changes only that field)."""
    footer, start, _ = footer_bytes(path)
    want = _Reader(footer).struct()
    for off in range(len(footer)):
        b = bytearray(footer)
        b[off] = 0
        try:
            got = _Reader(bytes(b)).struct()
            chunk = got[4][group][1][column][3]
        except (FooterError, LookupError, TypeError):
            continue
        if chunk.get(1) == 0 and want[4][group][1][column][3].get(1) != 0:
            chunk[1] = want[4][group][1][column][3][1]
            if got == want:
                return start + off
    raise LookupError("no type byte")


@pytest.mark.slow
@pytest.mark.parametrize("value", [0, 127])
def test_a_column_chunk_of_another_type_is_one_line_not_a_hang(tmp_path: Path,
                                                               value: int) -> None:
    """``pedcli features`` on tracks whose session_id chunk says BOOLEAN (0) or an unknown
    type (127): before, it hung for ever; now one line naming the file, exit 2, no out."""
    from pedcli.ingest import ingest

    tracks = tmp_path / "tracks"
    ingest([REPO / "sample_logs" / "mcap" / "p01-aggressive.mcap"], tracks)
    target = tracks / "pedestrians.parquet"
    pos = _type_byte(target)
    raw = bytearray(target.read_bytes())
    raw[pos] = value
    target.write_bytes(bytes(raw))
    out = tmp_path / "features"
    proc = subprocess.run([sys.executable, "-m", "pedcli", "features", str(tracks), "--out",
                           str(out), "--workers", "1"], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"}, check=False)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr[-500:]
    assert len(lines) == 1 and lines[0].startswith("pedcli: error: "), lines
    assert "pedestrians.parquet" in lines[0] and "footer is damaged" in lines[0], lines[0]
    assert not out.exists()


# every footer byte of a small table, set to these: refused by verify_parquet, or read by
# pyarrow's riskiest paths (statistics, filtered reads) without an abort or a hang
_CHILD = textwrap.dedent("""
    import faulthandler, json, sys
    faulthandler.dump_traceback_later(240, exit=True)
    import pyarrow as pa, pyarrow.parquet as pq
    from pedcli.errors import SchemaError
    from pedcli.io.parquet_footer import verify_parquet
    src, work, values = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    raw = open(src, "rb").read()
    (flen,) = __import__("struct").unpack("<I", raw[-8:-4])
    start = len(raw) - 8 - flen
    refused = passed = 0
    for pos in range(start, len(raw) - 8):
        for v in values:
            new = raw[pos] ^ 0xFF if v < 0 else v
            if new == raw[pos]:
                continue
            d = bytearray(raw); d[pos] = new
            path = f"{work}/{pos}-{new}.parquet"
            open(path, "wb").write(d)
            print(pos, new, file=sys.stderr, flush=True)  # the case, if this one aborts
            try:
                verify_parquet(path)
            except SchemaError:
                refused += 1
                continue
            passed += 1
            for op in range(3):
                try:
                    if op == 0:
                        m = pq.read_metadata(path)
                        for g in range(m.num_row_groups):
                            for c in range(m.num_columns):
                                s = m.row_group(g).column(c).statistics
                                if s is not None and s.has_min_max:
                                    s.min, s.max
                    elif op == 1:
                        pq.read_table(path, filters=[("session_id", "==", "s1")],
                                      page_checksum_verification=True)
                    else:
                        f = pq.ParquetFile(path, page_checksum_verification=True)
                        for g in range(f.num_row_groups):
                            f.read_row_group(g)
                except (OSError, ValueError, pa.ArrowException):
                    pass
    print(json.dumps({"refused": refused, "passed": passed}))
""")


def _optional_columns(path: Path) -> Path:
    """A table of nullable columns (their size statistics hold definition-level histograms:
    a repetition type changed to REQUIRED aborted pyarrow)."""
    n = 80
    table = pa.table({"session_id": [f"s{i % 2}" for i in range(n)],
                      "gap_s": [None if i % 5 == 0 else 0.1 * i for i in range(n)],
                      "label": [None if i % 7 == 0 else f"x{i % 3}" for i in range(n)]})
    pq.write_table(table, path, compression="zstd", write_page_checksum=True)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("make", [_pedestrians, _optional_columns])
def test_no_footer_byte_verify_passes_aborts_or_hangs_pyarrow(tmp_path: Path,
                                                               make: object) -> None:
    """Every footer byte set to 0 or 127 (the values that aborted and hung pyarrow on the
    sample logs' tables) or flipped: refused by verify_parquet, or read by pyarrow's
    statistics, filtered and row-group reads without an abort or a hang."""
    src = make(tmp_path / "table.parquet")  # type: ignore[operator]
    work = tmp_path / "cases"
    work.mkdir()
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(src), str(work), "[0, 127, -1]"],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "OMP_NUM_THREADS": "1"}, check=False)
    last = proc.stderr.strip().splitlines()[-1:] if proc.stderr.strip() else []
    assert proc.returncode == 0, f"rc {proc.returncode} at case (pos, value) {last}"
    counts = json.loads(proc.stdout.strip().splitlines()[-1])
    assert counts["refused"] > 0 and counts["passed"] > 0, counts


def _bytes(table: pa.Table, **options: object) -> bytes:
    buf = io.BytesIO()
    pq.write_table(table, buf, **options)  # type: ignore[arg-type]
    return buf.getvalue()


def _check(raw: bytes) -> None:
    (flen,) = struct.unpack("<I", raw[-8:-4])
    start = len(raw) - 8 - flen
    check_footer_bytes(raw[start:len(raw) - 8], start)


@pytest.mark.parametrize("options", [
    {}, {"compression": "snappy", "row_group_size": 7}, {"data_page_version": "2.0"},
    {"use_dictionary": False, "write_statistics": False}, {"write_page_index": True},
    {"use_deprecated_int96_timestamps": True}, {"compression": "brotli", "row_group_size": 1},
    {"version": "1.0"}, {"write_page_checksum": True},
    {"column_encoding": {"f": "BYTE_STREAM_SPLIT", "i": "DELTA_BINARY_PACKED"},
     "use_dictionary": False},
])
def test_files_other_writers_make_pass(options: dict[str, object]) -> None:
    """Nested, fixed-width, decimal, timestamp, null and map columns, every layout pyarrow
    writes, pandas' own files and empty tables: well-formed footers are not refused."""
    import datetime
    import decimal

    n = 50
    table = pa.table({
        "i": pa.array(range(n), pa.int64()), "f": pa.array([0.5 * i for i in range(n)]),
        "h": pa.array([i % 7 for i in range(n)], pa.int8()),
        "b": pa.array([i % 2 == 0 for i in range(n)]),
        "s": pa.array([None if i % 4 == 0 else f"x{i % 3}" for i in range(n)]),
        "l": pa.array([[i] * (i % 3) for i in range(n)], pa.list_(pa.int32())),
        "st": pa.array([{"a": i, "b": str(i)} if i % 5 else None for i in range(n)]),
        "fsb": pa.array([bytes([i]) * 3 for i in range(n)], pa.binary(3)),
        "dec": pa.array([decimal.Decimal(i) / 100 for i in range(n)], pa.decimal128(20, 2)),
        "ts": pa.array([datetime.datetime(2020, 1, 1) + datetime.timedelta(seconds=i)
                        for i in range(n)], pa.timestamp("ns")),
        "nul": pa.nulls(n),
        "m": pa.array([{"k": i} for i in range(n)], pa.map_(pa.string(), pa.int64())),
    })
    _check(_bytes(table, **options))
    _check(_bytes(table.slice(0, 0), **options))


def test_pandas_files_and_a_text_file_pass_to_pyarrow(tmp_path: Path) -> None:
    p = tmp_path / "t.parquet"
    pd.DataFrame({"a": [1, 2, None], "b": ["x", None, "z"]}).to_parquet(p)
    verify_parquet(p)
    text = tmp_path / "text.parquet"
    text.write_text("a,b\n1,2\n")
    verify_parquet(text)  # not Parquet: left to pyarrow, whose error names the file


@pytest.mark.parametrize(("edit", "match"), [
    (lambda f: f[:len(f) // 2], "footer"),
    (lambda f: f + b"\x00", "ends at byte"),
    (lambda f: b"\x19\xfc" + f, None),
])
def test_a_mangled_footer_is_a_schema_error_naming_the_file(tmp_path: Path, edit: object,
                                                            match: str | None) -> None:
    src = _pedestrians(tmp_path / "pedestrians.parquet")
    raw = src.read_bytes()
    (flen,) = struct.unpack("<I", raw[-8:-4])
    start = len(raw) - 8 - flen
    footer = edit(raw[start:len(raw) - 8])  # type: ignore[operator]
    src.write_bytes(raw[:start] + footer + struct.pack("<I", len(footer)) + b"PAR1")
    with pytest.raises(SchemaError, match=match) as info:
        verify_parquet(src, "pedestrians")
    assert str(info.value).startswith(f"{src}: cannot read the pedestrians table: its footer")


def test_a_file_without_its_leading_magic_is_still_checked(tmp_path: Path) -> None:
    """pyarrow reads a file whose first 4 bytes are not PAR1 (round 6: the same outputs), so
    its footer is checked all the same: a damaged chunk type there is refused, not read."""
    src = _pedestrians(tmp_path / "pedestrians.parquet")
    raw = bytearray(src.read_bytes())
    raw[_type_byte(src)] = 0
    raw[:4] = b"XXXX"
    src.write_bytes(bytes(raw))
    with pytest.raises(SchemaError, match="physical type BOOLEAN"):
        verify_parquet(src, "pedestrians")
