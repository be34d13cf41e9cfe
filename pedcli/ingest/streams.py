"""One session stream (e.g. its pedestrian samples) from raw batches to a sorted, clean part.

Batches arrive in file order. Each :class:`StreamWriter` repairs what can be repaired and
counts every repair:

- rows with a missing or non-finite time, position or speed are dropped (``nonfinite``);
- rows with a value beyond its plausibility limit (``limits``, see :mod:`pedcli.plausible`)
  are dropped (``implausible``);
- samples earlier than a previous sample of the same entity are put in order (``unsorted``);
- repeated ``(entity, time)`` samples keep the first one read (``duplicates``).

Batches are gathered until they hold ``buffer_rows`` rows (one session's stream of a
normal study is a single buffer: the repairs run once per stream instead of once per
chunk) and then repaired together. Output rows are sorted by ``(time, entity id)`` and
written to an Arrow IPC part file in flushes, so memory holds about one buffer: rows earlier
than the newest buffer's first time are final and written. A sample that arrives after
later ones were written ("late") switches the stream to a final merge that re-reads its
part (memory then grows with that one stream).

A session read as several chunk ranges (one writer per range, see
:func:`pedcli.ingest.session.combine_ranges`) is put together from each writer's
:class:`StreamBounds`: the first and last output keys and every entity's first and latest
time, enough to tell whether the parts can simply be appended.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pedcli.io import arrays
from pedcli.tables import TableSpec


@dataclass
class StreamCounts:
    """Counts of one stream of one session (records)."""

    read: int = 0
    kept: int = 0
    nonfinite: int = 0
    duplicates: int = 0
    unsorted: int = 0
    implausible: int = 0
    # the largest step back in time of one entity from its sample read before (file order;
    # an MCAP session's is its topic's, from pedcli.io.clock, which sees the file's order)
    back_step_s: float = 0.0


    def as_dict(self) -> dict[str, Any]:
        return {"read": self.read, "kept": self.kept,
                "repaired": {"nonfinite_dropped": self.nonfinite,
                             "duplicates_removed": self.duplicates,
                             "unsorted_reordered": self.unsorted,
                             "implausible_dropped": self.implausible},
                "rejected": 0}


@dataclass
class StreamBounds:
    """What joining this stream's part to its neighbours needs (times in the time column).

    ``first_key`` / ``last_key``: ``(time,)`` or ``(time, id)`` of the first and last output
    rows (``None`` without rows); ``entity_first`` / ``entity_max``: per entity (``None`` for
    streams without an id), the time of its first sample in file order and its latest time.
    """

    first_key: tuple[Any, ...] | None = None
    last_key: tuple[Any, ...] | None = None
    entity_first: dict[Any, float] = field(default_factory=dict)
    entity_max: dict[Any, float] = field(default_factory=dict)


BUFFER_ROWS = 65_536  # rows gathered before they are repaired (about 4 MB per stream)


class StreamWriter:
    """Repair, sort and write one stream of one session to ``part_path`` (Arrow IPC).

    ``limits`` maps columns to the largest plausible absolute value (rows beyond: dropped).
    ``buffer_rows``: rows gathered before they are repaired; the output and the counts do not
    depend on it (module docstring). 8 parameters: the stream's definition.
    """

    def __init__(self, spec: TableSpec, session_id: str, time_col: str, id_col: str | None,
                 finite_cols: tuple[str, ...], part_path: Path,
                 limits: dict[str, float] | None = None,
                 buffer_rows: int = BUFFER_ROWS) -> None:
        self.spec = spec
        self.session_id = session_id
        self.time_col = time_col
        self.id_col = id_col
        self.finite_cols = finite_cols
        self.part_path = part_path
        self.limits = limits or {}
        self.counts = StreamCounts()
        self._value_schema = pa.schema([f for f in spec.schema if f.name != "session_id"])
        self._pending: pa.Table | None = None
        self._flushed_max = -math.inf
        self._late: list[pa.Table] = []
        self._last: dict[Any, float] = {}
        self._prev: dict[Any, float] = {}  # the time of each entity's sample read last
        self._first: dict[Any, float] = {}
        self._first_key: tuple[Any, ...] | None = None
        self._last_key: tuple[Any, ...] | None = None
        self._writer: pa.ipc.RecordBatchStreamWriter | None = None
        self._sid = arrays.strings([])
        self._buffer_rows = max(1, int(buffer_rows))
        self._buffered: list[pa.Table] = []
        self._buffered_n = 0

    # --- input -----------------------------------------------------------------------------
    def add(self, table: pa.Table) -> None:
        """Add rows (columns of the table spec except ``session_id``) in file order."""
        if table.num_rows == 0:
            return
        self.counts.read += table.num_rows
        self._buffered.append(table.select(self._value_schema.names))
        self._buffered_n += table.num_rows
        if self._buffered_n >= self._buffer_rows:
            self._take_buffered()

    def _take_buffered(self) -> None:
        """Repair the gathered rows as one table and flush what is final."""
        if not self._buffered:
            return
        table = (self._buffered[0] if len(self._buffered) == 1
                 else pa.concat_tables(self._buffered))
        self._buffered, self._buffered_n = [], 0
        n = table.num_rows
        # the masks in NumPy, one filter: a missing value counts as not finite
        values = {name: _floats(table.column(name)) for name in self.finite_cols}
        keep = np.ones(n, dtype=bool)
        for v in values.values():
            keep &= np.isfinite(v)
        self.counts.nonfinite += n - int(np.count_nonzero(keep))
        implausible = np.zeros(n, dtype=bool)
        for name, limit in self.limits.items():  # limited columns are finite columns
            implausible |= keep & (np.abs(values[name]) > limit)
        self.counts.implausible += int(np.count_nonzero(implausible))
        keep &= ~implausible
        t = values[self.time_col] if self.time_col in values else _floats(
            table.column(self.time_col))
        if not keep.all():
            table = table.filter(arrays.booleans(keep))
            t = t[keep]
            if table.num_rows == 0:
                return
        self._count_unsorted(table, t)
        if t.min() <= self._flushed_max:
            late = t <= self._flushed_max
            self._late.append(table.filter(arrays.booleans(late)))
            table = table.filter(arrays.booleans(~late))
            t = t[~late]
            if table.num_rows == 0:
                return
        pending = table if self._pending is None else pa.concat_tables([self._pending, table])
        self._pending = self._flush(pending, float(t.min()))

    def _count_unsorted(self, table: pa.Table, t: np.ndarray) -> None:
        if self.id_col is None:
            groups: list[tuple[Any, np.ndarray]] = [(None, t)]
        else:
            enc = pc.dictionary_encode(table.column(self.id_col)).combine_chunks()
            codes = arrays.integers(enc.indices)
            names = enc.dictionary.to_pylist()
            if len(names) == 1:
                groups = [(names[0], t)]
            else:
                order = np.argsort(codes, kind="stable")
                sc = codes[order]
                cuts = np.flatnonzero(np.diff(sc)) + 1
                starts = np.concatenate([[0], cuts])
                groups = [(names[sc[s]], seg) for s, seg in
                          zip(starts.tolist(), np.split(t[order], cuts), strict=True)]
        for key, seg in groups:
            if key not in self._first:
                self._first[key] = float(seg[0])
            prev = self._last.get(key, -math.inf)
            run = np.maximum.accumulate(seg)
            before = np.empty_like(seg)
            before[0] = prev
            if len(seg) > 1:
                before[1:] = np.maximum(run[:-1], prev)
            back = seg < before
            if back.any():
                self.counts.unsorted += int(np.count_nonzero(back))
                # the largest step back from the sample read just before (a reversed file
                # steps back by one frame at a time, a clock set back once by much more)
                prev_t = np.concatenate([[self._prev.get(key, -math.inf)], seg[:-1]])
                self.counts.back_step_s = max(self.counts.back_step_s,
                                              float(np.max(prev_t - seg)))
            self._prev[key] = float(seg[-1])
            self._last[key] = max(prev, float(run[-1]))

    # --- output ----------------------------------------------------------------------------
    def _sort_dedupe(self, table: pa.Table) -> pa.Table:
        """Rows sorted by (time, id), stably (a sorted table is kept as it is), and of
        repeated (time, id) rows the first kept; ids compare as Arrow and Python compare
        strings (by code point)."""
        n = table.num_rows
        t = _floats(table.column(self.time_col))
        rank = np.zeros(n, dtype=np.int64)
        if self.id_col is not None:
            enc = pc.dictionary_encode(table.column(self.id_col)).combine_chunks()
            names = enc.dictionary.to_pylist()
            ranks = np.empty(len(names), dtype=np.int64)
            ranks[sorted(range(len(names)), key=names.__getitem__)] = np.arange(len(names))
            rank = ranks[arrays.integers(enc.indices)]
        if n > 1:
            dt = np.diff(t)
            if ((dt < 0) | ((dt == 0) & (np.diff(rank) < 0))).any():
                order = np.lexsort((rank, t))  # stable: equal keys keep file order
                table, t, rank = table.take(arrays.numeric(order)), t[order], rank[order]
        if n < 2:
            return table
        same = (t[1:] == t[:-1]) & (rank[1:] == rank[:-1])
        if same.any():
            keep = np.concatenate([[True], ~same])
            self.counts.duplicates += int(np.count_nonzero(same))
            table = table.filter(arrays.booleans(keep))
        return table

    def _flush(self, pending: pa.Table, watermark: float,
               is_sorted: bool = False) -> pa.Table | None:
        """Write rows with time < ``watermark``; return the rest (sorted). ``is_sorted``:
        ``pending`` is already sorted and de-duplicated (a rest returned before)."""
        if not is_sorted:
            pending = self._sort_dedupe(pending)
        t = arrays.floats(pending.column(self.time_col))
        k = int(np.searchsorted(t, watermark, side="left"))
        if k:
            self._write(pending.slice(0, k))
            self._flushed_max = float(t[k - 1])
        rest = pending.slice(k)
        return rest if rest.num_rows else None

    def _write(self, table: pa.Table) -> None:
        n = table.num_rows
        if len(self._sid) < n:  # the session id column, sliced from one made long enough
            self._sid = pa.DictionaryArray.from_arrays(
                arrays.numeric(np.zeros(max(n, 2 * len(self._sid)), dtype=np.int32)),
                arrays.strings([self.session_id])).cast(pa.string())
        sid = self._sid.slice(0, n)
        columns = [sid] + [_typed(table.column(f.name), f.type) for f in self._value_schema]
        out = pa.Table.from_arrays(columns, schema=self.spec.schema)
        if self._writer is None:
            self.part_path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = pa.ipc.new_stream(str(self.part_path), self.spec.schema)
        self._writer.write_table(out)
        if n:
            if self.counts.kept == 0:
                self._first_key = self._key(table, 0)
            self._last_key = self._key(table, n - 1)
        self.counts.kept += n

    def _key(self, table: pa.Table, i: int) -> tuple[Any, ...]:
        t = table.column(self.time_col)[i].as_py()
        return (t,) if self.id_col is None else (t, table.column(self.id_col)[i].as_py())

    def bounds(self) -> StreamBounds:
        """First/last output keys and per-entity first/latest times (after :meth:`close`)."""
        return StreamBounds(self._first_key, self._last_key, dict(self._first),
                            dict(self._last))

    def close(self) -> StreamCounts:
        """Write the remaining rows (merging late samples if any); return the counts."""
        self._take_buffered()
        if self._pending is not None:
            self._flush(self._pending, math.inf, is_sorted=True)
            self._pending = None
        if self._late:
            self._merge_late()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        return self.counts

    def _merge_late(self) -> None:
        if self._writer is not None:  # late rows imply written rows
            self._writer.close()
            self._writer = None
        with pa.OSFile(str(self.part_path), "rb") as fh, pa.ipc.open_stream(fh) as rd:
            written = rd.read_all()
        values = written.select(self._value_schema.names)
        everything = pa.concat_tables([values, *[t.cast(self._value_schema)
                                                 for t in self._late]])
        self._late = []
        self.counts.kept = 0
        merged = self._sort_dedupe(everything)
        self.part_path.unlink()
        self._write(merged)


def _floats(col: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """A numeric column as float64 values, a missing value as NaN."""
    return arrays.floats(col)


def _typed(col: pa.ChunkedArray, typ: pa.DataType) -> pa.ChunkedArray:
    return col if col.type == typ else col.cast(typ)


def merge_parts(writer: StreamWriter, parts: list[str]) -> StreamCounts:
    """Put the sorted parts of one stream (in file order) into ``writer``'s part as one sorted,
    de-duplicated table; return the counts of that single merge (``kept``, ``duplicates``).

    Used when chunk-range parts overlap in time: the result is the one a single writer would
    have made (the first of a duplicated ``(id, time)`` in file order is kept). Memory holds
    the whole stream.
    """
    tables = []
    for part in parts:
        with pa.OSFile(part, "rb") as fh, pa.ipc.open_stream(fh) as rd:
            tables.append(rd.read_all().select(writer._value_schema.names))
    merged = writer._sort_dedupe(pa.concat_tables(tables))
    writer._write(merged)
    writer.close()
    return writer.counts


def read_part(path: Path) -> pa.Table:
    """An IPC part file as a table (tests and small parts)."""
    with pa.OSFile(str(path), "rb") as fh, pa.ipc.open_stream(fh) as rd:
        return rd.read_all()
