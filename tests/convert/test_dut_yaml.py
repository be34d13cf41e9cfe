"""pipelines/dut.yaml: it parses, its stages chain, and its commands exist."""

from __future__ import annotations

from pathlib import Path

import typer

from pedcli.cli import app, register_commands
from pedcli.pipeline import engine
from pedcli.pipeline.spec import load_pipeline
from tests.conftest import REPO


def test_dut_pipeline_plans_every_stage(shared_data: Path, tmp_path: Path) -> None:
    from pedcli.cli.run import _command_names

    spec = load_pipeline(REPO / "pipelines" / "dut.yaml", root=REPO, commands=_command_names(),
                         overrides=[f"dut={shared_data / 'dut'}",
                                    f"gaps={shared_data / 'vavi' / 'vavi_gaps_p01-p10.csv'}",
                                    f"work={tmp_path / 'dut'}"])
    rows = engine.plan(spec)
    assert [r.stage for r in rows] == ["convert", "ingest", "features", "train", "predict",
                                      "evaluate", "breakdown", "report"]
    assert all(r.status == "would run" for r in rows)
    register_commands([])  # every command (a run imports only its own)
    click_app = typer.main.get_command(app)
    convert = click_app.commands["convert"]  # type: ignore[attr-defined]
    assert "dut" in convert.commands and "dut-breakdown" in convert.commands
