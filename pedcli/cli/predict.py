"""`pedcli predict`: hybrid-automaton and constant-velocity trajectory predictions."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, render_table
from pedcli.cli.jsonout import emit_json


@app.command("predict")
def predict_cmd(
    tracks: Path = typer.Argument(..., help="Tracks folder from `pedcli ingest`."),
    out: Path = options.out(),
    model: Path | None = typer.Option(
        None, "--model", help="Gap model folder (gap_model.skops) or file; default: the "
        "model shipped with pedcli."),
    horizon_s: float = options.ranged(10.0, "--horizon-s", "Prediction horizon (s)."),
    dt_s: float = options.ranged(0.1, "--dt-s", "Prediction time step (s)."),
    stride_s: float = options.ranged(1.0, "--stride-s", "Time between origins (s)."),
    history_s: float = options.ranged(1.0, "--history-s",
                                      "Tracked history needed before the first origin (s)."),
    samples: int = options.ranged(5, "--samples", "Sampled futures K per origin."),
    models: str = typer.Option("hybrid,cv", "--models", help="Comma-separated: hybrid, cv."),
    seed: int = options.seed("Seed of the sampled futures."),
    tracker: str = typer.Option(
        "closed-form", "--tracker", help="Kalman filter implementation: closed-form (the "
        "filter's equations in plain arithmetic) or filterpy (the reference); same results."),
    workers: int = options.workers(),
    dask: str | None = options.dask(),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet(),
) -> None:
    """Predict pedestrian trajectories from every origin (Algorithm 1) -> predictions.parquet."""
    with progress_bar(quiet) as prog:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done)

        from pedcli.predict.config import PredictConfig  # lazy: keeps CLI start-up fast
        from pedcli.predict.stage import run_predict
        from pedcli.predict.tracking import TrackingParams
        config = PredictConfig(model=model, models=model_names(models),
                               horizon_s=horizon_s, dt_s=dt_s, stride_s=stride_s,
                               history_s=history_s, samples=samples, seed=seed,
                               workers=workers, dask_address=dask,
                               tracking=TrackingParams(implementation=tracker))
        s = run_predict(tracks, out, config, progress=progress)
    if as_json:
        emit_json("predict", out, asdict(s))
        return
    if quiet:
        return
    render_table("predict", ["origin state", "origins"],
                 [*s.origins_by_state.items(), ("total", s.n_origins)],
                 caption=f"models {', '.join(s.models)}; horizon {horizon_s} s at dt {dt_s} s, "
                 f"stride {stride_s} s, history >= {history_s} s, K = {samples}, seed {seed}; "
                 f"{s.n_rows} rows; gap evaluations {s.n_gap_evaluations}, accepted futures "
                 f"{s.n_accepted_futures}")
    render_table("tracking repairs", list(s.tracking), [list(s.tracking.values())])
    console.print(f"wrote {out / 'predictions.parquet'} and {out / 'params.json'}")


def model_names(text: str) -> tuple[str, ...]:
    """``--models`` as names: a name given twice or an empty one between commas is refused
    (ParameterError), not quietly dropped; unknown names are PredictConfig's to refuse."""
    from pedcli.errors import ParameterError
    from pedcli.predict.config import MODELS

    names = [m.strip() for m in text.split(",")]
    choices = ", ".join(sorted(MODELS))
    if text.strip() and "" in names:
        raise ParameterError(f"--models {text!r}: an empty name between commas; expected a "
                             f"comma-separated subset of {choices}")
    twice = sorted({m for m in names if m and names.count(m) > 1})
    if twice:
        raise ParameterError(f"--models {text!r}: {', '.join(twice)} given more than once; "
                             "name each model once")
    return tuple(names)
