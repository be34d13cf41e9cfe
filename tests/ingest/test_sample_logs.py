"""The README's first command works on sample_logs/, which stays under 1 MB."""

from __future__ import annotations

from pathlib import Path

from pedcli.results import IngestReport
from tests.conftest import SAMPLE_LOGS


def test_sample_logs_small_and_ingest(run_cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    size = sum(p.stat().st_size for p in SAMPLE_LOGS.rglob("*") if p.is_file())
    assert size < 1_000_000
    assert any(SAMPLE_LOGS.rglob("*.mcap")) and any(SAMPLE_LOGS.rglob("scene.json"))
    ans = run_cli("ingest", SAMPLE_LOGS, "--out", tmp_path / "tracks", "--quiet")
    assert ans.code == 0, ans.err
    report = IngestReport.load(tmp_path / "tracks" / "ingest_report.json")  # its schema
    formats = {s["source_format"] for s in report.sessions}
    assert formats == {"mcap", "csv"} and report.session_count == len(report.sessions)
    assert all(s["streams"]["pedestrians"]["kept"] > 0 for s in report.sessions)
    assert report.extra == {}  # every key of the file is declared
