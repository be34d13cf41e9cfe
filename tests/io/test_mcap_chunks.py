"""A chunk's messages through its message index: the same as record by record, or declined."""

from __future__ import annotations

import io
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Chunk, Message

from pedcli.io.log_writer import write_mcap_session
from pedcli.io.mcap_chunks import chunk_data, index_chunk
from pedcli.io.mcap_reader import McapBatchReader, breakup
from tests.io.sessions import small_log


@pytest.fixture
def log(tmp_path: Path) -> Path:
    path = tmp_path / "s.mcap"
    write_mcap_session(small_log(200), path, chunk_size=4096)
    return path


def _chunks(path: Path) -> list[tuple[bytes, bytes, int, dict[int, int]]]:
    raw = path.read_bytes()
    with open(path, "rb") as fh:
        summary = SeekingReader(fh).get_summary()
    assert summary is not None
    out = []
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        fh_bytes = raw[ci.chunk_start_offset + 9:ci.chunk_start_offset + ci.chunk_length]
        data = chunk_data(Chunk.read(ReadDataStream(io.BytesIO(fh_bytes))))
        at = ci.chunk_start_offset + ci.chunk_length
        out.append((data, raw[at:at + ci.message_index_length], at,
                    dict(ci.message_index_offsets)))
    return out


def _by_records(data: bytes) -> list[tuple[int, int, bytes]]:
    return [(r.channel_id, r.log_time, bytes(r.data)) for r in breakup(data)
            if type(r) is Message]


def test_every_chunk_is_sliced_as_record_by_record(log: Path) -> None:
    chunks = _chunks(log)
    assert len(chunks) > 3
    for data, block, at, offsets in chunks:
        ic = index_chunk(data, block, at, offsets)
        assert ic is not None
        got = [(int(c), int(t), data[a:b]) for c, t, a, b in zip(
            ic.channel_ids, ic.log_time_ns, ic.starts, ic.ends, strict=True)]
        assert got == _by_records(data)
    first = index_chunk(*chunks[0])
    assert first is not None and first.records  # the writer puts schemas and channels there


@pytest.mark.parametrize("damage", ["offset", "log_time", "duplicate", "opcode", "missing"])
def test_an_index_that_does_not_describe_the_chunk_is_declined(log: Path, damage: str) -> None:
    data, block, at, offsets = _chunks(log)[1]
    b = bytearray(block)
    sizes = {c: struct.unpack_from("<I", b, o - at + 11)[0] for c, o in offsets.items()}
    cid = max(sizes, key=lambda c: sizes[c])  # the channel with the most messages
    p, size = offsets[cid] - at, sizes[cid]
    first = p + 15  # the channel's first (log_time, offset) entry
    if damage == "offset":
        struct.pack_into("<Q", b, first + 8, struct.unpack_from("<Q", b, first + 8)[0] + 1)
    elif damage == "log_time":
        struct.pack_into("<Q", b, first, struct.unpack_from("<Q", b, first)[0] + 1)
    elif damage == "duplicate":
        b[first + 16:first + 32] = b[first:first + 16]
    elif damage == "opcode":
        b[p] = 0x05
    else:  # one channel's index left out: its messages would be unaccounted for
        offsets = {k: v for k, v in offsets.items() if k != cid}
    assert size >= 32
    assert index_chunk(data, bytes(b), at, offsets) is None


def test_reader_with_a_damaged_index_reads_every_message(log: Path, tmp_path: Path) -> None:
    raw = bytearray(log.read_bytes())
    offsets = _chunks(log)[2][3]
    p = max(offsets.values())  # a file offset: the last channel's message index record
    struct.pack_into("<Q", raw, p + 15 + 8, 3)  # its first entry points into a header
    bad = tmp_path / "bad_index.mcap"
    bad.write_bytes(bytes(raw))

    def messages(path: Path) -> list[tuple[str, int, bytes]]:
        reader = McapBatchReader(path)
        out = [(b.topic, int(t), p) for b in reader.batches()
               for t, p in zip(b.log_time_ns, b.payloads, strict=True)]
        assert not reader.stats.damaged and reader.stats.messages == reader.stats.expected
        return sorted(out)

    assert messages(bad) == messages(log)


def test_batches_join_payloads_with_newlines(log: Path) -> None:
    for batch in McapBatchReader(log).batches():
        assert batch.data == b"\n".join(batch.payloads)
        assert np.all(batch.bounds[:, 1] >= batch.bounds[:, 0])


def test_a_chunk_claiming_a_huge_size_is_skipped_not_allocated(log: Path, tmp_path: Path) -> None:
    with open(log, "rb") as fh:
        summary = SeekingReader(fh).get_summary()
    assert summary is not None
    ci = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[1]
    raw = bytearray(log.read_bytes())
    # chunk record: opcode, length, start time, end time, then the uncompressed size
    struct.pack_into("<Q", raw, ci.chunk_start_offset + 25, 1 << 40)
    bad = tmp_path / "huge.mcap"
    bad.write_bytes(bytes(raw))
    reader = McapBatchReader(bad)
    n = sum(len(b) for b in reader.batches())
    assert reader.stats.skipped_chunks == 1 and reader.stats.damaged
    assert "claims 1099511627776 uncompressed bytes" in reader.stats.problems[0]
    assert 0 < n < reader.stats.expected
