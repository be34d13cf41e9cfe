"""Streaming MCAP reading with the ``mcap`` package: per-channel batches of raw payloads.

Indexed files are read chunk by chunk through their summary's chunk index; each chunk's
messages are sliced at once through its message index (:mod:`pedcli.io.mcap_chunks`), or
record by record when that index does not describe the chunk exactly; every channel's
messages of a chunk become one batch (at most ``batch_messages``). Files without a
summary or index, and non-seekable streams, are read sequentially record by record. An indexed
file can also be read as contiguous *chunk ranges* (:func:`plan_chunk_ranges`, then one reader
per range with ``chunk_range=``), e.g. by parallel processes. Memory
holds at most one chunk and one batch per channel. A truncated or partly corrupt file yields
every message of its intact chunks; :attr:`McapBatchReader.stats` says what was lost.
Decoding the JSON payloads is the caller's job (see :mod:`pedcli.ingest.decode`), done per
batch so that no Python object is made per field.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import struct
import zlib
from collections.abc import Generator, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import pyarrow as pa
from mcap.data_stream import ReadDataStream
from mcap.exceptions import InvalidMagic
from mcap.exceptions import McapError as _LibMcapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk, read_magic
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

from pedcli.errors import McapError
from pedcli.io import arrays
from pedcli.io.clock import ClockWatch
from pedcli.io.files import check_regular
from pedcli.io.mcap_chunks import chunk_data, index_chunk

DEFAULT_BATCH_MESSAGES = 8_192
# The footer record: opcode, record length, summary start, summary offset start, summary CRC.
_FOOTER_RECORD_BYTES = 1 + 8 + 8 + 8 + 4

# What damaged bytes raise: the mcap package's own errors (its CRC error is a ValueError),
# the codecs' (wrapped by chunk_data; text fields: UnicodeDecodeError), end-of-data errors,
# and MemoryError: a damaged record length makes the mcap package read that many bytes.
_DAMAGE: tuple[type[BaseException], ...] = (
    _LibMcapError, CRCValidationError, EOFError, struct.error, UnicodeDecodeError, zlib.error,
    MemoryError)
# Reading at an offset a damaged index gives: the OS refuses, or the offset does not fit.
_DAMAGE_OR_OS: tuple[type[BaseException], ...] = (*_DAMAGE, OSError, OverflowError)


@dataclass
class ChannelBatch:
    """Consecutive messages (file order) of one channel: raw JSON payloads and log times.

    ``data`` holds the payloads joined by ``b"\\n"``; ``bounds`` (int64, shape (n, 2)) the
    ``[start, end)`` of each in ``data``.
    """

    topic: str
    message_encoding: str
    schema_name: str
    log_time_ns: np.ndarray  # int64, shape (n,)
    data: bytes
    bounds: np.ndarray
    first_number: int  # 1-based number of the batch's first message within its topic

    def __len__(self) -> int:
        return len(self.bounds)

    @property
    def payloads(self) -> list[bytes]:
        """Each message's payload (a copy)."""
        return [self.data[a:b] for a, b in self.bounds.tolist()]


def join_batches(batches: list[ChannelBatch]) -> ChannelBatch:
    """Batches of one topic, consecutive in its numbering (file order), as one batch (the
    first one's channel, encoding and schema name)."""
    if len(batches) == 1:
        return batches[0]
    first = batches[0]
    lens = np.array([len(b.data) + 1 for b in batches], dtype=np.int64)
    shift = np.repeat(np.cumsum(lens) - lens, [len(b) for b in batches])
    return ChannelBatch(first.topic, first.message_encoding, first.schema_name,
                        np.concatenate([b.log_time_ns for b in batches]),
                        b"\n".join(b.data for b in batches),
                        np.concatenate([b.bounds for b in batches]) + shift[:, None],
                        first.first_number)


def _joined(payloads: list[bytes] | list[memoryview]) -> tuple[bytes, np.ndarray]:
    """Payloads joined by newlines and each one's [start, end) in the result."""
    lens = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
    starts = np.cumsum(lens + 1) - (lens + 1)
    return b"\n".join(payloads), np.stack([starts, starts + lens], axis=1)


def _gather(data: bytes, starts: np.ndarray, ends: np.ndarray, order: np.ndarray
            ) -> tuple[bytes, np.ndarray]:
    """The payloads ``data[starts[k]:ends[k]]`` (in file order, apart from each other) taken
    in ``order``, each followed by a newline, and where each one starts (int64, shape
    (n + 1,), the last: the total length).

    The newlines are written over a copy of ``data`` (at ``ends``: the next record's first
    byte), which is then viewed as an Arrow binary array of alternating values, payload +
    newline and the bytes up to the next payload; Arrow's ``take`` of the payload values
    copies them out in one pass (int32 offsets: a chunk is at most 1 GiB).
    """
    n, size = len(starts), len(data)
    text = np.empty(size + 1, np.uint8)
    text[:size] = np.frombuffer(data, np.uint8)
    text[ends] = 0x0A
    offsets = np.empty(2 * n + 2, np.int32)
    offsets[0], offsets[-1] = 0, size + 1
    offsets[1:-1:2] = starts
    offsets[2:-1:2] = ends + 1
    values = pa.BinaryArray.from_buffers(pa.binary(), 2 * n + 1,
                                         [None, pa.py_buffer(offsets), pa.py_buffer(text)])
    taken = values.take(arrays.numeric(2 * order + 1))
    out = np.frombuffer(taken.buffers()[1], np.int32, n + 1, taken.offset * 4).astype(np.int64)
    body = taken.buffers()[2]
    return body[int(out[0]):int(out[-1])].to_pybytes(), out - out[0]


@dataclass
class ReadStats:
    """How a file was read and what could not be."""

    mode: str = ""  # "indexed" (through the summary) or "sequential"
    messages: int = 0  # messages recovered
    expected: int | None = None  # messages the summary's statistics announce
    skipped_chunks: int = 0
    orphan_messages: int = 0  # messages of a channel never defined
    problems: list[str] = field(default_factory=list)
    clock: ClockWatch = field(default_factory=ClockWatch)  # topics' times in file order
    # per topic, the schemas of the channels whose messages were read: signature -> "name
    # (channel id)" (:func:`schema_signature`), to tell one topic carried with two schemas
    schemas: dict[str, dict[tuple[str, str, str], str]] = field(default_factory=dict)

    @property
    def damaged(self) -> bool:
        return bool(self.problems)

    def schema_clash(self, topic: str) -> str | None:
        """``"A (channel 1), B (channel 4)"`` when the messages read on ``topic`` came on
        channels with different schemas (two recorders, or a message type renamed or
        changed between them); else None."""
        seen = self.schemas.get(topic, {})
        return ", ".join(seen.values()) if len(seen) > 1 else None


def schema_signature(schema: Schema | None) -> tuple[str, str, str]:
    """What makes two channels' schemas the same: name, encoding and text (a JSON Schema
    compared as parsed JSON, so that spacing or key order does not make it another one);
    ``("", "", "")`` for a channel without a schema (schemaless JSON)."""
    if schema is None:
        return ("", "", "")
    text = bytes(schema.data).decode("utf-8", "replace")
    if schema.encoding == "jsonschema":
        with contextlib.suppress(ValueError):  # not JSON: compared as it is
            text = json.dumps(json.loads(text), sort_keys=True, separators=(",", ":"))
    return (schema.name, schema.encoding, text)


class McapBatchReader:
    """Read an MCAP file or stream as :class:`ChannelBatch` es, in file order.

    ``source`` is a path or a binary stream (seekable or not); ``name`` is the file name used
    in messages. Iterate :meth:`batches` once; :attr:`stats` is complete afterwards.
    """

    def __init__(self, source: str | Path | IO[bytes], name: str | Path | None = None,
                 batch_messages: int = DEFAULT_BATCH_MESSAGES,
                 eager_topics: tuple[str, ...] = (),
                 chunk_range: tuple[int, int] | None = None) -> None:
        self._source = source
        # positions [start, stop) in the chunk index sorted by chunk offset; only those chunks
        # are read, and the end-of-file check of announced messages is left to the caller
        self.chunk_range = chunk_range
        self.name = str(name if name is not None else source)
        self.batch_messages = max(1, int(batch_messages))
        self.stats = ReadStats()
        self._channels: dict[int, Channel] = {}
        self._schemas: dict[int, Schema] = {}
        self._bufs: dict[int, tuple[list[int], list[bytes]]] = {}
        self._counts: dict[str, int] = {}
        self._eager_topics = frozenset(eager_topics)  # yielded one message at a time
        self._eager: set[int] = set()
        self._sigs: dict[int, tuple[str, str, str]] = {}  # channel id -> schema_signature

    # --- public ----------------------------------------------------------------------------
    def batches(self) -> Iterator[ChannelBatch]:
        """Every message as per-channel batches (up to ``batch_messages`` each), file order."""
        if isinstance(self._source, (str, Path)):
            path = Path(self._source)
            if not path.exists():
                raise McapError("no such file; expected an MCAP file", path)
            if path.is_dir():
                raise McapError("is a folder; expected an MCAP file", path)
            check_regular(path, self.name)
            with open(path, "rb") as fh:
                yield from self._read(fh, size=os.fstat(fh.fileno()).st_size)
        else:
            size = None
            stream = self._source
            if isinstance(stream, io.RawIOBase):  # short reads: buffer them
                stream = io.BufferedReader(stream)
            if _seekable(stream):
                pos = stream.tell()
                size = stream.seek(0, io.SEEK_END) - pos
                stream.seek(pos)
            yield from self._read(stream, size=size)

    # --- reading ---------------------------------------------------------------------------
    def _read(self, stream: IO[bytes], size: int | None) -> Iterator[ChannelBatch]:
        if size == 0:
            raise McapError("empty file; expected an MCAP file", self.name)
        seekable = _seekable(stream)
        start = stream.tell() if seekable else 0
        try:
            read_magic(ReadDataStream(stream))
        except InvalidMagic as exc:
            raise McapError("not an MCAP file (it does not start with the MCAP magic bytes)",
                            self.name) from exc
        except _DAMAGE as exc:
            raise McapError("not an MCAP file (shorter than the MCAP magic)", self.name) from exc
        summary: Summary | None = None
        if seekable:
            try:
                stream.seek(start)
                summary = SeekingReader(stream).get_summary()
            except _DAMAGE_OR_OS:
                summary = None  # no valid footer: truncated, or damaged at the end
        limit = size if size is not None else 4 * 2**30
        if self.chunk_range is not None and (summary is None or not summary.chunk_indexes):
            raise McapError("cannot read a chunk range: the file has no chunk index", self.name)
        if summary is not None and summary.chunk_indexes:
            self.stats.mode = "indexed"
            if summary.statistics is not None:
                self.stats.expected = int(summary.statistics.message_count)
            self._schemas.update(summary.schemas)
            for ch in summary.channels.values():
                self._add_channel(ch)
            assert size is not None  # a seekable stream's size is known
            end = indexed_end(stream, start, size, limit)
            yield from self._read_indexed(stream, summary, start, limit)
            self._note_trailing(end, size - end if end is not None else 0)
            if end is None:  # the summary was read, but not through to the end magic
                self._note_end_magic(stream, start, size)
        else:
            self.stats.mode = "sequential"
            if seekable:
                stream.seek(start + 8)  # after the magic, like a non-seekable stream
            if (yield from self._read_sequential(stream, limit)):
                end = stream.tell() - start if seekable else None
                self._note_trailing(end, _bytes_left(stream, start, size, seekable))
        yield from self._flush_all()
        if self.chunk_range is not None:
            return
        if self.stats.expected is not None and self.stats.messages < self.stats.expected:
            lost = self.stats.expected - self.stats.messages
            if not self.stats.problems:
                self.stats.problems.append(f"{lost} announced message(s) missing")

    def _read_indexed(self, stream: IO[bytes], summary: Summary, start: int,
                      limit: int) -> Iterator[ChannelBatch]:
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        if self.chunk_range is not None:
            chunks = chunks[self.chunk_range[0]:self.chunk_range[1]]
        for ci in chunks:
            try:
                data, index_block = self._chunk_bytes(stream, ci, start, limit)
                indexed = index_chunk(data, index_block, ci.chunk_start_offset + ci.chunk_length,
                                      ci.message_index_offsets)
                records = None if self._fits(indexed) else breakup(data)
            except _DAMAGE_OR_OS as exc:  # OSError: a damaged index can point anywhere
                self.stats.skipped_chunks += 1
                self.stats.problems.append(
                    f"chunk at byte {ci.chunk_start_offset} unreadable ({_why(exc)})")
                continue
            if records is None:
                assert indexed is not None
                yield from self._take_indexed(indexed)
            else:
                yield from self._take(records)
                yield from self._flush_all()

    def _chunk_bytes(self, stream: IO[bytes], ci: Any, start: int, limit: int
                     ) -> tuple[bytes, bytes]:
        """A chunk's decompressed records and the message index bytes after it."""
        if not 0 <= ci.chunk_start_offset < limit:
            raise _LibMcapError("indexed chunk offset outside the file")
        stream.seek(start + ci.chunk_start_offset)
        head = stream.read(9)
        if len(head) < 9 or head[0] != Opcode.CHUNK:
            raise _LibMcapError("no chunk record at the indexed offset")
        (length,) = struct.unpack("<Q", head[1:])
        if length > limit:
            raise _LibMcapError("chunk length beyond the end of the file")
        data = chunk_data(Chunk.read(ReadDataStream(stream)))
        index_block = b""
        if ci.message_index_length and 0 < ci.message_index_length <= limit:
            stream.seek(start + ci.chunk_start_offset + ci.chunk_length)
            index_block = stream.read(ci.message_index_length)
        return data, index_block

    def _fits(self, indexed: Any) -> bool:
        """Whether an indexed chunk can be taken as it is: each of its channels known before
        it, and its channel records the same as the known ones (else: record by record)."""
        if indexed is None:
            return False
        if any(isinstance(r, Channel) and self._channels.get(r.id) != r
               for _, r in indexed.records):
            return False
        return all(c in self._channels for c in indexed.channels)

    def _take_indexed(self, ic: Any) -> Iterator[ChannelBatch]:
        """Every channel's messages of an indexed chunk as batches, by first message.

        The payloads of all channels are gathered at once, grouped by channel and each
        followed by a newline (one Arrow ``take``, :func:`_gather`); a batch is a slice.
        """
        for _, rec in ic.records:
            if isinstance(rec, Schema):
                self._schemas[rec.id] = rec
        n = len(ic.channel_ids)
        self.stats.messages += n
        if n == 0:
            return
        self.stats.clock.add(ic.channel_ids, self._topics(), ic.log_time_ns)  # file order
        order = np.argsort(ic.channel_ids, kind="stable")  # by channel, file order within
        gathered, out = _gather(ic.data, ic.starts, ic.ends, order)
        starts = ic.starts[order]
        lens = out[1:] - out[:-1] - 1
        cids = ic.channel_ids[order]
        cuts = np.flatnonzero(np.diff(cids)) + 1
        pieces: list[tuple[int, int, int, int]] = []  # first offset, channel, rows [lo, hi)
        for lo, hi in zip([0, *cuts.tolist()], [*cuts.tolist(), n], strict=True):
            cid = int(cids[lo])
            step = 1 if cid in self._eager else self.batch_messages
            pieces += [(int(starts[k]), cid, k, min(k + step, hi)) for k in range(lo, hi, step)]
        for _, cid, lo, hi in sorted(pieces):
            base = int(out[lo])
            bounds = np.stack([out[lo:hi] - base, out[lo:hi] - base + lens[lo:hi]], axis=1)
            yield self._make_batch(cid, ic.log_time_ns[order[lo:hi]],
                                   gathered[base:int(out[hi]) - 1], bounds)

    def _read_sequential(self, stream: IO[bytes], limit: int
                         ) -> Generator[ChannelBatch, None, bool]:
        """Every record up to the footer; returns whether the end magic was reached."""
        reader = StreamReader(stream, skip_magic=True, emit_chunks=True,
                              record_size_limit=limit)
        records = reader.records
        record: Any = None
        while True:
            try:
                record = next(records)
            except StopIteration:
                return True
            except InvalidMagic as exc:
                if isinstance(record, Footer):  # every record read; the last 8 bytes wrong
                    self.stats.problems.append(_end_magic_problem(None))
                    return True
                self.stats.problems.append(
                    f"file ends in a truncated or corrupt record after {self.stats.messages} "
                    f"message(s) ({_why(exc)})")
                return False
            except _DAMAGE as exc:
                self.stats.problems.append(
                    f"file ends in a truncated or corrupt record after {self.stats.messages} "
                    f"message(s) ({_why(exc)})")
                return False
            if isinstance(record, Chunk):
                try:
                    inner = breakup(chunk_data(record))
                except _DAMAGE as exc:
                    self.stats.skipped_chunks += 1
                    self.stats.problems.append(f"a chunk is unreadable ({_why(exc)})")
                    continue
                yield from self._take(inner)
            else:
                yield from self._take([record])

    def _note_end_magic(self, stream: IO[bytes], start: int, size: int) -> None:
        """Record a file whose last 8 bytes are not the MCAP magic (mcap's stream reader
        refuses it after its last record; its seeking reader does not look)."""
        if size < 16 or self.chunk_range is not None:
            return
        stream.seek(start + size - 8)
        tail = stream.read(8)
        if tail != MCAP0_MAGIC:
            self.stats.problems.append(_end_magic_problem(tail))

    def _note_trailing(self, end: int | None, left: int) -> None:
        """Record ``left`` bytes after the MCAP's end magic (at byte ``end``) as not read."""
        if left > 0 and self.chunk_range is None:
            at = f" at byte {end}" if end is not None else ""
            self.stats.problems.append(
                f"{left} byte(s) after the MCAP end magic{at} not read (another file appended?)")

    def _take(self, records: list[Any]) -> Iterator[ChannelBatch]:
        bufs = self._bufs
        limit = self.batch_messages
        n = 0
        order: tuple[list[int], list[int]] = ([], [])  # channels and times in file order
        for rec in records:
            if type(rec) is Message:
                buf = bufs.get(rec.channel_id)
                if buf is None:
                    if rec.channel_id not in self._channels:
                        self.stats.orphan_messages += 1
                        continue
                    buf = bufs[rec.channel_id] = ([], [])
                buf[0].append(rec.log_time)
                order[0].append(rec.channel_id)
                order[1].append(rec.log_time)
                buf[1].append(rec.data)
                n += 1
                if len(buf[1]) >= limit or rec.channel_id in self._eager:
                    yield self._batch(rec.channel_id)
            elif isinstance(rec, Channel):
                self._add_channel(rec)
            elif isinstance(rec, Schema):
                self._schemas[rec.id] = rec
        self.stats.messages += n
        if order[0]:
            self.stats.clock.add(np.asarray(order[0], np.int64), self._topics(),
                                 np.asarray(order[1], np.uint64).astype(np.int64))

    def _topics(self) -> dict[int, str]:
        return {cid: ch.topic for cid, ch in self._channels.items()}

    def _add_channel(self, channel: Channel) -> None:
        self._channels[channel.id] = channel
        self._sigs.pop(channel.id, None)
        if channel.topic in self._eager_topics:
            self._eager.add(channel.id)

    def _batch(self, channel_id: int) -> ChannelBatch:
        times, payloads = self._bufs.pop(channel_id)
        data, bounds = _joined(payloads)
        # MCAP log times are uint64: read as such, viewed as pedcli's int64 ns (checked below)
        log_times = np.asarray(times, dtype=np.uint64).astype(np.int64)
        return self._make_batch(channel_id, log_times, data, bounds)

    def _make_batch(self, channel_id: int, times: np.ndarray, data: bytes,
                    bounds: np.ndarray) -> ChannelBatch:
        channel = self._channels[channel_id]
        schema = self._schemas.get(channel.schema_id)
        first = self._counts.get(channel.topic, 0)
        self._counts[channel.topic] = first + len(bounds)
        sig = self._sigs.get(channel_id)
        if sig is None:
            sig = self._sigs[channel_id] = schema_signature(schema)
        seen = self.stats.schemas.setdefault(channel.topic, {})
        if sig not in seen:
            seen[sig] = f"{sig[0] or 'no schema'} (channel {channel_id})"
        if len(times) and int(times.min()) < 0:  # uint64 log times >= 2^63 wrapped to int64
            k = int(np.argmax(times < 0))
            raise McapError(f"topic {channel.topic}, message {first + k + 1}: log_time "
                            f"{int(times[k]) % 2**64} ns is beyond 2^63-1 ns (after the year "
                            "2262); expected nanoseconds since the Unix epoch", self.name)
        return ChannelBatch(channel.topic, channel.message_encoding,
                            schema.name if schema is not None else "", times, data, bounds,
                            first + 1)

    def _flush_all(self) -> Iterator[ChannelBatch]:
        for cid in sorted(self._bufs):
            if self._bufs[cid][1]:
                yield self._batch(cid)


@dataclass(frozen=True)
class ChunkPlan:
    """How to read one indexed MCAP file as contiguous chunk ranges.

    ``ranges`` are ``[start, stop)`` positions in the chunk index sorted by chunk offset,
    covering every chunk in order; ``first_log_time_ns`` and ``first_payload`` are those of
    the file's first message on the planned topic (e.g. ``/scene``); ``chunks`` is their
    number and ``expected`` the message count the summary announces.
    """

    ranges: list[tuple[int, int]]
    first_log_time_ns: int
    first_payload: bytes
    chunks: int
    expected: int | None


def plan_chunk_ranges(path: str | Path, parts: int, topic: str) -> ChunkPlan | None:
    """Split an indexed MCAP file into up to ``parts`` contiguous chunk ranges.

    Every cut lies between chunks whose message log times do not overlap (all messages before
    the cut strictly earlier than all after it), so time-ordered streams need no merging
    across ranges; cuts are taken near the quantiles of the uncompressed bytes, or all of them
    when there are fewer than ``parts``. Returns ``None``
    when the file cannot be split cleanly: no summary or chunk index, a single chunk, bytes
    after its end, no cut with separated times, or a damaged chunk before the first ``topic``
    message (that file is then read as one, with the usual repairs and warnings).
    """
    if parts < 2:
        return None
    try:
        with open(path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            read_magic(ReadDataStream(fh))
            fh.seek(0)
            summary = SeekingReader(fh).get_summary()
            if summary is None or len(summary.chunk_indexes) < 2:
                return None
            if indexed_end(fh, 0, size, size) != size:  # read whole, so trailing data is told
                return None
            chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            channel_ids = {c.id for c in summary.channels.values() if c.topic == topic}
            first = _first_message(fh, chunks, channel_ids, size)
    except _DAMAGE_OR_OS:
        return None
    if first is None:
        return None
    n = len(chunks)
    # a cut before chunk i is clean when max(end times of chunks < i) < min(start times >= i)
    ends = np.maximum.accumulate(np.array([c.message_end_time for c in chunks], dtype=np.uint64))
    starts = np.minimum.accumulate(
        np.array([c.message_start_time for c in chunks], dtype=np.uint64)[::-1])[::-1]
    clean = np.flatnonzero(ends[:-1] < starts[1:]) + 1  # candidate cut positions
    if len(clean) == 0:
        return None
    if len(clean) < parts:
        cuts = sorted(int(c) for c in clean)  # every clean cut: the finest split there is
    else:
        weight = np.cumsum([max(int(c.uncompressed_size), 1) for c in chunks])
        found: set[int] = set()
        for k in range(1, parts):
            pos = np.searchsorted(weight, weight[-1] * k / parts)  # chunk of the k-th quantile
            found.add(int(clean[np.argmin(np.abs(clean - (pos + 1)))]))
        cuts = sorted(c for c in found if 0 < c < n)
    if not cuts:
        return None
    bounds = [0, *cuts, n]
    expected = (int(summary.statistics.message_count) if summary.statistics is not None
                else None)
    return ChunkPlan([(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)],
                     first[0], first[1], n, expected)


def _first_message(fh: IO[bytes], chunks: list[Any], channel_ids: set[int],
                   size: int) -> tuple[int, bytes] | None:
    """The first message (file order) on ``channel_ids``; raises on a damaged chunk."""
    if not channel_ids:
        return None
    for ci in chunks:
        if not 0 <= ci.chunk_start_offset < size:
            raise _LibMcapError("indexed chunk offset outside the file")
        fh.seek(ci.chunk_start_offset)
        head = fh.read(9)
        if len(head) < 9 or head[0] != Opcode.CHUNK:
            raise _LibMcapError("no chunk record at the indexed offset")
        chunk = Chunk.read(ReadDataStream(fh))
        for rec in breakup(chunk_data(chunk)):
            if type(rec) is Message and rec.channel_id in channel_ids:
                return int(rec.log_time), bytes(rec.data)
    return None


def indexed_end(stream: IO[bytes], start: int, size: int, limit: int) -> int | None:
    """Where (bytes from ``start``) the MCAP whose footer ends the file ends, read from the
    footer's summary start through the summary records to a footer and the end magic.

    It is ``size`` for a well-formed file; a file with a second copy appended ends earlier
    (the last footer's offsets point into the first copy). ``None`` when it cannot be read.
    """
    try:
        stream.seek(start + size - 8 - _FOOTER_RECORD_BYTES)
        footer = stream.read(_FOOTER_RECORD_BYTES)
        if len(footer) != _FOOTER_RECORD_BYTES or footer[0] != Opcode.FOOTER:
            return None
        stream.seek(start + int.from_bytes(footer[9:17], "little"))
        for _ in StreamReader(stream, skip_magic=True, record_size_limit=limit).records:
            pass
        return stream.tell() - start
    except _DAMAGE_OR_OS:
        return None


def _bytes_left(stream: IO[bytes], start: int, size: int | None, seekable: bool) -> int:
    """Bytes of ``stream`` after its current position (read to the end if not seekable)."""
    if seekable and size is not None:
        return start + size - stream.tell()
    left = 0
    while block := stream.read(1 << 20):
        left += len(block)
    return left


def breakup(data: bytes) -> list[Any]:
    """A decompressed chunk's records, one by one (mcap's parser, as breakup_chunk does)."""
    return breakup_chunk(Chunk(compression="", data=data, message_start_time=0,
                               message_end_time=0, uncompressed_crc=0,
                               uncompressed_size=len(data)))


def _end_magic_problem(tail: bytes | None) -> str:
    what = (f"its last 8 bytes ({tail.hex(' ')})" if tail is not None
            else "the 8 bytes after its footer")
    return (f"{what} are not the MCAP end magic: every record before them was read, but "
            "the file may be damaged")


def _seekable(stream: IO[bytes]) -> bool:
    try:
        return bool(stream.seekable())
    except (AttributeError, OSError, ValueError):
        return False


def _why(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text if len(text) < 120 else text[:117] + "..."
