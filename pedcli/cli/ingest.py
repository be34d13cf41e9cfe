"""``pedcli ingest INPUT... --out DIR``: logs -> track tables (thin: options, call, render)."""

from __future__ import annotations

from pathlib import Path

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import progress_bar, render_table, warn
from pedcli.cli.jsonout import emit_json


@app.command("ingest")
def ingest_command(
    inputs: list[Path] = typer.Argument(
        ..., help="MCAP files, CSV session folders, or folders containing them (recursive); "
                  "- reads one MCAP session from standard input."),
    out: Path = options.out("Output folder for the track tables."),
    strict: bool = typer.Option(False, "--strict",
                                help="Treat repairs and recovered damage as errors."),
    workers: int = options.workers("Processes reading sessions in parallel (a long MCAP file "
                                   "is split into chunk ranges)."),
    dask: str | None = options.dask("Run the per-session tasks on a Dask scheduler "
                                    "(tcp://host:port)."),
    topics: Path | None = typer.Option(
        None, "--topics", metavar="MAP.yaml",
        help="Topic map for MCAP logs of other systems (ROS 2 CDR, protobuf, JSON): which "
             "topics and fields are the log contract's streams, the scene from a side file "
             "(docs/design.md)."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No progress bar, warnings or table."),
) -> None:
    """Read MCAP / CSV session logs into track tables (crosswalk frame, session time).

    Writes pedestrians, vehicles, gaze and sessions Parquet tables and ingest_report.json."""
    from pedcli.ingest import ingest

    with progress_bar(quiet) as prog:
        task = prog.add_task("ingest", total=None)

        def on_progress(done: int, total: int) -> None:
            prog.update(task, completed=done, total=total)

        result = ingest(inputs, out, strict=strict, workers=workers, dask_address=dask,
                        on_progress=on_progress, topics=topics)
    for message in result.warnings:
        warn(message, quiet)
    if as_json:
        keys = ("session_id", "participant_id", "condition", "source_path", "source_format",
                "repaired_records", "rejected_records")
        sessions = [{**{k: s[k] for k in keys},
                     "kept": {name: c["kept"] for name, c in s["streams"].items()}}
                    for s in result.sessions]
        emit_json("ingest", out, {"sessions": sessions, "totals": result.report.totals,
                                  "warnings": result.warnings})
        return
    if quiet:
        return
    rows = []
    for s in result.sessions:
        st = s["streams"]
        rows.append([s["session_id"], s["source_format"], st["pedestrians"]["kept"],
                     st["vehicles"]["kept"], st["gaze"]["kept"], s["repaired_records"],
                     s["rejected_records"]])
    render_table(f"ingest → {out}", ["session", "format", "pedestrians", "vehicles", "gaze",
                                     "repaired", "rejected"],
                 rows, caption="Samples kept per stream (repaired / rejected records of the "
                               "session); positions in the crosswalk frame (m), t_s in session "
                               "time (s). Details: ingest_report.json")
