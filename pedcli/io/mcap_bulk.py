"""Write a whole MCAP file from arrays of messages at once (the bytes of mcap's own Writer).

mcap's :class:`mcap.writer.Writer` adds one message at a time (a record object and a few
``struct.pack`` calls each, about 8 us a message): for the simulator's 45,000 messages a
session that is most of the time spent writing. :func:`write_mcap` writes the same file
from arrays: the fixed 31-byte headers of the Message records and the Message Index entries
are packed by numpy, everything else (header, schemas, channels, chunks, chunk indexes,
statistics, summary offsets, footer) is written by mcap's own record classes, in the order
and with the chunking rule of mcap's Writer with its default options (chunks closed when
their uncompressed records exceed ``chunk_size``; message indexes after each chunk; the
summary repeats schemas and channels, then statistics, chunk indexes and the summary
offsets). ``tests/io/test_mcap_bulk.py`` checks the bytes against mcap's Writer.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np
import numpy.typing as npt
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

_MSG_HEADER = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"),
                        ("log", "<u8"), ("pub", "<u8")])  # 31 bytes, packed
_INDEX_ENTRY = np.dtype([("time", "<u8"), ("offset", "<u8")])
_MSG_FIELDS = 2 + 4 + 8 + 8  # a Message record's length without its data


@dataclass(frozen=True)
class Options:
    """mcap Writer options: the Header's library, chunk size (bytes of uncompressed
    records), chunk compression ("zstd", "lz4" or "": none), and whether to write message
    indexes and the summary (``False``: mcap's Writer with ``index_types=NONE`` and no
    repeated records, statistics or summary offsets)."""

    library: str
    chunk_size: int = 1 << 20
    compression: str = "zstd"
    summary: bool = True


@dataclass(frozen=True)
class Topic:
    """One channel: topic, schema name, schema encoding and text, message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str


def _message_records(channel: npt.NDArray[np.int64], seq: npt.NDArray[np.int64],
                     log_time: npt.NDArray[np.int64], payloads: Sequence[bytes],
                     lengths: npt.NDArray[np.int64]) -> list[bytes]:
    """Message records in order, as a list [header 0, data 0, header 1, data 1, ...]."""
    n = len(payloads)
    head = np.zeros(n, dtype=_MSG_HEADER)
    head["op"] = int(Opcode.MESSAGE)
    head["len"] = lengths + _MSG_FIELDS
    head["channel"] = channel
    head["seq"] = seq
    head["log"] = log_time
    head["pub"] = log_time
    raw = head.tobytes()
    size = _MSG_HEADER.itemsize
    out = [b""] * (2 * n)
    out[0::2] = [raw[i:i + size] for i in range(0, n * size, size)]
    out[1::2] = payloads
    return out


def _chunk_bounds(record_sizes: npt.NDArray[np.int64], first: int, chunk_size: int
                  ) -> list[tuple[int, int]]:
    """(start, stop) message ranges of the chunks: a chunk is closed after the message that
    takes its size above ``chunk_size`` (``first``: bytes already in the first chunk)."""
    bounds = []
    start, n = 0, len(record_sizes)
    base = first
    csum = np.cumsum(record_sizes)
    while start < n:
        done = csum[start:] - (csum[start - 1] if start else 0) + base
        over = np.flatnonzero(done > chunk_size)
        stop = start + int(over[0]) + 1 if len(over) else n
        bounds.append((start, stop))
        start, base = stop, 0
    return bounds


def _index_record(channel: int, times: npt.NDArray[np.int64],
                  offsets: npt.NDArray[np.int64]) -> bytes:
    """A Message Index record of one channel in one chunk."""
    entries = np.empty(len(times), dtype=_INDEX_ENTRY)
    entries["time"] = times
    entries["offset"] = offsets
    body = entries.tobytes()
    return (struct.pack("<BQHI", int(Opcode.MESSAGE_INDEX), 2 + 4 + len(body), channel,
                        len(body)) + body)


class _Out:
    """The output stream and its position."""

    def __init__(self, fh: IO[bytes]) -> None:
        self.fh, self.pos = fh, 0

    def write(self, data: bytes) -> None:
        self.fh.write(data)
        self.pos += len(data)


def _compress(data: bytes, compression: str) -> bytes:
    """Chunk data compressed as mcap's Writer does ("zstd", "lz4" or "": none)."""
    if compression == "zstd":
        return bytes(zstandard.compress(data))
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.compress(data))
    return data


def _chunk(out: _Out, prefix: bytes, records: list[bytes], channel: npt.NDArray[np.int64],
           log_time: npt.NDArray[np.int64], sizes: npt.NDArray[np.int64],
           index: bool, compression: str) -> ChunkIndex:
    """Write one chunk (``prefix``: schema and channel records, first chunk only) and its
    message indexes; returns its chunk index. 8 parameters: the chunk's arrays and options."""
    data = prefix + b"".join(records)
    compressed = _compress(data, compression)
    chunk = Chunk(compression=compression, data=compressed, message_start_time=int(log_time.min()),
                  message_end_time=int(log_time.max()), uncompressed_crc=zlib.crc32(data),
                  uncompressed_size=len(data))
    rb = RecordBuilder()
    chunk.write(rb)
    start = out.pos
    out.write(rb.end())
    cidx = ChunkIndex(message_start_time=chunk.message_start_time,
                      message_end_time=chunk.message_end_time, chunk_start_offset=start,
                      chunk_length=out.pos - start, message_index_offsets={},
                      message_index_length=0, compression=compression,
                      compressed_size=len(compressed), uncompressed_size=len(data))
    if index:
        offsets = len(prefix) + np.concatenate(([0], np.cumsum(sizes)[:-1]))
        index_start = out.pos
        _, first = np.unique(channel, return_index=True)
        for c in channel[np.sort(first)]:  # in order of first message in the chunk
            sel = channel == c
            cidx.message_index_offsets[int(c)] = out.pos
            out.write(_index_record(int(c), log_time[sel], offsets[sel]))
        cidx.message_index_length = out.pos - index_start
    return cidx


def _summary(out: _Out, schemas: list[Schema], channels: list[Channel], stats: Statistics,
             chunk_indexes: list[ChunkIndex]) -> None:
    """The summary section, the summary offsets and the footer (mcap Writer's order)."""
    start = out.pos
    rb = RecordBuilder()
    offsets: list[SummaryOffset] = []
    groups: list[tuple[Opcode, Sequence[Schema | Channel | Statistics | ChunkIndex]]] = [
        (Opcode.SCHEMA, schemas), (Opcode.CHANNEL, channels), (Opcode.STATISTICS, [stats]),
        (Opcode.CHUNK_INDEX, chunk_indexes), (Opcode.ATTACHMENT_INDEX, []),
        (Opcode.METADATA_INDEX, [])]
    for opcode, records in groups:
        group_start = rb.count
        for r in records:
            r.write(rb)
        offsets.append(SummaryOffset(group_opcode=opcode, group_start=start + group_start,
                                     group_length=rb.count - group_start))
    offset_start = start + rb.count
    for o in offsets:
        o.write(rb)
    summary = rb.end()
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, start, offset_start),
                     zlib.crc32(summary))
    out.write(summary)
    Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc).write(rb)
    out.write(rb.end() + MCAP0_MAGIC)


def _bare_footer(out: _Out) -> None:
    """The footer of a file without summary (mcap Writer without indexes or summary)."""
    rb = RecordBuilder()
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, 0, 0), zlib.crc32(b""))
    Footer(summary_start=0, summary_offset_start=0, summary_crc=crc).write(rb)
    out.write(rb.end() + MCAP0_MAGIC)


def write_mcap(fh: IO[bytes], topics: Sequence[Topic], channel: npt.NDArray[np.int64],
               log_time: npt.NDArray[np.int64], payloads: Sequence[bytes],
               options: Options) -> None:
    """Write an MCAP file to ``fh``, byte for byte as mcap's Writer would with ``options``.

    ``topics[i]`` is channel ``i + 1`` with schema ``i + 1``; messages (arrays (n,), in
    log-time order) on ``channel`` at ``log_time`` (ns, also the publish time) with
    ``payloads``; each channel's sequence numbers count from 0.
    """
    summary, compression = options.summary, options.compression
    out = _Out(fh)
    rb = RecordBuilder()
    Header(profile="", library=options.library).write(rb)
    out.write(MCAP0_MAGIC + rb.end())
    schemas = [Schema(id=i + 1, name=t.schema_name, encoding=t.schema_encoding,
                      data=t.schema_data) for i, t in enumerate(topics)]
    channels = [Channel(id=i + 1, topic=t.topic, message_encoding=t.message_encoding,
                        schema_id=i + 1, metadata={}) for i, t in enumerate(topics)]
    for schema, chan in zip(schemas, channels, strict=True):  # registered in pairs
        schema.write(rb)
        chan.write(rb)
    prefix = rb.end()
    channel = np.asarray(channel, dtype=np.int64)
    log_time = np.asarray(log_time, dtype=np.int64)
    seq = np.zeros(len(channel), dtype=np.int64)
    for c in np.unique(channel):
        sel = channel == c
        seq[sel] = np.arange(int(sel.sum()))
    lengths = np.array(list(map(len, payloads)), dtype=np.int64)
    records = _message_records(channel, seq, log_time, payloads, lengths)
    sizes = lengths + _MSG_HEADER.itemsize
    chunk_indexes = []
    for a, b in _chunk_bounds(sizes, len(prefix), options.chunk_size):
        chunk_indexes.append(_chunk(out, prefix if a == 0 else b"", records[2 * a:2 * b],
                                    channel[a:b], log_time[a:b], sizes[a:b], summary, compression))
    DataEnd(data_section_crc=0).write(rb)
    out.write(rb.end())
    if not summary:
        _bare_footer(out)
        return
    _, first = np.unique(channel, return_index=True)
    order = channel[np.sort(first)]
    stats = Statistics(message_count=len(channel), schema_count=len(schemas),
                       channel_count=len(channels), attachment_count=0, metadata_count=0,
                       chunk_count=len(chunk_indexes),
                       message_start_time=int(log_time.min()) if len(log_time) else 0,
                       message_end_time=int(log_time.max()) if len(log_time) else 0,
                       channel_message_counts={int(c): int((channel == c).sum())
                                               for c in order})
    _summary(out, schemas, channels, stats, chunk_indexes)
