"""Truncated and corrupt MCAP files: complete records kept, a warning naming the file and the
count, and an error under --strict."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

from pedcli.io.log_writer import write_mcap_session
from pedcli.io.mcap_reader import McapBatchReader
from pedcli.io.parquet import read_table
from pedcli.tables import PEDESTRIANS
from tests.io.sessions import small_log


def _write(tmp_path: Path) -> Path:
    path = tmp_path / "long.mcap"
    write_mcap_session(small_log(300), path, chunk_size=4096)
    return path


def test_truncated_mcap_warns_and_keeps_prefix(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    full = _write(tmp_path)
    assert run_cli("ingest", full, "--out", tmp_path / "full", "--quiet").code == 0
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: int(full.stat().st_size * 0.5)])
    ans = run_cli("ingest", cut, "--out", tmp_path / "cut")
    assert ans.code == 0, ans.err
    assert "cut.mcap" in ans.err and "truncated or corrupt MCAP: recovered" in ans.err
    report = json.loads((tmp_path / "cut" / "ingest_report.json").read_text())
    rec = report["sessions"][0]["reader"]["messages_recovered"]
    assert f"recovered {rec} complete message(s)" in report["warnings"][0]
    a = read_table(tmp_path / "full" / "pedestrians.parquet", PEDESTRIANS)
    b = read_table(tmp_path / "cut" / "pedestrians.parquet", PEDESTRIANS)
    assert 0 < len(b) < len(a)
    assert b.equals(a.iloc[: len(b)])  # complete records only, identical values

    strict = run_cli("ingest", cut, "--out", tmp_path / "strict", "--strict")
    assert strict.code == 2 and "cut.mcap" in strict.err and "--strict" in strict.err
    assert len(strict.err.strip().splitlines()) == 1
    assert not (tmp_path / "strict").exists()


def test_bit_flipped_mcap_counts_lost_messages(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    full = _write(tmp_path)
    data = bytearray(full.read_bytes())
    data[len(data) // 3] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    ans = run_cli("ingest", bad, "--out", tmp_path / "out")
    assert ans.code == 0, ans.err
    report = json.loads((tmp_path / "out" / "ingest_report.json").read_text())
    reader = report["sessions"][0]["reader"]
    assert reader["messages_lost"] > 0
    assert reader["messages_recovered"] + reader["messages_lost"] == reader["messages_expected"]
    assert report["sessions"][0]["rejected_records"] == reader["messages_lost"]
    assert "flip.mcap" in ans.err
    assert f"of {reader['messages_expected']} announced" in ans.err


def test_mcap_with_a_copy_appended_warns_of_the_bytes_not_read(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    full = _write(tmp_path)
    assert run_cli("ingest", full, "--out", tmp_path / "one", "--quiet").code == 0
    twice = tmp_path / "twice.mcap"
    twice.write_bytes(full.read_bytes() * 2)
    size = full.stat().st_size
    one = read_table(tmp_path / "one" / "pedestrians.parquet", PEDESTRIANS)
    for args in (("--workers", "1"), ("--workers", "2")):
        out = tmp_path / f"twice{args[1]}"
        ans = run_cli("ingest", twice, "--out", out, *args)
        assert ans.code == 0, ans.err
        assert f"{size} byte(s) after the MCAP end magic at byte {size} not read" in ans.err
        assert read_table(out / "pedestrians.parquet", PEDESTRIANS).equals(one)
    strict = run_cli("ingest", twice, "--out", tmp_path / "strict", "--strict")
    assert strict.code == 2 and "twice.mcap" in strict.err and "after the MCAP end" in strict.err
    assert not (tmp_path / "strict").exists()


def test_mcap_stream_with_bytes_after_its_end_counts_them(tmp_path: Path) -> None:
    class Pipe(io.RawIOBase):  # a stream that cannot seek, like standard input
        def __init__(self, data: bytes) -> None:
            self._inner = io.BytesIO(data)

        def readable(self) -> bool:
            return True

        def readinto(self, b: Any) -> int:
            return self._inner.readinto(b)

    full = _write(tmp_path)
    for tail, problems in ((b"", []), (b"junk", ["4 byte(s) after the MCAP end magic not read "
                                                 "(another file appended?)"])):
        reader = McapBatchReader(Pipe(full.read_bytes() + tail), name="<stdin>")
        n = sum(len(b) for b in reader.batches())
        assert reader.stats.mode == "sequential" and n == reader.stats.messages > 0
        assert reader.stats.problems == problems


def test_wrong_end_magic_is_warned_whatever_the_layout(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The last 8 bytes are not the MCAP magic: mcap's stream reader refuses such a file
    after its last record, its seeking reader never looks. pedcli reads every record and
    warns, for an indexed file (one reader or --workers 2), one without a summary, and a
    pipe alike; --strict refuses it."""
    indexed = _write(tmp_path)
    plain = tmp_path / "plain.mcap"
    write_mcap_session(small_log(300), plain, summary=False)
    assert run_cli("ingest", indexed, "--out", tmp_path / "ok", "--quiet").code == 0
    valid = read_table(tmp_path / "ok" / "pedestrians.parquet", PEDESTRIANS)
    for src in (indexed, plain):
        bad = tmp_path / f"bad-{src.name}"
        bad.write_bytes(src.read_bytes()[:-8] + b"\x89MCAQ0\r\n")
        for args in (("--workers", "1"), ("--workers", "2")):
            out = tmp_path / f"out-{src.stem}{args[1]}"
            ans = run_cli("ingest", bad, "--out", out, *args)
            assert ans.code == 0, ans.err
            assert bad.name in ans.err and "not the MCAP end magic" in ans.err, ans.err
            assert read_table(out / "pedestrians.parquet", PEDESTRIANS).equals(valid)
        strict = run_cli("ingest", bad, "--out", tmp_path / f"strict-{src.stem}", "--strict")
        assert strict.code == 2 and "not the MCAP end magic" in strict.err
        assert len(strict.err.strip().splitlines()) == 1
        assert not (tmp_path / f"strict-{src.stem}").exists()
        reader = McapBatchReader(io.BytesIO(bad.read_bytes()), name="bad")
        assert sum(len(b) for b in reader.batches()) == reader.stats.messages > 0
        assert any("not the MCAP end magic" in p for p in reader.stats.problems)
    for good in (indexed, plain):  # a valid file: no problem
        reader = McapBatchReader(good)
        list(reader.batches())
        assert reader.stats.problems == []
