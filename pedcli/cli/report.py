"""`pedcli report RESULTS... --out DIR`: one Markdown report and a self-contained HTML page."""

from __future__ import annotations

from pathlib import Path

import typer

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import render_table
from pedcli.cli.jsonout import emit_json


@app.command("report")
def report_cmd(
    results: list[Path] = typer.Argument(..., help="Stage output folders (or a folder of "
                                         "them, e.g. results/paper) and result files."),
    out: Path = options.out("Folder for report.md, report.html, figures/."),
    simulated: list[Path] = typer.Option(
        [], "--simulated", metavar="PATH",
        help="Results of a simulated study (a folder of them, or one): their tables and "
             "figures are labelled as simulated, a check of the pipeline. Repeatable."),
    real: list[Path] = typer.Option(
        [], "--real", metavar="PATH",
        help="Results of recorded (real) data, a folder of them or one: labelled as real. "
             "Refused where their own files say simulated. Repeatable."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("Print nothing on success."),
) -> None:
    """Collect every table and figure of the results, with the paper's values beside ours.

    Tables III and IV, trajectory metrics, comparisons, Fig. 5a/5b/6, reliability diagrams."""
    from pedcli.report import build_report

    summary = build_report(results, out, simulated=simulated, real=real)
    if as_json:
        emit_json("report", out, {
            "files": ["report.md", "report.html", "params.json"], "n_inputs": summary.n_inputs,
            "n_tables": summary.n_tables, "n_figures": summary.n_figures,
            "missing": summary.missing})
        return
    if quiet:
        return
    rows = [("report.md", str(out / "report.md")), ("report.html", str(out / "report.html")),
            ("input files", summary.n_inputs), ("tables", summary.n_tables),
            ("figures", summary.n_figures), ("pieces not produced", len(summary.missing))]
    render_table("pedcli report", ["item", "value"], rows,
                 caption="; ".join(m.split(" (no ")[0] for m in summary.missing)
                 or "every table and figure is present")
