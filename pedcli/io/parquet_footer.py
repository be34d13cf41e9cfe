"""A Parquet footer checked in Python before pyarrow reads it.

pyarrow trusts the footer's Thrift structures: measured on the sample logs' tables (every
footer byte set to 127 or 128, or flipped), a column chunk whose physical type no longer
matches its schema column makes pyarrow's statistics code throw a C++ exception nothing
catches (``terminate called ... ColumnMetaData type does not match ColumnDescriptor
physical type``): the process aborts (SIGABRT) with no pedcli error line, on every read that
prunes row groups by statistics (``pq.read_table(filters=...)``) or touches them. This
module decodes the footer with a bounded Thrift compact-protocol reader (pure Python: every
length is checked against the bytes left, nesting is limited, so it cannot hang or allocate
beyond the footer's size) and checks what pyarrow relies on: the schema tree, each column
chunk's type, codec, encodings, path and page offsets against the schema and the file, the
statistics' widths, and the row counts. A file that fails is refused with one line naming it
(:class:`pedcli.errors.SchemaError`), before pyarrow sees it.

Files from other writers pass when their footer is well formed: only what the Parquet format
requires is checked, never pedcli's own metadata (:func:`pedcli.io.parquet.check_footer`
does that after the read).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any

from pedcli.errors import SchemaError
from pedcli.io.files import check_regular

MAGIC = b"PAR1"
_MAX_DEPTH = 48
# the physical types (parquet.thrift Type) and the width of their plain statistics
_TYPES = {0: "BOOLEAN", 1: "INT32", 2: "INT64", 3: "INT96", 4: "FLOAT", 5: "DOUBLE",
          6: "BYTE_ARRAY", 7: "FIXED_LEN_BYTE_ARRAY"}
_WIDTH = {0: 1, 1: 4, 2: 8, 3: 12, 4: 4, 5: 8}
_CODECS = range(8)       # UNCOMPRESSED ... LZ4_RAW
_ENCODINGS = range(10)   # PLAIN ... BYTE_STREAM_SPLIT
_REPETITIONS = range(3)  # REQUIRED, OPTIONAL, REPEATED


class FooterError(ValueError):
    """The footer's bytes do not decode, or decode to something no valid file holds."""


class _Reader:
    """The Thrift compact protocol over ``data``, bounded: a length or count beyond the bytes
    left is a :class:`FooterError`, never a long loop or a large allocation."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def byte(self) -> int:
        if self.pos >= len(self.data):
            raise FooterError("the footer ends inside a value")
        b = self.data[self.pos]
        self.pos += 1
        return b

    def varint(self) -> int:
        out = shift = 0
        for _ in range(10):
            b = self.byte()
            out |= (b & 0x7F) << shift
            if not b & 0x80:
                return out
            shift += 7
        raise FooterError("a number in the footer runs past 10 bytes")

    def zigzag(self) -> int:
        n = self.varint()
        return (n >> 1) ^ -(n & 1)

    def take(self, n: int) -> bytes:
        if n < 0 or n > len(self.data) - self.pos:
            raise FooterError(f"a length of {n} byte(s) runs past the footer's end")
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def value(self, ctype: int, depth: int) -> Any:
        if depth > _MAX_DEPTH:
            raise FooterError("the footer is nested too deeply")
        if ctype in (1, 2):  # a bool field's value is its type; in a list, one byte
            return ctype == 1
        if ctype == 3:
            return self.byte()
        if ctype in (4, 5, 6):
            return self.zigzag()
        if ctype == 7:
            return struct.unpack("<d", self.take(8))[0]
        if ctype == 8:
            return self.take(self.varint())
        if ctype in (9, 10):
            head = self.byte()
            size, etype = head >> 4, head & 0x0F
            if size == 15:
                size = self.varint()
            if size > len(self.data) - self.pos:  # every element takes a byte at least
                raise FooterError(f"a list of {size} item(s) is longer than the footer")
            if etype in (1, 2):
                return [self.byte() == 1 for _ in range(size)]
            return [self.value(etype, depth + 1) for _ in range(size)]
        if ctype == 11:
            size = self.varint()
            if size == 0:
                return {}
            if 2 * size > len(self.data) - self.pos:
                raise FooterError(f"a map of {size} item(s) is longer than the footer")
            kv = self.byte()
            return {self._hashable(self.value(kv >> 4, depth + 1)):
                    self.value(kv & 0x0F, depth + 1) for _ in range(size)}
        if ctype == 12:
            return self.struct(depth + 1)
        if ctype == 13:  # UUID
            return self.take(16)
        raise FooterError(f"unknown Thrift type {ctype}")

    @staticmethod
    def _hashable(v: Any) -> Any:
        return v if isinstance(v, (int, bytes, bool, float)) else repr(v)

    def struct(self, depth: int = 0) -> dict[int, Any]:
        fields: dict[int, Any] = {}
        last = 0
        while True:
            head = self.byte()
            if head == 0:
                return fields
            delta, ctype = head >> 4, head & 0x0F
            fid = last + delta if delta else self.zigzag()
            fields[fid] = self.value(ctype, depth)
            last = fid


def footer_bytes(path: Path) -> tuple[bytes, int, int]:
    """(the footer's bytes, where it starts, the file's size): the last 8 bytes give its
    length and the magic."""
    size = path.stat().st_size
    if size < 12:
        raise FooterError(f"{size} bytes, shorter than the smallest Parquet file (12)")
    with open(path, "rb") as fh:  # the leading magic: pyarrow does not read it, nor need we
        fh.seek(size - 8)
        tail = fh.read(8)
        if tail[4:] != MAGIC:
            raise FooterError("no Parquet magic bytes (PAR1) at its end"
                              + (" (an encrypted footer?)" if tail[4:] == b"PARE" else ""))
        (length,) = struct.unpack("<I", tail[:4])
        start = size - 8 - length
        if length == 0 or start < 4:
            raise FooterError(f"the footer length {length} does not fit the file "
                                f"({size} bytes)")
        fh.seek(start)
        return fh.read(length), start, size


def _int(d: dict[int, Any], fid: int, what: str, required: bool = True) -> int | None:
    v = d.get(fid)
    if v is None:
        if required:
            raise FooterError(f"{what} is missing")
        return None
    if isinstance(v, bool) or not isinstance(v, int):
        raise FooterError(f"{what} is not an integer")
    return v


def _need(d: dict[int, Any], fid: int, what: str) -> int:
    """A required integer field (:func:`_int`)."""
    v = _int(d, fid, what)
    assert v is not None  # _int raises for a missing required field
    return v


Leaf = tuple[tuple[str, ...], dict[int, Any], int, int]  # path, element, max def / rep level


def _leaves(schema: list[Any]) -> list[Leaf]:
    """The leaf columns of the flattened schema tree, with their paths (names from the
    root's child down) and their maximum definition and repetition levels."""
    if not schema or not all(isinstance(e, dict) for e in schema):
        raise FooterError("the schema is empty or not a list of elements")
    leaves: list[Leaf] = []
    pos = 0

    def walk(prefix: tuple[str, ...], depth: int, dlevel: int, rlevel: int) -> None:
        nonlocal pos
        if pos >= len(schema):
            raise FooterError("the schema tree names more columns than it lists")
        if depth > _MAX_DEPTH:
            raise FooterError("the schema is nested too deeply")
        el = schema[pos]
        pos += 1
        name = el.get(4)
        if not isinstance(name, bytes):
            raise FooterError(f"schema element {pos - 1} has no name")
        rep = _int(el, 3, f"schema element {pos - 1}'s repetition", required=depth > 0)
        if rep is not None and rep not in _REPETITIONS:
            raise FooterError(f"schema element {pos - 1} has repetition type {rep}")
        children = _int(el, 5, "", required=False)
        if depth:
            dlevel += rep != 0  # OPTIONAL and REPEATED add a definition level
            rlevel += rep == 2
        path = (*prefix, name.decode("utf-8", "replace")) if depth else ()
        if children is None or (children == 0 and depth > 0 and 1 in el):
            ptype = _int(el, 1, f"column {'.'.join(path)}'s physical type")
            if ptype not in _TYPES:
                raise FooterError(f"column {'.'.join(path)} has physical type {ptype}")
            if ptype == 7 and (_int(el, 2, f"column {'.'.join(path)}'s type length") or 0) <= 0:
                raise FooterError(f"column {'.'.join(path)} has no positive type length")
            leaves.append((path, el, dlevel, rlevel))
            return
        if children < 0 or children > len(schema) - pos:
            raise FooterError(f"schema element {pos - 1} claims {children} children")
        for _ in range(children):
            walk(path, depth + 1, dlevel, rlevel)

    walk((), 0, 0, 0)
    if pos != len(schema):
        raise FooterError(f"the schema lists {len(schema)} elements, its tree {pos}")
    return leaves


def _check_stats(stats: Any, ptype: int, type_length: int | None, where: str) -> None:
    if not isinstance(stats, dict):
        raise FooterError(f"{where}: statistics are not a structure")
    width = _WIDTH.get(ptype, type_length if ptype == 7 else None)
    for fid, name in ((1, "max"), (2, "min"), (5, "max_value"), (6, "min_value")):
        v = stats.get(fid)
        if v is None:
            continue
        if not isinstance(v, bytes):
            raise FooterError(f"{where}: statistics {name} is not bytes")
        if width is not None and len(v) != width:
            raise FooterError(f"{where}: statistics {name} has {len(v)} byte(s); a "
                                f"{_TYPES[ptype]} value has {width}")
    for fid, name in ((3, "null_count"), (4, "distinct_count")):
        n = _int(stats, fid, f"{where}: statistics {name}", required=False)
        if n is not None and n < 0:
            raise FooterError(f"{where}: statistics {name} is {n}")


def _check_sizes(sizes: Any, ptype: int, dlevel: int, rlevel: int, where: str) -> None:
    """The chunk's SizeStatistics: histograms of max level + 1 entries (pyarrow aborts on
    another length: "Definition level histogram size mismatch"), byte counts for byte arrays
    only."""
    if not isinstance(sizes, dict):
        raise FooterError(f"{where}: size statistics are not a structure")
    unencoded = _int(sizes, 1, f"{where}: unencoded byte array bytes", required=False)
    if unencoded is not None and (ptype != 6 or unencoded < 0):
        raise FooterError(f"{where}: unencoded byte array bytes {unencoded} for a "
                          f"{_TYPES[ptype]} column")
    for fid, name, level in ((2, "repetition", rlevel), (3, "definition", dlevel)):
        hist = sizes.get(fid)
        if hist is None:
            continue
        if not isinstance(hist, list) or any(
                isinstance(h, bool) or not isinstance(h, int) or h < 0 for h in hist):
            raise FooterError(f"{where}: the {name} level histogram is not counts")
        if hist and len(hist) != level + 1:
            raise FooterError(f"{where}: the {name} level histogram has {len(hist)} "
                              f"entries; the column has {level + 1} levels")


def _check_chunk(chunk: Any, leaf: Leaf, data_end: int, where: str) -> None:
    path, el, dlevel, rlevel = leaf
    if not isinstance(chunk, dict):
        raise FooterError(f"{where}: not a column chunk")
    if chunk.get(1) is not None:
        raise FooterError(f"{where}: its data lie in another file ({chunk[1]!r})")
    meta = chunk.get(3)
    if not isinstance(meta, dict):
        raise FooterError(f"{where}: no column metadata (an encrypted column?)")
    ptype = _need(meta, 1, f"{where}: physical type")
    column_type = el[1]  # a leaf's type: checked by _leaves
    if ptype != column_type:
        raise FooterError(f"{where}: physical type {_TYPES.get(ptype, ptype)} does not "
                          f"match its schema column's {_TYPES[column_type]}")
    codec = _int(meta, 4, f"{where}: compression codec")
    if codec not in _CODECS:
        raise FooterError(f"{where}: unknown compression codec {codec}")
    encodings = meta.get(2)
    if not isinstance(encodings, list) or any(
            isinstance(e, bool) or not isinstance(e, int) or e not in _ENCODINGS
            for e in encodings):
        raise FooterError(f"{where}: unknown encoding(s) {encodings!r}")
    names = meta.get(3)
    if not isinstance(names, list) or tuple(
            n.decode("utf-8", "replace") if isinstance(n, bytes) else repr(n)
            for n in names) != path:
        raise FooterError(f"{where}: its path does not name its schema column")
    for fid, name in ((5, "num_values"), (6, "total_uncompressed_size"),
                      (7, "total_compressed_size")):
        n = _int(meta, fid, f"{where}: {name}")
        if n is None or n < 0:
            raise FooterError(f"{where}: {name} is {n}")
    size = meta[7]
    first = _int(meta, 9, f"{where}: data_page_offset")
    if size == 0 and meta[5] == 0:  # an empty chunk (an empty table's row group): no pages
        return
    dictionary = _int(meta, 11, f"{where}: dictionary_page_offset", required=False)
    index = _int(meta, 10, f"{where}: index_page_offset", required=False)
    # 0 for "none" is written by some tools for the dictionary and index page offsets, and
    # by pyarrow for the data page of an empty table's chunk (its dictionary page only)
    dictionary = dictionary or None
    index = index or None
    if first == 0 and meta[5] == 0:
        first = None
    for name, off in (("data_page_offset", first), ("dictionary_page_offset", dictionary),
                      ("index_page_offset", index)):
        if off is not None and not 4 <= off < data_end:
            raise FooterError(f"{where}: {name} {off} lies outside the data "
                                f"(4 to {data_end})")
    start = min((o for o in (first, dictionary) if o is not None), default=4)
    if start + size > data_end:
        raise FooterError(f"{where}: its {size} byte(s) from {start} run into the footer")
    if 12 in meta:
        _check_stats(meta[12], ptype, el.get(2), where)
    if 16 in meta:
        _check_sizes(meta[16], ptype, dlevel, rlevel, where)
    for off_id, len_id, name in ((4, 5, "offset index"), (6, 7, "column index")):
        off = _int(chunk, off_id, f"{where}: {name} offset", required=False)
        n = _int(chunk, len_id, f"{where}: {name} length", required=False)
        if off is not None and (off < 4 or (n is not None and (n < 0 or off + n > data_end))
                                or off >= data_end):
            raise FooterError(f"{where}: its {name} ({off}, {n} bytes) lies outside the "
                                "data")
    bloom = _int(meta, 14, f"{where}: bloom filter offset", required=False)
    if bloom is not None and not 4 <= bloom < data_end:
        raise FooterError(f"{where}: its bloom filter offset {bloom} lies outside the data")


def check_footer_bytes(footer: bytes, data_end: int) -> None:
    """:class:`FooterError` unless ``footer`` (a FileMetaData) is one pyarrow can read
    safely for a file whose data end at ``data_end``."""
    reader = _Reader(footer)
    meta = reader.struct()
    if reader.pos != len(footer):
        raise FooterError(f"the footer's structure ends at byte {reader.pos} of "
                            f"{len(footer)}")
    schema = meta.get(2)
    if not isinstance(schema, list):
        raise FooterError("no schema")
    leaves = _leaves(schema)
    num_rows = _int(meta, 3, "the row count")
    if num_rows is None or num_rows < 0:
        raise FooterError(f"the row count is {num_rows}")
    groups = meta.get(4)
    if not isinstance(groups, list):
        raise FooterError("no row groups list")
    total = 0
    for g, group in enumerate(groups):
        if not isinstance(group, dict):
            raise FooterError(f"row group {g} is not a structure")
        rows = _int(group, 3, f"row group {g}'s row count")
        if rows is None or rows < 0:
            raise FooterError(f"row group {g} has {rows} rows")
        total += rows
        chunks = group.get(1)
        if not isinstance(chunks, list) or len(chunks) != len(leaves):
            n = len(chunks) if isinstance(chunks, list) else "no"
            raise FooterError(f"row group {g} has {n} column chunk(s) for {len(leaves)} "
                                "column(s)")
        for chunk, leaf in zip(chunks, leaves, strict=True):
            where = f"row group {g}, column {'.'.join(leaf[0])}"
            _check_chunk(chunk, leaf, data_end, where)
            values = chunk[3][5]
            if values < rows:  # every row gives each column a value (a null counts) or more
                raise FooterError(f"{where}: {values} value(s) for {rows} rows")
    if total != num_rows:
        raise FooterError(f"the row groups hold {total} rows, the file says {num_rows}")
    kv = meta.get(5)
    if kv is not None and (not isinstance(kv, list) or not all(
            isinstance(e, dict) and isinstance(e.get(1), bytes) for e in kv)):
        raise FooterError("its key-value metadata are not key-value pairs")


# (resolved path, size, mtime ns) of files that passed: a stage reads one file many times
_PASSED: set[tuple[str, int, int]] = set()


def verify_parquet(path: str | Path, table: str = "Parquet") -> None:
    """A :class:`SchemaError` naming ``path`` unless its footer is one pyarrow can read
    without aborting or reading past the file (module docstring); cheap on a file already
    checked (same size and modification time). A file without the Parquet magic at its end
    (a text file, a cut one) is left to pyarrow's reader, whose error names it; the leading
    magic is not needed (pyarrow reads a file without it)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError:
        return  # the reader says what is wrong with a missing or unreadable path
    check_regular(p)  # a named pipe would block pyarrow's open for ever
    if not p.is_file():
        return
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    if key in _PASSED:
        return
    try:
        with open(p, "rb") as fh:
            fh.seek(max(0, st.st_size - 4))
            tail = fh.read(4)
        if st.st_size < 12 or tail != MAGIC:
            return  # not Parquet at all: pyarrow's reader says so
        footer, start, _size = footer_bytes(p)
        check_footer_bytes(footer, start)
    except FooterError as exc:
        what = "the Parquet file" if table == "Parquet" else f"the {table} table"
        raise SchemaError(f"cannot read {what}: its footer is damaged: {exc}", p) from exc
    except OSError as exc:
        raise SchemaError(f"cannot read the file: {exc}", p) from exc
    if len(_PASSED) > 4096:
        _PASSED.clear()
    _PASSED.add(key)
