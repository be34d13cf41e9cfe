"""One MCAP chunk's messages sliced at once through its message index, checked byte for byte.

An indexed MCAP file follows every chunk with one *message index* record per channel: the
(log time, offset) of each of the channel's messages in the decompressed chunk. Read with
NumPy, it gives every message's position without a Python object per message.
:func:`index_chunk` uses it only when it describes the chunk exactly: every indexed offset
holds a Message record of that channel with that log time, the records do not overlap, and
the bytes between them are whole non-message records (channels, schemas). Otherwise it
returns ``None`` and the caller walks the chunk record by record
(:func:`mcap.stream_reader.breakup_chunk`), so both ways read the same messages.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError as LibMcapError
from mcap.exceptions import UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Schema
from mcap.stream_reader import CRCValidationError
from numpy.lib.stride_tricks import sliding_window_view

# opcode, record length, channel id, sequence, log time, publish time
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8
# A chunk may not claim to decompress to more than this (a damaged size would allocate it).
MAX_CHUNK_BYTES = 1 << 30  # 1 GiB
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
_MESSAGE_HEADER = np.dtype([("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("seq", "<u4"),
                            ("log", "<u8"), ("pub", "<u8")])  # packed: MESSAGE_HEADER bytes


class _CodecError(LibMcapError):
    """A chunk's compressed bytes do not decompress (the codec's own error, wrapped)."""


def chunk_data(chunk: Chunk) -> bytes:
    """The decompressed records of ``chunk``, CRC-checked (mcap's codecs and checks)."""
    if not 0 <= chunk.uncompressed_size <= MAX_CHUNK_BYTES:
        raise LibMcapError(f"chunk claims {chunk.uncompressed_size} uncompressed bytes")
    if chunk.compression == "zstd":
        import zstandard
        try:
            data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
        except zstandard.ZstdError as exc:
            raise _CodecError(f"zstd: {exc}") from exc
    elif chunk.compression == "lz4":
        import lz4.frame
        try:
            data = lz4.frame.decompress(chunk.data)
        except RuntimeError as exc:  # lz4.frame's error type for a corrupt frame
            raise _CodecError(f"lz4: {exc}") from exc
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise UnsupportedCompressionError(chunk.compression)
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise CRCValidationError(expected=chunk.uncompressed_crc, actual=zlib.crc32(data),
                                 record=chunk)
    return bytes(data)


@dataclass
class IndexedChunk:
    """A chunk's messages in file order: channel, log time and payload bounds of each.

    ``channel_ids``, ``log_time_ns``, ``starts``, ``ends``: shape (n,), int64; the payload of
    message i is ``data[starts[i]:ends[i]]``. ``records``: the channel and schema records
    found between the messages, with their offsets. ``channels``: the ids in
    ``channel_ids``.
    """

    data: bytes
    channel_ids: np.ndarray
    log_time_ns: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    records: list[tuple[int, Channel | Schema]]
    channels: frozenset[int]


def _read_index(block: bytes, block_offset: int, offsets: dict[int, int]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(channel ids, log times, offsets) of every message index entry; None if malformed."""
    cids, times, offs = [], [], []
    for cid, at in offsets.items():
        p = at - block_offset
        if p < 0 or p + 15 > len(block) or block[p] != Opcode.MESSAGE_INDEX:
            return None
        length, channel, size = struct.unpack_from("<QHI", block, p + 1)
        if channel != cid or size % 16 or p + 9 + length > len(block) or 6 + size > length:
            return None
        entries = np.frombuffer(block, _INDEX_ENTRY, size // 16, p + 15)
        if len(entries) == 0:
            continue
        cids.append(np.full(len(entries), cid, dtype=np.int64))
        times.append(entries["log_time"])
        offs.append(entries["offset"])
    if not cids:
        return np.zeros(0, np.int64), np.zeros(0, np.uint64), np.zeros(0, np.uint64)
    return np.concatenate(cids), np.concatenate(times), np.concatenate(offs)


def _gap_records(data: bytes, lo: int, hi: int, out: list[tuple[int, Channel | Schema]]
                 ) -> bool:
    """Parse the non-message records filling data[lo:hi] into ``out``; False if they do not."""
    pos = lo
    while pos < hi:
        if pos + 9 > hi:
            return False
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        end = pos + 9 + length
        if end > hi or opcode == Opcode.MESSAGE:
            return False
        body = ReadDataStream(io.BytesIO(data[pos + 9:end]))
        if opcode == Opcode.CHANNEL:
            out.append((pos, Channel.read(body)))
        elif opcode == Opcode.SCHEMA:
            out.append((pos, Schema.read(body)))
        pos = end
    return True


def index_chunk(data: bytes, index_block: bytes, block_offset: int,
                offsets: dict[int, int]) -> IndexedChunk | None:
    """Every message of a decompressed chunk through its message index (module docstring).

    ``index_block`` holds the file bytes from ``block_offset`` that contain the chunk's
    message index records, which start at the file offsets ``offsets`` (per channel).
    """
    idx = _read_index(index_block, block_offset, offsets)
    if idx is None:
        return None
    cids, times, offs = idx
    channels = frozenset(np.unique(cids[np.r_[0, np.flatnonzero(np.diff(cids)) + 1]]).tolist()
                         if len(cids) else ())  # cids: one run per channel
    n, size = len(offs), len(data)
    if n and int(offs.max()) > size - MESSAGE_HEADER:
        return None
    order = np.argsort(offs, kind="stable")
    o = offs[order].astype(np.int64)
    cids, times = cids[order], times[order]
    if n:
        # every indexed record's fixed header at once: rows of a sliding view, then fields
        windows = sliding_window_view(np.frombuffer(data, np.uint8), MESSAGE_HEADER)
        head = windows[o].view(_MESSAGE_HEADER).ravel()
        if not (head["op"] == Opcode.MESSAGE).all():
            return None
        length = head["len"]
        if (length < MESSAGE_HEADER - 9).any() or (length > size).any():
            return None
        ends = o + 9 + length.astype(np.int64)
        if ends[-1] > size or (ends[:-1] > o[1:]).any():
            return None
        if (head["channel"] != cids).any() or (head["log"] != times).any():
            return None
    else:
        ends = o
    records: list[tuple[int, Channel | Schema]] = []
    gaps_lo, gaps_hi = np.concatenate([[0], ends]), np.concatenate([o, [size]])
    has_gap = gaps_hi > gaps_lo
    for lo, hi in zip(gaps_lo[has_gap].tolist(), gaps_hi[has_gap].tolist(), strict=True):
        if not _gap_records(data, lo, hi, records):
            return None
    return IndexedChunk(data, cids, times.astype(np.int64), o + MESSAGE_HEADER, ends, records,
                        channels)
