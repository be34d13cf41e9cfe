"""`pedcli train`: train and cross-validate the gap-acceptance classifier (Tables III and IV)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import typer

from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, render_table, warn


@app.command("train")
def train_cmd(
    gaps: Path = typer.Argument(..., help="gaps.parquet (or its folder), or a gaps-table CSV."),
    out: Path = typer.Option(..., "--out", help="Output folder (model, metrics, ranking)."),
    split: str = typer.Option("random", "--split",
                              help="random (the paper's stratified split) or participant "
                                   "(k-fold grouped by participant_id)."),
    seed: int = typer.Option(0, "--seed", help="Seed of every random step."),
    test_size: float = typer.Option(0.2, "--test-size", help="Test share of --split random."),
    repeats: int = typer.Option(1, "--repeats",
                                help="Repeat the split with seeds seed..seed+R-1; mean ± sd."),
    folds: int = typer.Option(5, "--folds", help="Participant folds of --split participant."),
    models: str = typer.Option("svm,logreg,cpd,gb", "--models",
                               help="Comma list of svm, logreg, cpd, gb."),
    features: str = typer.Option("", "--features",
                                 help="Comma list of feature columns (default: Table II)."),
    no_ranking: bool = typer.Option(False, "--no-ranking",
                                    help="Skip the drop-column / permutation ranking."),
    quiet: bool = typer.Option(False, "--quiet", help="No progress bar, warnings or tables."),
) -> None:
    """Evaluate the cubic SVM and its baselines on a gaps table; save the SVM as gap_model.skops."""
    from pedcli.gapmodel.stage import metrics_rows, train

    feats = [f.strip() for f in features.split(",") if f.strip()] or None
    with progress_bar(quiet) as prog:
        task = prog.add_task("train", total=None)

        def on_step(done: int, total: int, desc: str) -> None:
            prog.update(task, completed=done, total=total, description=desc)

        result = train(gaps, out, split=split, seed=seed, test_size=test_size, repeats=repeats,
                       folds=folds, models=models, features=feats,
                       rank_features=not no_ranking, on_step=on_step)
    for note in result.warnings:
        warn(note, quiet)
    if quiet:
        return
    proto = result.protocol
    caption = (f"Protocol: {proto['description']}; {proto['n_rows']} gaps "
               f"({proto['n_accepted']} accepted), {proto['n_participants']} participant(s); "
               f"accepted = P > {proto['threshold']}. Paper: 30 participants, random 80/20.")
    rows = [[r["label"], _pm(r, "accuracy"), _pm(r, "precision"), _pm(r, "recall"),
             _pm(r, "f1"), _pm(r, "brier"), _pm(r, "roc_auc"), _n(r["n_test"]),
             _paper(r)] for r in metrics_rows(result.metrics)]
    render_table("Table III: gap acceptance models",
                 ["model", "accuracy", "precision", "recall", "F1", "Brier", "ROC AUC",
                  "n_test", "paper A/P/R/F1"], rows, caption=caption)
    if result.ranking:
        rrows = [[r["rank"], r["feature"], r["accuracy"], r["precision"], r["recall"], r["f1"],
                  _sd(r["f1_drop"], r["f1_drop_sd"]), _sd(r["perm_f1_drop"], r["perm_f1_drop_sd"]),
                  r["paper_f1_without"], r["paper_rank"] or "–"] for r in result.ranking]
        render_table("Table IV: SVM feature ranking (feature removed)",
                     ["rank", "feature removed", "accuracy", "precision", "recall", "F1",
                      "F1 drop", "perm. F1 drop", "paper F1", "paper rank"], rrows,
                     caption=f"Drop-column: SVM refitted without the feature; {caption}")
    svm = ", ".join(f"{k}={v}" for k, v in sorted(result.svm_params.items()))
    console.print(f"saved {result.out_dir / 'gap_model.skops'} (SVM {svm}); "
                  f"outputs: {', '.join(result.files)}", highlight=False, soft_wrap=True)


def _pm(row: dict[str, Any], key: str) -> str:
    v, sd = row[key], row.get(f"{key}_sd")
    return _sd(v, sd)


def _sd(v: float, sd: float | None) -> str:
    if v is None or math.isnan(v):
        return "–"
    if sd is None or math.isnan(sd):
        return f"{v:.3f}"
    return f"{v:.3f} ± {sd:.3f}"


def _n(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:.1f}"


def _paper(row: dict[str, Any]) -> str:
    if math.isnan(row["paper_f1"]):
        return "–"
    return "/".join(f"{row[f'paper_{k}']:.2f}" for k in ("accuracy", "precision", "recall", "f1"))
