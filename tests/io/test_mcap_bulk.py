"""The bulk MCAP writer writes the bytes mcap's own Writer writes for the same messages."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

from pedcli.io.mcap_bulk import Options, Topic, write_mcap

COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
               "": CompressionType.NONE}


def _messages(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, list[bytes]]:
    rng = np.random.default_rng(seed)
    channel = rng.integers(1, 4, n)
    channel[:2] = [3, 1]  # channels first seen out of order
    log_time = 1_000 + np.cumsum(rng.integers(0, 3, n))  # ties in time
    payloads = [b'{"v":%d}' % i + b"x" * int(rng.integers(0, 300)) for i in range(n)]
    return channel, log_time, payloads


def _reference(topics: list[Topic], channel, log_time, payloads, chunk_size: int,  # type: ignore[no-untyped-def]
               compression: str, summary: bool) -> bytes:
    fh = io.BytesIO()
    extra = {} if summary else {"index_types": IndexType.NONE, "repeat_channels": False,
                                "repeat_schemas": False, "use_statistics": False,
                                "use_summary_offsets": False}
    w = Writer(fh, chunk_size=chunk_size, compression=COMPRESSION[compression], **extra)
    w.start(profile="", library="test")
    for t in topics:
        sid = w.register_schema(name=t.schema_name, encoding=t.schema_encoding,
                                data=t.schema_data)
        w.register_channel(topic=t.topic, message_encoding=t.message_encoding, schema_id=sid)
    seq: dict[int, int] = {}
    for c, t, p in zip(channel.tolist(), log_time.tolist(), payloads, strict=True):
        s = seq.get(c, 0)
        seq[c] = s + 1
        w.add_message(channel_id=c, log_time=t, data=p, publish_time=t, sequence=s)
    w.finish()
    return fh.getvalue()


@pytest.mark.parametrize(("n", "chunk_size", "compression", "summary"), [
    (2, 1 << 20, "zstd", True), (500, 1 << 20, "zstd", True), (3000, 4096, "zstd", True),
    (800, 1000, "lz4", True), (800, 2048, "", True), (800, 2048, "zstd", False),
    (800, 50, "lz4", False)])
def test_same_bytes_as_the_mcap_writer(n, chunk_size, compression, summary):
    topics = [Topic(f"/t{i}", f"s{i}", "jsonschema", b'{"type":"object"}' * i, "json")
              for i in range(1, 4)]
    channel, log_time, payloads = _messages(n, n)
    mine = io.BytesIO()
    write_mcap(mine, topics, channel, log_time, payloads,
               Options("test", chunk_size, compression, summary))
    assert mine.getvalue() == _reference(topics, channel, log_time, payloads, chunk_size,
                                         compression, summary)
