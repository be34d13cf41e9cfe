"""`pedcli run PIPELINE.yaml`: run the stages of a pipeline that are out of date."""

from __future__ import annotations

import time
from pathlib import Path

import typer

from pedcli.cli.app import app
from pedcli.cli.common import bounded, render_table


def _command_names() -> list[str]:
    """Every pedcli command a stage may name, command groups (e.g. ``convert``) included."""
    from pedcli.cli import register_commands

    register_commands([])
    commands = [c.name or (c.callback.__name__ if c.callback else "")
                for c in app.registered_commands]
    return commands + [g.name for g in app.registered_groups if g.name]


@app.command("run")
def run_cmd(
    pipeline: Path = typer.Argument(..., help="The pipeline file (YAML), e.g. "
                                    "pipelines/smoke.yaml."),
    force: bool = typer.Option(False, "--force",
                               help="Run every selected stage, up to date or not."),
    dry_run: bool = typer.Option(False, "--dry-run",
                                 help="List what would run and why; run nothing."),
    only: str | None = typer.Option(None, "--only", metavar="STAGE",
                                    help="Run just this stage (its inputs must exist)."),
    set_: list[str] = typer.Option([], "--set", metavar="KEY=VALUE",
                                   help="Override a variable (name=value) or a stage "
                                   "parameter (stage.param=value); repeatable."),
    quiet: bool = typer.Option(False, "--quiet", help="Hide the stages' own output."),
    jobs: int | None = typer.Option(None, "--jobs", metavar="N", callback=bounded("--jobs"),
                                    help="Run up to N independent stages at once (default: "
                                    "the pipeline's 'jobs:', else 1)."),
) -> None:
    """Run a pipeline (YAML): a stage reruns only when something it depends on has changed.

    Something: an input's content, a parameter, its command or the pedcli version."""
    from pedcli.pipeline import engine
    from pedcli.pipeline.spec import load_pipeline
    from pedcli.pipeline.status import TABLE_COLUMNS, describe_outputs, table_rows

    spec = load_pipeline(pipeline, overrides=set_, commands=_command_names())
    work, state = describe_outputs([spec.work, spec.state_file], spec.root)
    caption = f"outputs under {work}/; state file {state}"
    if dry_run:
        rows = engine.plan(spec, force=force, only=only)
        render_table(f"pipeline {spec.name}: dry run (nothing executed)", TABLE_COLUMNS,
                     table_rows(rows, work), caption=caption)
        return
    t0 = time.perf_counter()
    try:
        rows = engine.run(spec, force=force, only=only, quiet=quiet, jobs=jobs)
    except engine.StageFailedError as exc:
        render_table(f"pipeline {spec.name}: failed", TABLE_COLUMNS, table_rows(exc.rows, work),
                     caption=caption)
        engine.write_run_record(spec, exc.rows, jobs)
        raise
    engine.write_run_record(spec, rows, jobs)
    render_table(f"pipeline {spec.name}", TABLE_COLUMNS, table_rows(rows, work),
                 caption=f"{caption}; {time.perf_counter() - t0:.2f} s in all")
