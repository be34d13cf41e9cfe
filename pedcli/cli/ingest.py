"""``pedcli ingest INPUT... --out DIR``: logs -> track tables (thin: options, call, render)."""

from __future__ import annotations

from pathlib import Path

import typer

from pedcli.cli.app import app
from pedcli.cli.common import progress_bar, render_table, warn


@app.command("ingest")
def ingest_command(
    inputs: list[Path] = typer.Argument(
        ..., help="MCAP files, CSV session folders, or folders containing them (recursive); "
                  "- reads one MCAP session from standard input."),
    out: Path = typer.Option(..., "--out", help="Output folder for the track tables."),
    strict: bool = typer.Option(False, "--strict",
                                help="Treat repairs and recovered damage as errors."),
    workers: int = typer.Option(1, "--workers", help="Processes reading sessions in parallel (a "
                                "long MCAP file is split into chunk ranges)."),
    dask: str | None = typer.Option(None, "--dask", metavar="ADDRESS",
                                    help="Run the per-session tasks on a Dask scheduler "
                                         "(tcp://host:port)."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar, warnings or table."),
) -> None:
    """Read MCAP / CSV session logs into pedestrians, vehicles, gaze and sessions tables
    (crosswalk frame, session time) plus ingest_report.json."""
    from pedcli.ingest import ingest

    with progress_bar(quiet) as prog:
        task = prog.add_task("ingest", total=None)

        def on_progress(done: int, total: int) -> None:
            prog.update(task, completed=done, total=total)

        result = ingest(inputs, out, strict=strict, workers=workers, dask_address=dask,
                        on_progress=on_progress)
    for message in result.warnings:
        warn(message, quiet)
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
