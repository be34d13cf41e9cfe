"""`pedcli train`: train and cross-validate the gap-acceptance classifier (Tables III and IV)."""

from __future__ import annotations

import math
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, render_table, warn
from pedcli.cli.jsonout import emit_json
from pedcli.parallel import SideProcess

# What train's side steps import (the reliability diagram, gap_model.skops), in order of need.
SIDE_IMPORTS = ("matplotlib.pyplot", "skops.io")


@app.command("train")
def train_cmd(
    gaps: Path = typer.Argument(..., help="gaps.parquet (or its folder), or a gaps-table CSV."),
    out: Path = options.out("Output folder (model, metrics, ranking)."),
    split: str = typer.Option("random", "--split",
                              help="random (the paper's stratified split), participant "
                                   "(k-fold grouped by participant_id) or crossing (k-fold "
                                   "grouped by participant, session and crossing_id: the "
                                   "authors' protocol)."),
    seed: int = options.seed(),
    test_size: float = options.ranged(0.2, "--test-size", "Test share of --split random."),
    repeats: int = options.ranged(1, "--repeats",
                                  "Repeat the split with seeds seed..seed+R-1; mean ± sd."),
    folds: int = options.ranged(5, "--folds",
                                "Folds of --split participant and --split crossing."),
    models: str = typer.Option("svm,logreg,cpd,cpd_nb,gb", "--models",
                               help="Comma list of svm, logreg, cpd, cpd_nb, gb."),
    features: str = typer.Option("", "--features",
                                 help="Comma list of feature columns (default: Table II)."),
    no_ranking: bool = typer.Option(False, "--no-ranking",
                                    help="Skip the drop-column / permutation ranking."),
    causal_wait: bool = typer.Option(
        False, "--causal-wait",
        help="Use the wait at the gap start instead of the released VR table's wait_time_s "
             "(accumulated to the gap's end); needs its crossing_id and actual_gap_s."),
    no_model: bool = typer.Option(
        False, "--no-model",
        help="Write no gap_model.skops (for runs whose model nothing reads): no final SVM "
             "is tuned or fitted on all gaps (the protocol's svm_params_final and "
             "svm_threshold_final are null); Table III, IV and the figure are the same."),
    workers: int = options.workers("Worker processes (grid points, fits and ranking refits "
                                   "as tasks; the same outputs as 1)."),
    dask: str | None = options.dask(),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No progress bar, warnings or tables."),
) -> None:
    """Evaluate the cubic SVM and its baselines on a gaps table; save the SVM as gap_model.skops."""
    from pedcli.gapmodel.stage import TrainConfig, train  # lazy: keeps CLI start-up fast

    # with worker processes, a side process (forked now: it inherits the stage's modules)
    # imports the figure's and the model file's libraries while the workers compute
    imports = SIDE_IMPORTS if not no_model else tuple(m for m in SIDE_IMPORTS if m != "skops.io")
    with SideProcess(imports) if workers > 1 and dask is None else nullcontext() as side:

        config = TrainConfig(
            gaps, out, split=split, seed=seed, test_size=test_size, repeats=repeats, folds=folds,
            models=models, features=[f.strip() for f in features.split(",") if f.strip()] or None,
            rank_features=not no_ranking, causal_wait=causal_wait, workers=workers,
            dask_address=dask, save_model=not no_model)
        with progress_bar(quiet) as prog:
            task = prog.add_task("train", total=None)

            def on_step(done: int, total: int, desc: str) -> None:
                prog.update(task, completed=done, total=total, description=desc)

            result = train(config, on_step=on_step, side=side)
    for note in result.warnings:
        warn(note, quiet)
    if as_json:
        emit_json("train", result.out_dir, {
            "protocol": result.protocol, "metrics": result.metrics, "ranking": result.ranking,
            "svm_params": result.svm_params, "files": result.files,
            "warnings": result.warnings})
    elif not quiet:
        _render(result, out)


def _render(result: Any, out: Path) -> None:
    """Tables III and IV and the saved model's line (``result``: a ``TrainResult``)."""
    from pedcli.gapmodel.stage import metrics_rows

    proto = result.protocol
    n_eval = proto["n_evaluations"]
    caption = (f"Protocol: {proto['description']}; {proto['n_rows']} gaps "
               f"({proto['n_accepted']} accepted), {proto['n_participants']} participant(s); "
               f"SVM accepted when {proto['rule']}; wait: {proto['wait_time_s']}; "
               f"mean over {n_eval} evaluation(s)"
               f"{', ± sd' if n_eval > 1 else ''}. (paper): 30 participants, random 80/20. "
               f"Brier, ROC AUC and all sds: {out / 'classifier_metrics.csv'}.")
    rows = [[r["model"], _with_paper(r, "accuracy"), _with_paper(r, "precision"),
             _with_paper(r, "recall"), _with_paper(r, "f1", sd=True), _n(r["n_test"])]
            for r in metrics_rows(result.metrics)]
    render_table("Table III: gap acceptance models (paper in brackets)",
                 ["model", "accuracy", "precision", "recall", "F1", "n_test"], rows,
                 caption=caption)
    if result.ranking:
        _render_ranking(result.ranking, out, caption)
    svm = ", ".join(f"{k}={v}" for k, v in sorted(result.svm_params.items()))
    saved = (f"saved {result.out_dir / 'gap_model.skops'} (SVM {svm})" if result.bundle
             is not None else "no model file (--no-model)")
    console.print(f"{saved}; outputs: {', '.join(result.files)}", highlight=False,
                  soft_wrap=True)


def _render_ranking(ranking: list[dict[str, Any]], out: Path, caption: str) -> None:
    table = Table(title="Table IV: SVM feature ranking (drop-column)",
                  caption="F1 w/o: the SVM refitted without the feature; F1 drop: "
                          "all-feature F1 minus F1 w/o; perm.: F1 drop when the feature "
                          "is shuffled in the test part; accuracy, precision, recall and "
                          f"sds in {out / 'feature_ranking.csv'}. {caption}",
                  caption_justify="left")
    for col in ("rank", "feature removed", "F1 w/o", "paper", "F1 drop", "perm.",
                "paper rank"):
        table.add_column(col, justify="left" if col == "feature removed" else "right")
    for r in ranking:
        table.add_row(str(r["rank"]), r["feature"], f"{r['f1']:.2f}",
                      _num(r["paper_f1_without"]), f"{r['f1_drop']:+.3f}",
                      f"{r['perm_f1_drop']:+.3f}", str(r["paper_rank"] or "–"))
    console.print(table)


def _with_paper(row: dict[str, Any], key: str, sd: bool = False) -> str:
    v, s = row[key], row.get(f"{key}_sd")
    text = "–" if v is None or math.isnan(v) else f"{v:.2f}"
    if sd and s is not None and not math.isnan(s):
        text += f"±{s:.2f}"
    paper = row.get(f"paper_{key}")
    if paper is not None and not math.isnan(paper):
        text += f" ({paper:.2f})"
    return text


def _num(v: float) -> str:
    return "–" if math.isnan(v) else f"{v:.2f}"


def _n(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:.1f}"
