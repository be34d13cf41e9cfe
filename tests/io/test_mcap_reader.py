"""The streaming MCAP reader: indexed, sequential, non-seekable, truncated and corrupt files."""

from __future__ import annotations

import io
import os
import threading
from pathlib import Path

import pytest

from pedcli.errors import McapError
from pedcli.io.log_writer import write_mcap_session
from pedcli.io.mcap_reader import McapBatchReader
from tests.io.sessions import small_log

N = 200  # samples per stream; 1 + 200 + 400 + 200 + 2 + 1 messages
TOTAL = 1 + N + 2 * N + N + 3


def _messages(reader: McapBatchReader) -> list[tuple[str, int, bytes]]:
    out = []
    for b in reader.batches():
        out.extend((b.topic, int(t), p) for t, p in zip(b.log_time_ns, b.payloads, strict=True))
    return out


@pytest.fixture
def indexed(tmp_path: Path) -> Path:
    path = tmp_path / "s.mcap"
    write_mcap_session(small_log(N), path, chunk_size=4096)
    return path


def _by_topic(msgs: list[tuple[str, int, bytes]]) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, t, p in msgs:
        out.setdefault(topic, []).append((t, p))
    return out


def test_indexed_and_batches(indexed: Path) -> None:
    # indexed: one batch per channel and chunk (4 kB chunks here: about 20 messages of a
    # channel), split at batch_messages
    assert max(len(b) for b in McapBatchReader(indexed, batch_messages=8).batches()) == 8
    reader = McapBatchReader(indexed, batch_messages=64)
    batches = list(reader.batches())
    assert reader.stats.mode == "indexed" and not reader.stats.damaged
    assert reader.stats.messages == reader.stats.expected == TOTAL
    assert 8 < max(len(b) for b in batches) < 64
    numbers = {}
    for b in batches:  # batch numbering is consecutive per topic
        assert b.first_number == numbers.get(b.topic, 0) + 1
        numbers[b.topic] = b.first_number + len(b) - 1
    assert numbers["/vehicle/state"] == 2 * N


def test_without_summary_same_messages(indexed: Path, tmp_path: Path) -> None:
    plain = tmp_path / "plain.mcap"
    write_mcap_session(small_log(N), plain, chunk_size=4096, summary=False)
    reader = McapBatchReader(plain)
    msgs = _messages(reader)
    assert reader.stats.mode == "sequential" and not reader.stats.damaged
    assert _by_topic(msgs) == _by_topic(_messages(McapBatchReader(indexed)))


def test_non_seekable_stream(indexed: Path) -> None:
    r, w = os.pipe()
    data = indexed.read_bytes()

    def feed() -> None:
        with os.fdopen(w, "wb") as fh:
            for i in range(0, len(data), 1000):  # arrives in small pieces
                fh.write(data[i:i + 1000])
                fh.flush()

    thread = threading.Thread(target=feed)
    thread.start()
    with os.fdopen(r, "rb") as pipe:
        assert not pipe.seekable()
        reader = McapBatchReader(pipe, name="<pipe>")
        msgs = _messages(reader)
    thread.join()
    assert reader.stats.mode == "sequential" and reader.stats.messages == TOTAL
    assert _by_topic(msgs) == _by_topic(_messages(McapBatchReader(indexed)))


def test_raw_unbuffered_stream(indexed: Path) -> None:
    class Trickle(io.RawIOBase):  # returns at most 7 bytes per read, not seekable
        def __init__(self, data: bytes) -> None:
            self._b = io.BytesIO(data)

        def readable(self) -> bool:
            return True

        def readinto(self, buf) -> int:  # type: ignore[no-untyped-def,override]
            chunk = self._b.read(min(7, len(buf)))
            buf[:len(chunk)] = chunk
            return len(chunk)

    reader = McapBatchReader(Trickle(indexed.read_bytes()), name="<trickle>")
    assert len(_messages(reader)) == TOTAL


def test_truncated_file_keeps_complete_records(indexed: Path, tmp_path: Path) -> None:
    full = _messages(McapBatchReader(indexed))
    data = indexed.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    reader = McapBatchReader(cut)
    msgs = _messages(reader)
    assert reader.stats.mode == "sequential" and reader.stats.damaged
    assert 0 < len(msgs) < TOTAL
    # what was recovered is exactly a prefix of each topic's messages
    got, want = _by_topic(msgs), _by_topic(full)
    for topic, items in got.items():
        assert items == want[topic][: len(items)]
    assert "truncated" in reader.stats.problems[0]


def test_bit_flip_skips_one_chunk(indexed: Path, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    with open(indexed, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes,  # type: ignore[union-attr]
                        key=lambda c: c.chunk_start_offset)
    victim = chunks[2]
    data = bytearray(indexed.read_bytes())
    pos = victim.chunk_start_offset + victim.chunk_length - 20  # inside the compressed data
    data[pos] ^= 0x40
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    reader = McapBatchReader(bad)
    msgs = _messages(reader)
    assert reader.stats.mode == "indexed" and reader.stats.skipped_chunks == 1
    assert reader.stats.expected == TOTAL and 0 < TOTAL - len(msgs) < TOTAL // 2
    assert "unreadable" in reader.stats.problems[0]


@pytest.mark.parametrize(("content", "needle"), [
    (b"", "empty file"), (b"hello, world\n", "not an MCAP file"), (b"\x89MC", "not an MCAP"),
])
def test_not_mcap(tmp_path: Path, content: bytes, needle: str) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    with pytest.raises(McapError, match=needle) as info:
        list(McapBatchReader(p).batches())
    assert info.value.path == str(p)


def test_magic_only(tmp_path: Path) -> None:
    p = tmp_path / "m.mcap"
    p.write_bytes(b"\x89MCAP0\r\n")
    reader = McapBatchReader(p)
    assert _messages(reader) == []
    assert reader.stats.damaged
