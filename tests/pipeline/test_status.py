"""The run table: outputs inside the work folder are shown relative to it."""

from __future__ import annotations

from pedcli.pipeline.status import RAN, StageStatus, table_rows


def test_outputs_under_the_work_folder_are_shown_relative_to_it() -> None:
    rows = [StageStatus("ingest", RAN, "never ran", 1.5,
                        ["results/x/tracks/a.parquet", "results/x/tracks/b.parquet"]),
            StageStatus("report", RAN, "", 0.5, ["elsewhere/report.html"]),
            StageStatus("sim", RAN, "", 0.5, ["results/xy/logs"])]
    got = table_rows(rows, "results/x")
    assert [r[3] for r in got] == ["tracks/ (2 files)", "elsewhere/report.html",
                                   "results/xy/logs"]
    assert table_rows(rows)[0][3] == "results/x/tracks/ (2 files)"
