"""`pedcli simulate`: a seeded virtual replica of the paper's VR study, written as logs."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer

from pedcli.cli.app import app
from pedcli.cli.common import bounded, console, progress_bar, render_table
from pedcli.cli.jsonout import JSON_HELP, emit_json
from pedcli.simulate.scenario import CONDITIONS


class LogFormat(StrEnum):
    """``--format``: a choice, so a wrong value is refused while parsing (also by ``pedcli
    run --dry-run``, which parses every stage's command line)."""

    mcap = "mcap"
    csv = "csv"


@app.command("simulate")
def simulate_cmd(
    participants: int = typer.Option(30, "--participants", "-n",
                                     callback=bounded("--participants"),
                                     help="Number of participants."),
    seed: int = typer.Option(0, "--seed",
                             callback=bounded("--seed"),
                             help="Study seed (same seed: byte-identical logs)."),
    out: Path = typer.Option(..., "--out", help="Output folder for the sessions."),
    fmt: LogFormat = typer.Option(LogFormat.mcap, "--format",
                                  help="mcap (one file per session) or csv "
                                  "(one folder per session)."),
    conditions: list[str] = typer.Option(list(CONDITIONS), "--conditions",
                                         help="Driving behaviours to simulate (repeatable)."),
    crossings: int | None = typer.Option(None, "--crossings", callback=bounded("--crossings"),
                                         help="Crossings per session (default: the paper's 6)."),
    tracker_rate: float | None = typer.Option(None, "--tracker-rate-hz",
                                              callback=bounded("--tracker-rate-hz"),
                                              help="Fixed position-tracker rate (default: "
                                              "random 30-90 Hz per session)."),
    eye_rate: float | None = typer.Option(None, "--eye-rate-hz", callback=bounded("--eye-rate-hz"),
                                          help="Fixed eye-tracker rate (default: random "
                                          "60-120 Hz per session)."),
    vehicle_rate: float | None = typer.Option(None, "--vehicle-rate-hz",
                                              callback=bounded("--vehicle-rate-hz"),
                                              help="Vehicle log rate (default 30 Hz)."),
    params: Path | None = typer.Option(None, "--params",
                                       help="Simulator parameter file (default: packaged)."),
    workers: int = typer.Option(1, "--workers",
                                callback=bounded("--workers"),
                                help="Sessions simulated in parallel."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar, no table."),
) -> None:
    """Simulate N participants x conditions sessions of the ball-crossing task."""
    options = {"crossings": crossings, "tracker_rate_hz": tracker_rate,
               "eye_rate_hz": eye_rate, "vehicle_rate_hz": vehicle_rate,
               "params_path": str(params) if params else None}
    from pedcli.simulate.study import simulate_study, study_specs  # lazy: keeps CLI start-up fast
    n = len(study_specs(participants, seed, conditions, **options))
    with progress_bar(quiet) as prog:
        task = prog.add_task("simulate", total=n)
        record = simulate_study(participants, seed, out, fmt=fmt.value, conditions=conditions,
                                workers=workers, on_done=lambda _i: prog.advance(task),
                                **options)
    if as_json:
        emit_json("simulate", out, {"seed": seed, "totals": record["totals"]})
        return
    if quiet:
        return
    t = record["totals"]
    render_table(
        "Simulated study", ["sessions", "crossings", "gaps", "accepted", "accepted share",
                            "wait median s", "wait mean s", "conflicts"],
        [[t["sessions"], t["crossings"], t["gaps"], t["accepted"], t["accepted_share"],
          t["wait_median_s"], t["wait_mean_s"], t["conflicts"]]],
        caption=f"seed {seed}; truth gaps (docs/design.md definitions); waits = kerb arrival to "
        "crossing start per crossing; conflicts = vehicle passing the pedestrian in its lane",
    )
    console.print(f"wrote {t['sessions']} sessions to {out}")
