"""The ``train`` stage: evaluate the gap-acceptance models, rank the features, save the SVM.

Outputs in ``out_dir`` (staged and moved in only when everything succeeded):

- ``classifier_metrics.json`` / ``.csv`` / ``.md``: Table III, every model's accuracy,
  precision, recall, F1, Brier score, ROC AUC and n_test under the protocol (mean and, with
  several evaluations, sd), the paper's values beside.
- ``feature_ranking.json`` / ``.csv``: Table IV (see :mod:`pedcli.gapmodel.ranking`).
- ``reliability_diagram.png``: calibration of every model's probabilities.
- ``gap_model.skops``: the SVM tuned and fitted on all gaps after the evaluation
  (:class:`pedcli.gapmodel.bundle.GapModelBundle`); not with ``save_model=False``
  (``--no-model``), which neither tunes nor fits the SVM on all gaps (the protocol's
  ``svm_params_final`` and ``svm_threshold_final`` are null): Table III and IV and the
  figure are the same.
- ``params.json``: the stage parameters, input file and hash, library versions.
"""

from __future__ import annotations

import math
import re
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

from pedcli import __version__
from pedcli.gapmodel.bundle import GapModelBundle, save_bundle
from pedcli.gapmodel.calibration import render_reliability
from pedcli.gapmodel.cpd import CPD_BINS
from pedcli.gapmodel.dataset import GapsData, feature_summary, load_gaps
from pedcli.gapmodel.metrics import METRICS, aggregate
from pedcli.gapmodel.models import MODEL_LABELS, MODEL_RULES, PAPER_TABLE_III, parse_models
from pedcli.gapmodel.protocols import (
    CALIBRATION_FOLDS,
    GROUPED_BY,
    INNER_FOLDS,
    FittedModel,
    Protocol,
    folds_made,
    make_splits,
)
from pedcli.gapmodel.ranking import PAPER_FULL_F1, feature_ranking
from pedcli.gapmodel.svm import SVC_GRID, SVM_PREPROCESSING, THRESHOLD_RULE, threshold_proba
from pedcli.gapmodel.tasks import Evaluation, EvaluationJob, evaluate
from pedcli.io.atomic import atomic_outputs, write_bytes_atomic, write_text_atomic
from pedcli.io.files import check_unchanged, fingerprint
from pedcli.io.jsonio import write_json
from pedcli.io.outdir import check_out
from pedcli.parallel import SideProcess, TaskPool
from pedcli.provenance import file_sha256, library_versions
from pedcli.results import ClassifierMetrics, FeatureRanking
from pedcli.tables import GAP_FEATURES, GAPS

OnStep = Callable[[int, int, str], None]  # (done, total, description)


@dataclass
class TrainResult:
    """What ``train`` produced (also written to ``out_dir``)."""

    out_dir: Path
    protocol: dict[str, Any]
    metrics: dict[str, dict[str, float]]
    ranking: list[dict[str, Any]]
    svm_params: dict[str, Any]
    bundle: GapModelBundle | None  # None: no model file (``save_model=False``)
    warnings: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class TrainConfig:
    """What ``train`` is asked to do (the CLI's options by name), checked by :meth:`check`.

    ``gaps``: a gaps table (CSV or Parquet, or a folder holding ``gaps.parquet``); ``out_dir``
    the output folder. ``models``: comma list or list (None: all); the SVM is always
    evaluated (the saved and ranked model). ``features``: the feature columns (None: Table
    II). ``svm_grid`` replaces :data:`pedcli.gapmodel.svm.SVC_GRID` (SVC parameter names);
    ``causal_wait`` uses the wait at the gap start instead of the released table's (see
    :func:`load_gaps`); ``workers`` / ``dask_address`` run the tasks on that many processes
    or a Dask scheduler (:mod:`pedcli.gapmodel.tasks`): the same outputs as 1.
    ``save_model`` False: no ``gap_model.skops`` and no final SVM (neither tuned nor fitted).
    """

    gaps: str | Path
    out_dir: str | Path
    split: str = "random"
    seed: int = 0
    test_size: float = 0.2
    repeats: int = 1
    folds: int = 5
    models: str | list[str] | None = None
    features: list[str] | None = None
    rank_features: bool = True
    svm_grid: dict[str, list[Any]] | None = None
    causal_wait: bool = False
    workers: int = 1
    dask_address: str | None = None
    save_model: bool = True

    @property
    def protocol(self) -> Protocol:
        return Protocol(split=self.split, seed=self.seed, test_size=self.test_size,
                        repeats=self.repeats, folds=self.folds)

    @property
    def grid(self) -> dict[str, list[Any]]:
        return self.svm_grid if self.svm_grid is not None else SVC_GRID

    def check(self) -> list[str]:
        """Raise ``ParameterError`` on a bad option; the model names to evaluate (svm first
        if it was left out)."""
        self.protocol.check()  # workers: checked by the stage's TaskPool
        names = parse_models(self.models)
        return names if "svm" in names else ["svm", *names]


def train(config: TrainConfig, on_step: OnStep | None = None,
          side: SideProcess | None = None) -> TrainResult:
    """Evaluate the models of ``config`` on its gaps table under its protocol; write
    ``config.out_dir``. ``on_step(done, total, description)`` reports progress. ``side``:
    a process (:class:`pedcli.parallel.SideProcess`) that renders the reliability diagram
    and writes ``gap_model.skops`` while the workers compute (it needs matplotlib, skops and
    this module's imports); without it these steps run in this process. The bytes are the
    same."""
    names = config.check()
    check_out(config.out_dir, "train", inputs=[config.gaps])
    # worker processes start now, while this process reads the table and makes the splits
    with TaskPool(config.workers, config.dask_address, side=side) as pool:
        return _train(config, names, pool, on_step)


def _train(config: TrainConfig, names: list[str], pool: TaskPool,
           on_step: OnStep | None) -> TrainResult:
    protocol, grid = config.protocol, config.grid
    notes: list[str] = []
    if "svm" not in parse_models(config.models):
        notes.append("svm added to --models: the saved model and the feature ranking use it")
    # the version read is the version hashed: fingerprinted before the read, hashed right
    # after it (a table replaced later does not matter: the model is trained on this one)
    read = fingerprint(_gaps_files(config.gaps))
    data = load_gaps(config.gaps, config.features, causal_wait=config.causal_wait)
    sha256 = file_sha256(data.path)
    check_unchanged(read)
    notes.extend(data.id_notes)
    notes.extend(_data_notes(data))
    groups = data.split_groups(protocol.split)
    splits = make_splits(data.y, groups, protocol)
    do_rank = config.rank_features and len(data.feature_names) >= 2
    step = _progress(on_step, len(splits) * len(names)
                     + (len(splits) * len(data.feature_names) if do_rank else 0)
                     + int(config.save_model))
    # Single-threaded BLAS/OpenMP: the fits are many and small, and thread pools spinning on a
    # busy machine made them 20-40x slower (scipy's L-BFGS in Platt scaling, boosting).
    with threadpool_limits(limits=1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        job = EvaluationJob(data.features, data.y, groups, tuple(splits), tuple(names), grid,
                            protocol.seed, do_rank, model=config.save_model)
        figure: list[Any] = []  # rendered while the workers run the ranking's refits
        caption = _caption({"description": protocol.describe(folds_made(splits)),
                            "n_rows": data.n_rows,
                            "n_accepted": data.n_accepted,
                            "n_participants": len(data.participants),
                            "rule": MODEL_RULES["svm"], "n_evaluations": len(splits),
                            "wait_time_s": data.wait_column})
        writers = partial(_import_writers, config.save_model)
        ev = evaluate(pool, job, step,
                      while_waiting=writers if pool.parallel and not pool.side else None,
                      on_evaluated=lambda pooled: figure.append(pool.submit_side(
                          render_reliability, {n: (np.concatenate(y), np.concatenate(p))
                                               for n, (y, p) in pooled.items()}, caption)))
    notes.extend(ev.notes)
    notes.extend(_summarise_warnings(
        [(w.category.__name__, str(w.message)) for w in caught] + ev.caught,
        list(data.feature_names)))
    ranking: list[dict[str, Any]] = []
    if do_rank and ev.permutation is not None:
        ranking = feature_ranking(data.feature_names, ev.metrics["svm"], ev.drops,
                                  ev.permutation)
    metrics = {n: aggregate(ev.metrics[n]) for n in names}
    proto = _protocol_dict(protocol, data, splits, names, ev, grid)
    bundle = _make_bundle(ev.final, data, proto, notes) if ev.final is not None else None
    files = _write_outputs(Path(config.out_dir), proto, metrics, ev, ranking,
                           _params(config, data, sha256, names, notes), figure[0],
                           None if bundle is None else
                           lambda path: pool.submit_side(save_bundle, bundle, path))
    return TrainResult(out_dir=Path(config.out_dir), protocol=proto, metrics=metrics,
                       ranking=ranking,
                       svm_params=dict(ev.final.params) if ev.final is not None else {},
                       bundle=bundle,
                       warnings=_dedupe(notes), files=files)


def _progress(on_step: OnStep | None, total: int) -> Callable[[str], None]:
    """A ``step(description)`` counting up to ``total`` and reporting to ``on_step``."""
    done = 0

    def step(desc: str) -> None:
        nonlocal done
        done += 1
        if on_step is not None:
            on_step(done, total, desc)
    return step


def _import_writers(model: bool = True) -> None:
    """Import the output writers' libraries (matplotlib, skops: ~2 s; skops only for a
    ``model`` file) while worker processes compute, instead of after them (a pool without a
    side process: on Dask)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    if model:
        import skops.io  # noqa: F401


def _write_outputs(out: Path, proto: dict[str, Any], metrics: dict[str, dict[str, float]],
                   ev: Evaluation, ranking: list[dict[str, Any]], params: dict[str, Any],
                   figure: Any, save_model: Callable[[Path], Any] | None) -> list[str]:
    """Write every output file into ``out`` atomically; the names written. ``figure``: the
    future of the reliability diagram's PNG bytes; ``save_model(path)`` starts writing the
    model file (a future; None: no model file). (8 parameters: the stage's results, each its
    own file.)"""
    files: list[str] = []
    with atomic_outputs(out, "train") as stage:
        saved = save_model(stage / "gap_model.skops") if save_model is not None else None
        files += _write_metrics(stage, proto, metrics, ev.metrics)
        if ranking:
            files += _write_ranking(stage, proto, ranking, metrics["svm"])
        write_bytes_atomic(stage / "reliability_diagram.png", figure.result())
        files.append("reliability_diagram.png")
        if saved is not None:
            saved.result()
            files.append("gap_model.skops")
            # the model's hash beside it (save_bundle's bytes are deterministic): predict
            # warns when the model in the folder is not the one this run wrote
            params = {**params, "model_sha256": file_sha256(stage / "gap_model.skops")}
        write_json(stage / "params.json", params)
        files.append("params.json")
    return files


def _data_notes(data: GapsData) -> list[str]:
    """What the table made the stage do or warn about (NaNs, copies, uncomputable features)."""
    notes = [f"{n} of {data.n_rows} gaps have no {col}: imputed with the training median "
             "inside each pipeline" for col, n in data.nan_counts.items()]
    if data.n_duplicates:
        notes.append(f"{data.n_duplicates} of {data.n_rows} gaps repeat an earlier row exactly "
                     "(duplicated rows): the copies of a gap are kept on one side of every "
                     "split and of the inner folds")
    extra = [f for f in data.feature_names if f not in GAP_FEATURES]
    if extra:
        notes.append(f"feature(s) {', '.join(extra)} are not Table II features: `pedcli "
                     "predict` cannot compute them and refuses this model")
    return notes


def _protocol_dict(protocol: Protocol, data: GapsData, splits: list[Any], names: list[str],
                   ev: Evaluation, grid: dict[str, list[Any]]) -> dict[str, Any]:
    svm_fits = ev.svm_fits
    grouped = protocol.split != "random"
    inner = (f"StratifiedGroupKFold by {GROUPED_BY[protocol.split]}" if grouped
             else "StratifiedKFold")
    d: dict[str, Any] = {
        "split": protocol.split,
        "description": protocol.describe(folds_made(splits)),
        "seed": protocol.seed,
        "repeats": protocol.repeats,
        "n_evaluations": len(splits),
        "aggregation": ("mean and sd over the random test parts" if not grouped
                        else f"mean and sd over the {protocol.split} folds"),
        "features": list(data.feature_names),
        "wait_time_s": data.wait_column,
        "label": "accepted",
        "rule": MODEL_RULES["svm"],
        "threshold_rule": THRESHOLD_RULE,
        "rules": {n: MODEL_RULES[n] for n in names},
        "models": names,
        "n_rows": data.n_rows,
        "n_accepted": data.n_accepted,
        "n_participants": len(data.participants),
        "n_duplicated_rows": data.n_duplicates,
        "inner_cv": (f"grid search (F1 of the decision sign; GridSearchCV's ranking) on the "
                     "training part, "
                     f"{inner}({INNER_FOLDS}, fewer on small parts); threshold from the "
                     "out-of-fold decision values of the same folds"),
        "svm_preprocessing": SVM_PREPROCESSING,
        "calibration": f"CalibratedClassifierCV(method=sigmoid, cv={CALIBRATION_FOLDS}, "
                       "ensemble=False)",
        "svm_grid": grid,
        "svm_kernel": "poly, degree 3, coef0 1",
        "cpd_bins": [{"observation": o, "bin": w, "last_bin_at": hi} for o, w, hi in CPD_BINS],
        "svm_params_per_evaluation": [f.params for f in svm_fits],
        "svm_threshold_per_evaluation": [f.svm.threshold if f.svm else 0.0 for f in svm_fits],
        "svm_params_final": ev.final.params if ev.final is not None else None,
        "svm_threshold_final": ev.final_threshold,
        "input": str(data.path),
    }
    if grouped:
        groups = data.split_groups(protocol.split)
        d["folds"] = min(protocol.folds, len(set(groups.tolist())) if groups is not None else 0)
        d["grouped_by"] = GROUPED_BY[protocol.split]
    else:
        d["test_size"] = protocol.test_size
        d["stratified"] = True
        if data.n_duplicates:
            d["grouped_by"] = "duplicated rows (copies of a gap stay together)"
    return d


def _make_bundle(final: FittedModel, data: GapsData, proto: dict[str, Any],
                 notes: list[str]) -> GapModelBundle:
    rate = loc = v_mean = v_sd = None
    summary: dict[str, Any] = {
        "n_rows": data.n_rows, "n_accepted": data.n_accepted,
        "participants": data.participants, "features": feature_summary(data),
        "svm_params": dict(final.params),
        "t_cross": None, "v_start": None,
    }
    d = data.crossing_delays_s
    if d is not None:
        neg = int((d < 0).sum())
        d = d[d >= 0]
        if neg:
            notes.append(f"{neg} negative crossing_delay_s value(s) left out of the t_cross fit")
        if d.size >= 2 and d.mean() > 0:
            loc = 0.0
            rate = float(1.0 / d.mean())  # maximum-likelihood exponential rate, loc fixed at 0
            summary["t_cross"] = {"n": int(d.size), "source": data.crossing_delay_source,
                                  "mean_s": float(d.mean()),
                                  "median_s": float(np.median(d)), "fit": "expon(loc=0) MLE"}
    sp = data.start_speeds_mps
    if sp is not None and sp.size >= 2:
        v_mean, v_sd = float(sp.mean()), float(sp.std(ddof=1))
        summary["v_start"] = {"n": int(sp.size), "source": data.start_speed_source,
                              "fit": "normal (mean, sd ddof=1)"}
    if summary["t_cross"] is None:
        notes.append("no crossing_delay_s (or on_road_offset_s) in the gaps table: the model "
                     "has no t_cross distribution")
    if summary["v_start"] is None:
        notes.append("no start speeds (crossings.parquet beside the gaps table or a "
                     "start_speed_mps column): the model has no v_start distribution")
    thr = final.svm.threshold if final.svm is not None else 0.0
    p_thr = threshold_proba(final.estimator, thr)
    if p_thr is None:
        notes.append("final model: its Platt sigmoid does not increase with the decision value "
                     "(too few or inseparable gaps): the saved model accepts at P >= 0.5")
        p_thr = 0.5
    return GapModelBundle(
        pipeline=final.estimator, feature_names=list(data.feature_names), protocol=proto,
        decision_threshold=thr, accept_proba_threshold=p_thr,
        training_summary=summary, pedcli_version=__version__, t_cross_rate_per_s=rate,
        t_cross_loc_s=loc, v_start_mean_mps=v_mean, v_start_sd_mps=v_sd,
        library_versions=library_versions())


def _caption(proto: dict[str, Any]) -> str:
    return (f"Protocol: {proto['description']}; {proto['n_rows']} gaps "
            f"({proto['n_accepted']} accepted), {proto['n_participants']} participant(s); "
            f"wait: {proto['wait_time_s']}; "
            f"SVM: {proto['rule']}; mean over {proto['n_evaluations']} "
            f"evaluation(s){' ± sd' if proto['n_evaluations'] > 1 else ''}.")


def metrics_rows(metrics: dict[str, dict[str, float]]) -> list[dict[str, Any]]:
    """One row per model: label, metrics (+ sd), n_test, the paper's Table III values."""
    rows = []
    for name, m in metrics.items():
        row: dict[str, Any] = {"model": name, "label": MODEL_LABELS.get(name, name)}
        for k in METRICS:
            row[k] = m[k]
            if f"{k}_sd" in m:
                row[f"{k}_sd"] = m[f"{k}_sd"]
        row["n_test"] = m["n_test"]
        row["n_evaluations"] = m["n_evaluations"]
        paper = PAPER_TABLE_III.get(name, {})
        for k in ("accuracy", "precision", "recall", "f1"):
            row[f"paper_{k}"] = paper.get(k, math.nan)
        rows.append(row)
    return rows


def _write_metrics(stage: Path, proto: dict[str, Any], metrics: dict[str, dict[str, float]],
                   per_model: dict[str, list[dict[str, float]]]) -> list[str]:
    ClassifierMetrics(protocol=proto, models=metrics, extra={
        "per_evaluation": per_model,
        "paper_table_iii": {**PAPER_TABLE_III, "protocol": "30 participants, random 80/20"},
    }).save(stage)
    rows = metrics_rows(metrics)
    df = pd.DataFrame(rows)
    df.insert(0, "protocol", proto["description"])
    write_text_atomic(stage / "classifier_metrics.csv", df.to_csv(index=False))
    write_text_atomic(stage / "classifier_metrics.md", _markdown_table_iii(rows, proto))
    return ["classifier_metrics.json", "classifier_metrics.csv", "classifier_metrics.md"]


def _pm(row: dict[str, Any], k: str) -> str:
    v = row[k]
    sd = row.get(f"{k}_sd")
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.2f} ± {sd:.2f}" if sd is not None and not math.isnan(sd) else f"{v:.2f}"


def _markdown_table_iii(rows: list[dict[str, Any]], proto: dict[str, Any]) -> str:
    lines = ["# Comparison of gap acceptance models (Table III)", "",
             _caption(proto), "",
             "| Model | Accuracy | Precision | Recall | F1-Score | Brier | ROC AUC "
             "| paper Acc / Prec / Rec / F1 |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = (" / ".join(f"{r[f'paper_{k}']:.2f}" for k in ("accuracy", "precision",
                                                                  "recall", "f1"))
                 if not math.isnan(r["paper_f1"]) else "–")
        lines.append(f"| {r['label']} | {_pm(r, 'accuracy')} | {_pm(r, 'precision')} | "
                     f"{_pm(r, 'recall')} | {_pm(r, 'f1')} | {_pm(r, 'brier')} | "
                     f"{_pm(r, 'roc_auc')} | {paper} |")
    lines += ["", "Paper: 30 participants, random 80/20 split (Jayaraman et al. 2020, "
              "Table III).", ""]
    return "\n".join(lines)


def _write_ranking(stage: Path, proto: dict[str, Any], ranking: list[dict[str, Any]],
                   svm: dict[str, float]) -> list[str]:
    FeatureRanking(protocol=proto, features=ranking, extra={
        "method": ("drop-column: SVM refitted without the feature on each training part "
                   "(hyperparameters as tuned with all features), F1 loss on the test part; "
                   "permutation: F1 loss when the feature is shuffled in the test part "
                   "(all-feature SVM)"),
        "svm_all_features": {k: svm[k] for k in ("accuracy", "precision", "recall", "f1")},
        "paper_full_f1": PAPER_FULL_F1,
    }).save(stage)
    df = pd.DataFrame(ranking)
    cols = ["rank", "feature", "accuracy", "precision", "recall", "f1", "f1_drop",
            "f1_drop_sd", "perm_f1_drop", "perm_f1_drop_sd", "perm_rank", "paper_f1_without",
            "paper_rank"]
    df = df[cols]
    df.insert(0, "protocol", proto["description"])
    write_text_atomic(stage / "feature_ranking.csv", df.to_csv(index=False))
    return ["feature_ranking.json", "feature_ranking.csv"]


def _gaps_files(gaps: str | Path) -> list[Path]:
    """The file :func:`load_gaps` reads for ``gaps`` (a table, or a folder holding
    gaps.parquet), to fingerprint before it reads it."""
    p = Path(gaps)
    return [p / f"{GAPS.name}.parquet"] if p.is_dir() else [p]


def _params(config: TrainConfig, data: GapsData, sha256: str, names: list[str],
            notes: list[str]) -> dict[str, Any]:
    protocol = config.protocol
    return {
        "stage": "train",
        "input": str(data.path),
        "input_sha256": sha256,
        "split": protocol.split, "seed": protocol.seed, "test_size": protocol.test_size,
        "repeats": protocol.repeats, "folds": protocol.folds,
        "models": names, "features": list(data.feature_names),
        "rank_features": config.rank_features,
        "causal_wait": config.causal_wait,
        # only when asked: the params.json of a run with a model file keeps its bytes
        **({} if config.save_model else {"save_model": False}),
        "versions": library_versions(),
        "notes": _dedupe(notes),
    }


_NARROW_BINS = re.compile(r"Bins whose width are too small .* in feature (\d+) are removed")


def _summarise_warnings(caught: list[tuple[str, str]], feature_names: list[str]) -> list[str]:
    """Library warnings (category, message) raised while fitting, counted once per pair;
    ``feature_names`` name the columns scikit-learn numbers."""
    counts: Counter[str] = Counter()
    for category, message in caught:
        msg = message.strip().splitlines()[0][:160]
        if msg.startswith("Solver terminated early"):  # libsvm's cap, not unscaled data
            msg = (f"libsvm stopped at its iteration cap on some SVM grid points "
                   f"({msg.split('(')[1].split(')')[0]}; the features are standardised)")
        elif (m := _NARROW_BINS.search(msg)) and int(m[1]) < len(feature_names):
            msg = (f"cpd_nb: quantile bins of {feature_names[int(m[1])]} that coincide "
                   "(many equal values, e.g. waits of 0 s) are merged into one")
        counts[f"{category}: {msg}"] += 1
    return [f"{k} (x{n})" if n > 1 else k for k, n in sorted(counts.items())]


def _dedupe(items: list[str]) -> list[str]:
    counts = Counter(items)
    return [f"{k} (x{counts[k]})" if counts[k] > 1 else k for k in dict.fromkeys(items)]
