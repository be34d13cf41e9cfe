"""Streaming CSV reading into typed Arrow batches, with errors that name line and column.

``pyarrow.csv`` parses and converts whole blocks in C++; when it rejects a block, the file is
scanned with the ``csv`` module to name the first bad line and column for the user.
Empty cells and ``NaN``/``inf`` in numeric columns become missing/non-finite values that the
ingest stream repairs (drops and counts); they are not errors.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv

from pedcli.errors import InputError, SchemaError
from pedcli.io.files import check_regular

DEFAULT_BLOCK_BYTES = 4 << 20
_NULLS = ["", "NA", "N/A", "NULL", "null"]  # not "none": a gaze target kind


def read_header(path: str | Path, expected: Sequence[str]) -> list[str]:
    """The column names of a CSV file; raise if it is missing, empty or has no header."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"no such file; expected a CSV file with columns {','.join(expected)}",
                         p)
    if p.is_dir():
        raise InputError("is a folder; expected a CSV file", p)
    check_regular(p)
    with open(p, "rb") as fh:
        first = fh.readline(1 << 20)
    if not first.strip():
        raise InputError(f"empty file; expected a header line {','.join(expected)}", p)
    try:
        text = first.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"line 1: not UTF-8 text ({exc.reason})", p) from exc
    try:
        return [c.strip() for c in next(csv.reader([text]))]
    except csv.Error as exc:  # e.g. a carriage return inside an unquoted name
        raise InputError(f"line 1: not a CSV header line ({exc})", p) from exc


_BOM = b"\xef\xbb\xbf"
# control characters no CSV of numbers and ids holds (tab, CR and LF are text), and a BOM
_ODD = re.compile(rb"[\x01-\x08\x0b\x0c\x0e-\x1f\x7f]|\xef\xbb\xbf")


def damage_note(path: str | Path, chunk_bytes: int = 1 << 20) -> str | None:
    """Scan a text file for signs of damage. A NUL byte (a binary or overwritten file: it
    would end up inside an id), another control character or a byte-order mark past the
    start (two files joined) raises :class:`SchemaError` naming its line; a last line
    without its line end (a file cut short: its last row may have lost digits) is returned
    as a note for a warning. None when neither is found."""
    p = Path(path)
    check_regular(p)
    line, last, start = 1, b"\n", 0
    with open(p, "rb") as fh:
        while chunk := fh.read(chunk_bytes):
            nul = chunk.find(b"\x00")
            if nul >= 0:
                at = line + chunk.count(b"\n", 0, nul)
                raise SchemaError(f"line {at}: a NUL byte; expected text (a damaged or "
                                  "binary file?)", p)
            odd = _ODD.search(chunk, 3 if start == 0 and chunk.startswith(_BOM) else 0)
            if odd is not None:
                at = line + chunk.count(b"\n", 0, odd.start())
                what = ("a byte-order mark (U+FEFF) inside the text (two files joined?)"
                        if odd.group() == _BOM else
                        f"a control character (0x{odd.group()[0]:02x}); expected text")
                raise SchemaError(f"line {at}: {what}", p)
            line += chunk.count(b"\n")
            last = chunk[-1:]
            start += len(chunk)
    if last not in (b"\n", b"\r"):
        return (f"the last line ({line}) has no line end: the file may have been cut short "
                "(its last line was read as it is)")
    return None


def iter_csv_batches(path: str | Path, types: Mapping[str, pa.DataType],
                     required: Sequence[str],
                     block_bytes: int = DEFAULT_BLOCK_BYTES) -> Iterator[tuple[pa.Table, int]]:
    """Yield ``(table, first_line)`` blocks of the columns of ``types`` present in the file.

    ``required`` columns must be in the header (else :class:`SchemaError` naming them);
    optional columns absent from the file are absent from the tables. ``first_line`` is the
    1-based file line of the block's first row (the header is line 1).
    """
    p = Path(path)
    header = read_header(p, list(types))
    missing = [c for c in required if c not in header]
    if missing:
        raise SchemaError(f"missing column(s) {', '.join(missing)}; expected "
                          f"{','.join(types)} (found {','.join(header)})", p)
    dupes = sorted({c for c in header if header.count(c) > 1 and c in types})
    if dupes:
        raise SchemaError(f"column(s) {', '.join(dupes)} appear more than once", p)
    present = [c for c in types if c in header]
    convert = pacsv.ConvertOptions(
        column_types={c: types[c] for c in present}, include_columns=present,
        null_values=_NULLS, strings_can_be_null=True, quoted_strings_can_be_null=True)
    read = pacsv.ReadOptions(block_size=block_bytes, use_threads=False,
                             column_names=header, skip_rows=1)
    line = 2
    try:
        reader = pacsv.open_csv(p, read_options=read, convert_options=convert)
        for batch in reader:
            table = _trimmed(pa.Table.from_batches([batch]).select(present))
            yield table, line
            line += table.num_rows
    except (pa.ArrowInvalid, pa.ArrowTypeError, UnicodeDecodeError) as exc:
        _locate_error(p, header, types)
        raise SchemaError(f"cannot read the CSV file near line {line}: {exc}", p) from exc


def _trimmed(table: pa.Table) -> pa.Table:
    """Text cells without the spaces around them: a file written with ``", "`` between its
    cells (numpy.savetxt, hand edits) gave ids `` p01`` that named other pedestrians than
    ``p01`` (numbers were read either way)."""
    import pyarrow.compute as pc

    for i, f in enumerate(table.schema):
        if pa.types.is_string(f.type) or pa.types.is_large_string(f.type):
            col = pc.utf8_trim_whitespace(table.column(i))
            empty = pc.is_in(col, value_set=pa.array(list(_NULLS), f.type))  # " " as ""
            table = table.set_column(i, f, pc.if_else(empty, pa.scalar(None, f.type), col))
    return table


def _locate_error(path: Path, header: list[str], types: Mapping[str, pa.DataType]) -> None:
    """Scan the file with the ``csv`` module; raise :class:`SchemaError` at the first bad cell."""
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            rows = csv.reader(fh)
            next(rows, None)
            for row in rows:
                line = rows.line_num
                if len(row) != len(header):
                    if not row or (len(row) == 1 and not row[0].strip()):
                        continue
                    raise SchemaError(f"line {line}: expected {len(header)} fields "
                                      f"({','.join(header)}), found {len(row)}", path)
                for name, value in zip(header, row, strict=True):
                    typ = types.get(name)
                    if typ is None:
                        continue
                    _check_cell(value, typ, name, line, path)
    except UnicodeDecodeError as exc:
        raise SchemaError(f"not UTF-8 text ({exc.reason} at byte {exc.start})", path) from exc
    except csv.Error as exc:
        raise SchemaError(f"not a readable CSV file: {exc}", path) from exc


def _check_cell(value: str, typ: pa.DataType, name: str, line: int, path: Path) -> None:
    v = value.strip()
    if v in _NULLS:
        return
    if pa.types.is_floating(typ):
        try:
            float(v)
        except ValueError:
            raise SchemaError(f"line {line}, column {name}: expected a number, found {value!r}",
                              path) from None
    elif pa.types.is_integer(typ):
        try:
            f = float(v)
        except ValueError:
            f = math.nan
        if not math.isfinite(f) or not f.is_integer() or abs(f) >= 2**31:
            raise SchemaError(f"line {line}, column {name}: expected an integer, "
                              f"found {value!r}", path)
        if v != str(int(f)):  # e.g. "1.0": pyarrow refuses it for an integer column
            raise SchemaError(f"line {line}, column {name}: expected an integer, "
                              f"found {value!r}", path)
    elif pa.types.is_boolean(typ) and v.lower() not in ("true", "false", "1", "0"):
        raise SchemaError(f"line {line}, column {name}: expected true or false, "
                          f"found {value!r}", path)

