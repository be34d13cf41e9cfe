"""`pedcli evaluate`: ADE / FDE / RMSE / minADE_K / minFDE_K by horizon, and Fig. 6 plots."""

from __future__ import annotations

from pathlib import Path

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, render_table
from pedcli.cli.jsonout import emit_json


@app.command("evaluate")
def evaluate_cmd(
    predictions: Path = typer.Argument(..., help="predictions.parquet (or its folder)."),
    out: Path = options.out(),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("Do not print the tables."),
) -> None:
    """Score trajectory predictions against the measured tracks (paper Fig. 6)."""
    from pedcli.evaluate.stage import ROW_COLUMNS, run_evaluate  # lazy: keeps CLI start-up fast
    ev = run_evaluate(predictions, out)
    if as_json:
        emit_json("evaluate", out, {"protocol": ev.protocol, "rows": ev.rows,
                                    "rows_by_state": ev.rows_by_state,
                                    "n_origins_partial": ev.n_origins_partial})
        return
    if quiet:
        return
    p = ev.protocol
    caption = (f"protocol: dt {p['dt_s']} s, horizons {p['horizons_s'][0]:g}-"
               f"{p['horizons_s'][-1]:g} s, history >= {p['history_s']} s, {p['n_origins']} "
               f"origins with ground truth over the full horizon ({ev.n_origins_partial} "
               "shorter ones left out); ADE/FDE/RMSE of the most likely future, min over "
               "the K sampled futures")
    render_table("trajectory prediction error [m]", ROW_COLUMNS,
                 [[r[c] for c in ROW_COLUMNS] for r in ev.rows], caption=caption)
    cols = ["origin_state", "model", "horizon_s", "ade_m", "fde_m", "rmse_m", "n"]
    render_table("by discrete state at the origin", cols,
                 [[r[c] for c in cols] for r in ev.rows_by_state
                  if r["horizon_s"] in (p["horizons_s"][0], 5.0, p["horizons_s"][-1])],
                 caption=caption)
    console.print(f"wrote trajectory_metrics.{{json,csv}}, trajectory_metrics_by_state."
                  f"{{json,csv}}, error_vs_horizon.png, error_by_state.png to {out}")
