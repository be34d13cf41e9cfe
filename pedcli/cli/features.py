"""`pedcli features TRACKS --out DIR`: action labels, gaps and crossings from ingested tracks."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, render_table, warn
from pedcli.cli.jsonout import emit_json


@app.command("features")
def features_cmd(
    tracks: Path = typer.Argument(..., help="Folder written by `pedcli ingest` (pedestrians, "
                                  "vehicles, gaze, sessions Parquet tables)."),
    out: Path = options.out("Output folder for actions.parquet, gaps.parquet, "
                            "crossings.parquet, features_report.json, params.json."),
    workers: int = options.workers("Worker processes (one session per task)."),
    dask: str | None = options.dask("Address of a running Dask scheduler (tcp://host:port) "
                                    "to process sessions on."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No progress bar, no table."),
) -> None:
    """Label actions, extract the evaluated gaps with their Table II features, and crossings.

    Actions by the guards g1..g4; a crossing's accepted gap as Yannis et al. define it."""
    with progress_bar(quiet) as prog:
        task = prog.add_task("features", total=None)
        from pedcli.features.stage import run_features  # lazy: keeps CLI start-up fast
        result = run_features(
            tracks, out, workers=workers, dask_address=dask,
            on_start=lambda n: prog.update(task, total=n),
            on_done=lambda _i: prog.advance(task))
    rep = result.report
    _warnings(rep, quiet)
    if as_json:
        keys = ("sessions", "totals", "sessions_without_gaze", "sessions_without_pedestrians",
                "sessions_without_vehicles", "unit_warnings", "truth_check")
        emit_json("features", result.out_dir,
                  {**{k: rep[k] for k in keys}, "files": result.files})
        return
    if quiet:
        return
    rows = [(s["session_id"], s["pedestrians"], s["pedestrian_samples"], s["passing_events"],
             s["gaps_evaluated"], s["gaps_accepted"], s["crossings"],
             s["gaps_gaze_ratio_nan"]) for s in rep["sessions"]]
    tot = rep["totals"]
    rows.append(("total", tot.get("pedestrians", 0), tot.get("pedestrian_samples", 0),
                 tot.get("passing_events", 0), tot.get("gaps_evaluated", 0),
                 tot.get("gaps_accepted", 0), tot.get("crossings", 0),
                 tot.get("gaps_gaze_ratio_nan", 0)))
    render_table(
        "features: counts per session",
        ["session", "peds", "samples", "passings", "gaps", "accepted", "crossings",
         "gaze NaN"], rows,
        caption="passings: vehicles reaching a pedestrian's x; gaps: those evaluated (in wait, "
        "or approaching inside the decision zone), features from samples at or before the gap "
        f"start; accepted: crossed before the next passing. Written to {result.out_dir}")
    tc = rep.get("truth_check")
    if tc:
        lab, gp = tc.get("labels"), tc.get("gaps")
        if lab:
            console.print(f"truth: labels agree on {lab['agreement']:.1%} of "
                          f"{lab['samples']} samples")
        if gp:
            console.print(f"truth: {gp['matched']} of {gp['truth']} truth gaps matched within "
                          f"{gp['tolerance_s']} s ({gp['extracted']} extracted), accepted "
                          f"agrees on {gp['accepted_agree']}")


def _listed(ids: list[str]) -> str:
    return ", ".join(ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")


def _warnings(rep: dict[str, Any], quiet: bool) -> None:
    """One line for each thing the counts say was not measured."""
    tot = rep["totals"]
    if tot.get("pedestrians_single_sample", 0):
        warn(f"{tot['pedestrians_single_sample']} pedestrian(s) seen in a single sample (no "
             "velocity): labelled, but no gap or crossing is evaluated for them", quiet)
    if rep["sessions_without_gaze"]:
        warn(f"{len(rep['sessions_without_gaze'])} session(s) without gaze (gaze_ratio NaN): "
             + _listed(rep["sessions_without_gaze"]), quiet)
    units = rep.get("unit_warnings") or {}
    if units:
        first = next(iter(units.values()))
        warn(f"{len(units)} session(s) whose tracks look wrong (units, frame or copies: "
             f"unit_warnings in features_report.json), first: {first}", quiet)
    for key, what, why in (
            ("sessions_without_pedestrians", "pedestrian", "no crossing or gap"),
            ("sessions_without_vehicles", "vehicle", "no gap")):
        ids = rep.get(key) or []
        if ids:
            warn(f"{len(ids)} session(s) of sessions.parquet without {what} rows ({why} can "
                 f"be evaluated; {key} in features_report.json): {_listed(ids)}", quiet)
