"""--workers N and --dask give byte-identical outputs to --workers 1."""

from __future__ import annotations

from pathlib import Path

import pytest

from pedcli.ingest import ingest
from pedcli.io.log_writer import write_csv_session, write_mcap_session
from tests.io.sessions import small_log

OUTPUTS = ("pedestrians.parquet", "vehicles.parquet", "gaze.parquet", "sessions.parquet",
           "truth_actions.parquet", "truth_gaps.parquet", "ingest_report.json")


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("study")
    for i in range(3):
        write_mcap_session(small_log(120, session_id=f"p{i:02d}-mcap", heading=0.3 * i),
                           root / f"p{i:02d}.mcap", chunk_size=2048)
    write_csv_session(small_log(80, session_id="p09-csv"), root / "csv" / "p09")
    return root


def _bytes(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in OUTPUTS}


def test_workers_identical(study: Path, tmp_path: Path) -> None:
    ingest([study], tmp_path / "w1", workers=1)
    ingest([study], tmp_path / "w2", workers=2)
    one = _bytes(tmp_path / "w1")
    assert one == _bytes(tmp_path / "w2")
    ingest([study], tmp_path / "again", workers=1)
    assert one == _bytes(tmp_path / "again")  # reproducible run to run


def test_dask_identical(study: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    ingest([study], tmp_path / "w1")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        ingest([study], tmp_path / "dask", dask_address=cluster.scheduler_address)
    assert _bytes(tmp_path / "w1") == _bytes(tmp_path / "dask")


def test_row_groups_never_span_sessions(study: Path, tmp_path: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    import pyarrow.parquet as pq

    import pedcli.ingest.core as core

    monkeypatch.setattr(core, "ROW_GROUP_ROWS", 50)  # several groups per session
    ingest([study], tmp_path / "out", workers=2)
    pf = pq.ParquetFile(tmp_path / "out" / "vehicles.parquet")
    per_group = [set(pf.read_row_group(i, columns=["session_id"]).column(0).to_pylist())
                 for i in range(pf.num_row_groups)]
    assert all(len(s) == 1 for s in per_group)
    assert [pf.metadata.row_group(i).num_rows for i in range(pf.num_row_groups)].count(50) > 4
    assert len({next(iter(s)) for s in per_group}) == 4
