"""`pedcli run PIPELINE.yaml`: run the stages of a pipeline that are out of date."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from pedcli.cli.app import app
from pedcli.cli.common import bounded, render_table

if TYPE_CHECKING:
    from pedcli.pipeline.spec import Pipeline


def _command_names() -> list[str]:
    """Every pedcli command a stage may name, command groups (e.g. ``convert``) included."""
    from pedcli.cli import register_commands

    register_commands([])
    commands = [c.name or (c.callback.__name__ if c.callback else "")
                for c in app.registered_commands]
    return commands + [g.name for g in app.registered_groups if g.name]


def check_stage_commands(spec: Pipeline) -> None:
    """Parse every stage's command line as ``pedcli`` will when the stage runs (option
    names, types, ranges), running nothing: a dry run refuses what the run would refuse,
    and a run refuses it before its first stage. PipelineError naming the stage."""
    from typer import _click  # the click typer ships (its commands are not the click package's)

    from pedcli.errors import PedcliError, PipelineError

    root = typer.main.get_command(app)
    for stage in spec.stages.values():
        ctx = _click.Context(root, info_name="pedcli")
        cmd: Any = root
        args = list(stage.argv)
        try:
            while cmd is not None and hasattr(cmd, "resolve_command"):  # a group: convert
                name, cmd, args = cmd.resolve_command(ctx, args)
                ctx = _click.Context(cmd, info_name=name, parent=ctx)
            if cmd is not None and not {"--help", "-h"} & set(args):  # help: nothing to check
                cmd.make_context(ctx.info_name, args, parent=ctx.parent).close()
        except typer.Exit:  # an eager option that ends the command (none but help, today)
            continue
        except _click.ClickException as exc:
            failed = getattr(exc, "ctx", None)  # usage errors carry the command's context
            where = (failed or ctx).command_path
            raise PipelineError(f"stages.{stage.name}: {' '.join(exc.format_message().split())} "
                                f"(see `{where} --help`)", spec.path) from exc
        except PedcliError as exc:  # a range check of pedcli.options
            raise PipelineError(f"stages.{stage.name}: {exc.message}", spec.path) from exc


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
    check_stage_commands(spec)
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
