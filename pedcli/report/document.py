"""The report's content: sections of tables, figures and text, built from result files.

Nothing here computes a result: every number comes from a stage's result file or, marked as
such, from the paper (:mod:`pedcli.report.paper_values`). A missing piece is said to be
"not produced".
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pedcli.compare.result import ComparisonResult
from pedcli.provenance import library_versions
from pedcli.report import paper_values as paper
from pedcli.report.collect import InputFile, ResultDir
from pedcli.results import (
    ClassifierMetrics,
    DutBreakdown,
    FeatureRanking,
    FeaturesReport,
    IngestReport,
    TrajectoryMetrics,
    TrajectoryMetricsByState,
)

Cell = str


@dataclass
class Table:
    """A table of formatted cells; ``protocol`` says how its numbers were obtained."""

    title: str
    columns: list[str]
    rows: list[list[Cell]]
    protocol: str = ""
    note: str = ""


@dataclass
class Figure:
    """A PNG figure produced by a stage."""

    title: str
    path: Path
    caption: str
    protocol: str = ""


@dataclass
class Text:
    text: str


Block = Table | Figure | Text


@dataclass
class Section:
    title: str
    blocks: list[Block] = field(default_factory=list)


@dataclass
class Document:
    title: str
    intro: list[str]
    sections: list[Section]


# --------------------------------------------------------------------------- formatting


def _count(v: Any) -> Cell:
    """A count, or a mean count over test parts (187.8 gaps per fold): at most one decimal."""
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.0f}" if v == round(v) else f"{v:.1f}"
    return fmt(v)


def fmt(v: Any) -> Cell:
    """A cell: 3 decimals for floats, mean ± sd for a ``{mean, sd}`` summary, the value and
    its 95 % interval for a ``{value, ci95_low, ci95_high}`` one, – for missing."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        return f"{v:.3f}" if abs(v) >= 0.001 or v == 0 else f"{v:.2e}"
    if isinstance(v, dict):
        if "mean" in v:  # pedcli's summaries: {mean, sd, ...}
            s = fmt(v["mean"])
            if v.get("sd") is not None:
                s += f" ± {fmt(v['sd'])}"
            return s
        if "value" in v:  # compare's rows: {value, ci95_low, ci95_high, ...}
            s = fmt(v["value"])
            if "ci95_low" in v and "ci95_high" in v:
                s += f" [{fmt(v['ci95_low'])}, {fmt(v['ci95_high'])}]"
            return s
        return json.dumps(v, sort_keys=True, default=str)
    if isinstance(v, list | tuple):
        return ", ".join(fmt(x) for x in v)
    return str(v)


def protocol_text(protocol: Any) -> str:
    """``{"split": "random", "seed": 1}`` -> ``split: random; seed: 1``."""
    if not protocol:
        return ""
    if not isinstance(protocol, dict):
        return _compact(protocol)
    parts = [str(protocol["description"])] if isinstance(protocol.get("description"), str) \
        else []
    skipped = 0
    for k, v in sorted(protocol.items()):
        if k == "description":
            continue
        if isinstance(v, dict) or (isinstance(v, list | tuple) and (
                len(v) > 12 or any(isinstance(x, dict | list) for x in v))):
            skipped += 1
            continue
        parts.append(f"{k}: {_compact(v)}")
    if skipped:
        parts.append(f"({skipped} more entries in the file)")
    return "; ".join(parts)


def _compact(v: Any) -> str:
    """Protocol values as written: 0.1, 10, [1, 2, 3] (not padded to 3 decimals)."""
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_compact(x) for x in v) + "]"
    return fmt(v)


def _num(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, dict) and isinstance(v.get("mean"), int | float):
        return float(v["mean"])
    return None


def _columns(rows: list[dict[str, Any]], first: list[str]) -> list[str]:
    """Column names in a stable order; ``x_sd`` columns are shown inside ``x`` (x ± sd)."""
    cols = [c for c in first if any(c in r for r in rows)]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return [c for c in cols if not (c.endswith("_sd") and c[:-3] in cols)]


def _cell(row: dict[str, Any], col: str) -> Cell:
    """``row[col]``, with ``row[col + "_sd"]`` beside it when present."""
    v = row.get(col)
    sd = row.get(f"{col}_sd")
    if sd is not None and not isinstance(v, dict) and fmt(v) != "–":
        return f"{fmt(v)} ± {fmt(sd)}"
    return fmt(v)


def _not_produced(what: str, files: str) -> Text:
    return Text(f"*{what}: not produced* (no {files} among the results given to the report).")


# --------------------------------------------------------------------------- sections

METRICS = ("accuracy", "precision", "recall", "f1")


def classifier_section(dirs: list[ResultDir]) -> Section:
    sec = Section("Gap acceptance models (Table III)")
    found = [d for d in dirs if d.has("classifier_metrics.json")]
    if not found:
        sec.blocks.append(_not_produced("Table III", "classifier_metrics.json"))
    if len(found) > 1:
        sec.blocks.append(_table_iii_overview(found))
    for d in found:
        result = d.result(ClassifierMetrics)
        models = result.models
        columns = ["model"]
        for m in METRICS:
            columns += [m, f"paper {m}"]
        columns += ["brier", "roc_auc", "n_test"]
        rows = []
        order = [m for m in ("svm", "logreg", "cpd") if m in models] + \
            sorted(m for m in models if m not in ("svm", "logreg", "cpd"))
        for name in order:
            vals = models[name]
            row: list[str] = [str(paper.MODEL_NAMES.get(name, name))]
            for m in METRICS:
                row += [_mean_sd(vals, m), fmt(paper.TABLE_III.get(name, {}).get(m))]
            row += [_cell(vals, "brier"), _cell(vals, "roc_auc"), _count(vals.get("n_test"))]
            rows.append(row)
        protocol = result.protocol
        rule = protocol.get("rule") if isinstance(protocol, dict) else None
        sec.blocks.append(Table(
            title=f"Table III — {d.label} ({d.files['classifier_metrics.json']})",
            columns=columns, rows=rows, protocol=protocol_text(protocol),
            note=(f"SVM labels: {rule}. " if rule else "")
            + f"paper: {paper.TABLE_III_PROTOCOL}. Ours: the protocol above."))
        if not rows:
            sec.blocks.append(Text(f"*{d.files['classifier_metrics.json']} lists no models.*"))
    ranking = [d for d in dirs if d.has("feature_ranking.json")]
    sec.blocks.append(Text("**Table IV — feature ranking** (the SVM refitted without each "
                           "feature; the paper's values beside)."))
    if not ranking:
        sec.blocks.append(_not_produced("Table IV", "feature_ranking.json"))
    for d in ranking:
        sec.blocks.append(_ranking_table(d))
    reli = [d for d in dirs if d.has("reliability_diagram.png")]
    if not reli:
        sec.blocks.append(_not_produced("Reliability diagram", "reliability_diagram.png"))
    for d in reli:
        proto = ""
        if d.has(ClassifierMetrics.FILE):
            proto = protocol_text(d.result(ClassifierMetrics).protocol)
        sec.blocks.append(Figure(
            title=f"Reliability diagram — {d.label}", path=d.files["reliability_diagram.png"],
            caption="Calibration of each model's probability of accepting a gap on the test "
                    "data (the paper shows none).", protocol=proto))
    return sec


OVERVIEW_MODELS = ("svm", "logreg", "cpd")


def _table_iii_overview(found: list[ResultDir]) -> Table:
    """One row per classifier folder, in the order given to ``report``: data, protocol, wait
    column and the F1 (mean ± sd) of the paper's three models."""
    rows, rules = [], set()
    for d in found:
        result = d.result(ClassifierMetrics)
        proto = result.protocol if isinstance(result.protocol, dict) else {}
        if proto.get("rule"):
            rules.add(str(proto["rule"]))
        wait = str(proto.get("wait_time_s", "–"))
        rows.append([d.label, str(proto.get("input", "–")), str(proto.get("description", "–")),
                     wait, *(_mean_sd(result.models.get(m, {}), "f1") for m in OVERVIEW_MODELS),
                     _mean_sd(result.models.get("svm", {}), "accuracy")])
    return Table(
        title="Table III at a glance (F1, mean ± sd over the test parts)",
        columns=["folder", "gaps", "protocol", "wait time",
                 *(f"{m} F1" for m in OVERVIEW_MODELS), "svm accuracy"],
        rows=rows, protocol="each row's protocol as written in its classifier_metrics.json",
        note=(f"SVM labels: {'; '.join(sorted(rules))}. " if rules else "")
        + f"paper: svm {fmt(paper.TABLE_III.get('svm', {}).get('f1'))}, logreg "
        f"{fmt(paper.TABLE_III.get('logreg', {}).get('f1'))}, cpd "
        f"{fmt(paper.TABLE_III.get('cpd', {}).get('f1'))} ({paper.TABLE_III_PROTOCOL}).")


def _mean_sd(vals: dict[str, Any], key: str) -> Cell:
    """``vals[key]``, with `` ± vals[key_sd]`` when the sd is there (several evaluations)."""
    cell = fmt(vals.get(key))
    if vals.get(f"{key}_sd") is not None:
        cell += f" ± {fmt(vals[f'{key}_sd'])}"
    return cell


def _ranking_table(d: ResultDir) -> Block:
    result = d.result(FeatureRanking)
    rows = result.features
    if not rows:
        return Text(f"*{d.files['feature_ranking.json']}: no ranking rows found.*")
    # the paper's values are added below, once
    cols = [c for c in _columns(rows, ["rank", "feature"]) if not c.startswith("paper_")]
    paper_order = list(paper.TABLE_IV)
    out = []
    for r in rows:
        key = str(r["feature"])
        p = paper.TABLE_IV.get(key, {})
        cells = [_cell(r, c) for c in cols]
        if key in paper.FEATURE_NAMES:
            cells[cols.index("feature")] = f"{paper.FEATURE_NAMES[key]} ({key})"
        cells += [fmt(p.get("f1")), fmt(p.get("accuracy")),
                  str(paper_order.index(key) + 1) if key in paper_order else "–"]
        out.append(cells)
    protocol = result.protocol
    if not protocol and d.has(ClassifierMetrics.FILE):
        protocol = d.result(ClassifierMetrics).protocol
    return Table(title=f"Table IV — {d.label} ({d.files['feature_ranking.json']})",
                 columns=[*cols, "paper F1 without", "paper accuracy without", "paper rank"],
                 rows=out, protocol=protocol_text(protocol),
                 note="paper: SVM with the feature removed, random 80/20 split, 30 VR "
                      "participants; rank 1 = most important.")


_METRIC_COLS = ("ade_m", "fde_m", "rmse_m", "min_ade_m", "min_fde_m")


def _pivot(rows: list[dict[str, Any]], keys: list[str]) -> tuple[list[str], list[list[Cell]]]:
    """Rows per (keys..., horizon), one column per metric and model: models side by side."""
    if not rows:
        return [], []
    models = sorted({str(r["model"]) for r in rows}, key=lambda m: (m != "hybrid", m))
    metrics = [m for m in _METRIC_COLS if any(r.get(m) is not None for r in rows)]
    groups: dict[tuple[Any, ...], dict[str, dict[str, Any]]] = {}
    for r in rows:
        g = (*[str(r.get(k)) for k in keys], _num(r.get("horizon_s")) or 0.0)
        groups.setdefault(g, {})[str(r["model"])] = r
    cols = [*keys, "horizon_s"] + [f"{m} {model}" for m in metrics for model in models] + \
        [f"n {model}" for model in models]
    out = []
    for g in sorted(groups):
        by_model = groups[g]
        row: list[Cell] = [*(str(x) for x in g[:-1]), _compact(g[-1])]
        row += [_cell(by_model.get(model, {}), m) for m in metrics for model in models]
        row += [fmt(by_model.get(model, {}).get("n")) for model in models]
        out.append(row)
    return cols, out


def _metrics_tables(dirs: list[ResultDir], cls: type[TrajectoryMetrics], keys: list[str],
                    title: str, note: str) -> list[Block]:
    """One pivoted table of ``cls`` (models side by side) per folder holding it."""
    found = [d for d in dirs if d.has(cls.FILE)]
    if not found:
        return [_not_produced(f"Trajectory metrics {title}", cls.FILE)]
    blocks: list[Block] = []
    for d in found:
        result = d.result(cls)
        cols, rows = _pivot(result.rows, keys)
        blocks.append(Table(title=f"Trajectory errors {title} — {d.label}", columns=cols,
                            rows=rows, protocol=protocol_text(result.protocol), note=note))
    return blocks


def trajectory_section(dirs: list[ResultDir]) -> Section:
    sec = Section("Trajectory prediction (Fig. 6)")
    sec.blocks += _metrics_tables(
        dirs, TrajectoryMetrics, [], "by horizon",
        "The paper gives these errors as a figure only (Fig. 6): no published numbers to "
        "compare. ADE/FDE/RMSE (m) of the most likely future, minADE/minFDE (m) over the "
        "sampled futures; n = prediction origins.")
    figs = [d for d in dirs if d.has("error_vs_horizon.png")]
    if not figs:
        sec.blocks.append(_not_produced("Fig. 6", "error_vs_horizon.png"))
    for d in figs:
        sec.blocks.append(Figure(
            title=f"Fig. 6 — {d.label}", path=d.files["error_vs_horizon.png"],
            caption="ADE, FDE and RMSE against the prediction horizon, hybrid model vs "
                    "constant velocity (the paper's Fig. 6).", protocol=_protocol_of(d)))
    sec.blocks += _metrics_tables(
        dirs, TrajectoryMetricsByState, ["origin_state"], "by the discrete state at the origin",
        "Beyond the paper (which reports no breakdown by state).")
    for d in [d for d in dirs if d.has("error_by_state.png")]:
        sec.blocks.append(Figure(
            title=f"Errors by state — {d.label}", path=d.files["error_by_state.png"],
            caption="Errors by the pedestrian's discrete state at the prediction origin.",
            protocol=_protocol_of(d)))
    return sec


def _protocol_of(d: ResultDir) -> str:
    if d.has(TrajectoryMetrics.FILE):
        return protocol_text(d.result(TrajectoryMetrics).protocol)
    return ""


def _pct(v: Any, scale: float = 1.0) -> Cell:
    if not isinstance(v, int | float) or not math.isfinite(v):
        return "–"
    return f"{v * scale:+.1f} %" if round(v * scale, 1) != 0 else "0.0 %"


def _signed(v: Any) -> Cell:
    """A difference in metres: +0.012 (rounded to the millimetre, signed)."""
    if not isinstance(v, int | float) or not math.isfinite(v):
        return "–"
    return f"{v:+.3f}" if round(v, 3) != 0 else "0.000"


_RW_COLS = ["ADE cv", "ADE hybrid", "ADE hybrid − cv", "FDE cv", "FDE hybrid",
            "FDE hybrid − cv", "RMSE cv", "RMSE hybrid", "RMSE hybrid − cv", "n"]


def _rw_cells(r: dict[str, Any]) -> list[Cell]:
    out: list[Cell] = []
    for k in ("ade", "fde", "rmse"):
        out += [fmt(r.get(f"{k}_cv_m")), fmt(r.get(f"{k}_hybrid_m")),
                f"{_signed(r.get(f'{k}_diff_m'))} ({_pct(r.get(f'{k}_diff_pct'))})"]
    return [*out, fmt(r.get("n"))]


def realworld_section(dirs: list[ResultDir]) -> Section | None:
    """Hybrid vs constant velocity on real recordings (``dut_breakdown.json``); None without."""
    found = [d for d in dirs if d.has(DutBreakdown.FILE)]
    if not found:
        return None
    sec = Section("Real-world validation: DUT drone clips, hybrid vs constant velocity")
    for d in found:
        sec.blocks += _realworld_blocks(d, d.result(DutBreakdown))
    return sec


def _realworld_blocks(d: ResultDir, b: DutBreakdown) -> list[Block]:
    """The real-world blocks of one ``dut_breakdown.json``: errors by horizon, the goal, the
    held-out clips, then :func:`_realworld_details`."""
    blocks: list[Block] = []
    obs = b.observed
    ep = b.evaluation_protocol or {}
    proto = "; ".join(x for x in (
        protocol_text({k: v for k, v in ep.items() if k != "scoring"}),
        str(ep["scoring"]) if ep.get("scoring") else "") if x)
    blocks.append(Text(
        "The paper's future work: validate the hybrid model on real-world data. Real drone "
        "recordings of an unsignalised campus crosswalk (DUT, Yang et al., IEEE IV 2019; "
        f"{fmt(obs.get('pedestrians'))} pedestrians, {fmt(obs.get('crossings'))} crossings, "
        f"{fmt(obs.get('crosswalk_cars'))} cars through the crosswalk, no gaze), every "
        "pedestrian tracked and predicted on its own from positions up to the origin only. "
        "Errors in metres in the crosswalk frame; difference = hybrid − constant velocity "
        "(negative: the hybrid is better)."))
    by_h = b.by_horizon or []
    if by_h:
        blocks.append(Table(
            title=f"Real world: errors by horizon — {d.label}",
            columns=["horizon_s", *_RW_COLS],
            rows=[[_compact(r["horizon_s"]), *_rw_cells(r)] for r in by_h],
            protocol=proto,
            note="Most likely future of the hybrid model (sample 0) and the "
                 "constant-velocity baseline from the same filter state."))
    else:
        blocks.append(_not_produced("Real-world errors by horizon",
                                        "by_horizon in dut_breakdown.json"))
    goal = b.goal
    if goal:
        beyond = ", ".join(f"{h} s: {'yes' if ok else 'no'}"
                           for h, ok in goal["better_beyond"].items())
        blocks.append(Text(
            f"**Goal** (on real data the hybrid is no worse than constant velocity "
            f"at {_compact(goal['at_s'])} s and better beyond; "
            f"{goal['metric']}): **{'met' if goal['met'] else 'not met'}** "
            f"— no worse at {_compact(goal['at_s'])} s: "
            f"{'yes' if goal['no_worse_at'] else 'no'}; better at {beyond or '–'}."))
    held = b.held_out or {}
    held_rows = held.get("by_horizon") or []
    if held_rows:
        hg = held["goal"]
        blocks.append(Table(
            title=f"Real world, held-out clips only: errors by horizon — {d.label}",
            columns=["horizon_s", *_RW_COLS],
            rows=[[_compact(r["horizon_s"]), *_rw_cells(r)] for r in held_rows],
            protocol=f"clips {', '.join(map(str, held['sessions']))}; a parameter "
                     f"of the automaton was chosen on "
                     f"{', '.join(map(str, held['tuning_sessions']))}; otherwise "
                     "as above",
            note=f"Goal on the held-out clips: {'met' if hg['met'] else 'not met'} "
                 f"(no worse at {_compact(hg['at_s'])} s: "
                 f"{'yes' if hg['no_worse_at'] else 'no'}; better at "
                 + ", ".join(f"{h} s: {'yes' if ok else 'no'}"
                             for h, ok in hg["better_beyond"].items()) + ")."))
    return [*blocks, *_realworld_details(d, b, proto)]


def _realworld_details(d: ResultDir, b: DutBreakdown, proto: str) -> list[Block]:
    """Errors by origin state and by predicted transition, gap-model firing, observations."""
    obs = b.observed
    blocks: list[Block] = []
    by_s = b.by_state or []
    if by_s:
        blocks.append(Table(
            title=f"Real world: errors by the discrete state at the origin — {d.label}",
            columns=["origin_state", "horizon_s", *_RW_COLS],
            rows=[[str(r.get("origin_state")), _compact(r.get("horizon_s")), *_rw_cells(r)]
                  for r in by_s], protocol=proto))
    trans = b.by_transition
    if trans:
        tp = b.protocol
        cols = ["origin_state", "sequence", "origins", "ade3_cv_m", "ade3_hybrid_m",
                "ade_cv_m", "ade_hybrid_m", "fde_cv_m", "fde_hybrid_m", "ade_diff_sum_m",
                "share_of_ade_difference"]
        blocks.append(Table(
            title=f"Real world: errors by the hybrid's predicted transitions — {d.label}",
            columns=cols,
            rows=[[_signed(r.get(c)) if c == "ade_diff_sum_m" else
                   _pct(r.get(c), 100.0) if c == "share_of_ade_difference" else
                   fmt(r.get(c)) for c in cols] for r in trans],
            protocol=protocol_text(tp),
            note="sequence: the discrete states of the hybrid's most likely future; "
                 "ade3 = ADE up to 3 s, ade/fde at the horizon. Where the sequence never "
                 "leaves the origin state the hybrid predicts exactly what constant "
                 "velocity predicts. share: of the net difference over all origins (gains "
                 "and losses of the groups partly cancel)."))
    if b.gap_model:
        blocks.append(_kv_table(f"Real world: how often the gap model fired — "
                                    f"{d.label}", b.gap_model,
                                    protocol="gap evaluations and accepting futures over "
                                             "all origins and all K + 1 futures"))
    if obs:
        blocks.append(_kv_table(f"Real world: observed behaviour (features stage) — "
                                    f"{d.label}", obs))
    return blocks

_COMPARISON_SHOWN = (
    "kl_divergence", "ks", "wasserstein_s", "walking_speed_mps", "references", "binning",
    "paper_kl", "hdv_study", "acceptance_curve", "acceptance_curve_protocol", "data_origin",
    "parameters",
    "kl_divergence_ci95", "ks_ci95", "wasserstein_s_ci95", "ks_pvalue", "kl_direction",
    "ks_note", "wasserstein_note", "protocol", "gap_sample", "walking_speed_ci95",
    "walking_speed_definition", "walking_speed_test", "walking_speed_references",
    "walking_speed_by_condition", "walking_speed_reference_note", "versions", "inputs")


def _with_ci(v: Any, ci: Any) -> Cell:
    s = fmt(v)
    if isinstance(ci, list | tuple) and len(ci) == 2 and s != "–":
        s += f" [{fmt(ci[0])}, {fmt(ci[1])}]"
    return s


def _sentence(text: str) -> str:
    """``text`` as a sentence: a capital first letter and a full stop."""
    text = text.strip().rstrip(".")
    return text[:1].upper() + text[1:] + "." if text else ""


def _gap_reference_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """Accepted gaps against each accepted-gap reference, with the paper's KL beside the
    like-for-like ones (or the text saying nothing is like for like)."""
    refs = sorted({*c.kl_divergence, *c.ks, *c.wasserstein_s})
    pk = c.paper_kl
    beside = pk["beside"]
    rows = [[ref, _with_ci(c.kl_divergence.get(ref), c.kl_divergence_ci95.get(ref)),
             _with_ci(c.ks.get(ref), c.ks_ci95.get(ref)), fmt(c.ks_pvalue.get(ref)),
             _with_ci(c.wasserstein_s.get(ref), c.wasserstein_s_ci95.get(ref)),
             fmt(paper.KL_DIVERGENCE) if ref in beside else "–"] for ref in refs]
    proto = "; ".join(x for x in (
        c.protocol, f"KL direction: {c.kl_direction}" if c.kl_direction else "",
        protocol_text(c.binning)) if x)
    notes = [n.rstrip(". ") + "." for n in (c.ks_note, c.wasserstein_note) if n]
    differs = [str(x) for x in pk["what_differs"] or [] if x]
    why_not = _sentence(str(pk["note"] or "nothing of ours is like for like with it here"))
    paper_note = (f"The paper reports KL = {paper.KL_DIVERGENCE} between its VR study and "
                  f"{paper.KL_REFERENCE}; it publishes no KS or Wasserstein values. "
                  + (f"Beside it, like for like, with what differs: {'; '.join(differs)}."
                     if beside else why_not))
    if not refs:
        return [Text(f"*{paper_note}*")]
    return [Table(title=f"Accepted gaps against each accepted-gap reference — {label}",
                  columns=["reference", "KL divergence [95% CI]", "KS statistic [95% CI]",
                           "KS p-value", "Wasserstein (s) [95% CI]", "paper KL"],
                  rows=rows, protocol=proto, note=" ".join([*notes, paper_note]))]


def _hdv_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """This study's accepted gaps against the HDV study's (none without one)."""
    hdv = c.hdv_study
    if not hdv:
        return []
    sens = [float(r["kl_divergence"]) for r in hdv["kl_sensitivity"]
            if isinstance(r.get("kl_divergence"), int | float)]
    return [Table(
        title=f"Accepted gaps: this study (P) against the HDV study (Q) — {label}",
        columns=["metric", "value [95% CI]"],
        rows=[[name, _with_ci(hdv[key], hdv[f"{key}_ci95"])] for name, key in (
            ("KL(P||Q) (nats)", "kl_divergence"),
            ("KL(Q||P) (nats)", "kl_divergence_reverse"),
            ("KS statistic", "ks_statistic"), ("Wasserstein-1 (s)", "wasserstein_s"))]
        + [["gaps [P, Q]", fmt(hdv["n_gaps"])]],
        protocol="; ".join(x for x in (
            f"P: {c.data_origin} data, Q: {hdv.get('hdv_data_origin') or 'unknown'} data",
            str(hdv.get("kl_direction") or ""), protocol_text(c.binning)) if x),
        note="Same code and gap measure for both studies; vehicles that stopped for the "
             "pedestrian left out and counted (hdv_study.gap_sample)."
             + (f" KL(P||Q) over bin widths 0.25-2 s and epsilon 1e-9-1e-3: "
                f"{fmt(min(sens))} to {fmt(max(sens))} nats." if sens else ""))]


def _acceptance_curve_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """The study's P(accept | gap) against each logit reference."""
    curves = c.acceptance_curve
    st = curves["study"]
    beyond = "" if st.get("p50_within_gap_size_range", True) else \
        " (p50 beyond the study's gaps: extrapolated)"
    rows = [["this study (logit fit)" + beyond,
             _with_ci(st["p50_gap_s"], st.get("p50_gap_s_ci95")), "–"]]
    rows += [[name, fmt(e["p50_gap_s"]), _with_ci(e.get("max_abs_dp"), e.get("max_abs_dp_ci95"))]
             for name, e in sorted(curves.items()) if name != "study"]
    return [Table(title=f"P(accept | gap size): this study against logit references — {label}",
                  columns=["curve", "p50 gap (s) [95% CI]", "max |dP| [95% CI]"], rows=rows,
                  protocol=c.acceptance_curve_protocol)]


def _walking_speed_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """Sidewalk and crossing speeds beside the paper's, and the tests and references."""
    speed, sci = c.walking_speed_mps, c.walking_speed_ci95
    pv = paper.WALKING_SPEED_MPS
    blocks: list[Block] = [Table(
        title=f"Walking speed (m/s) — {label}",
        columns=["where", "ours (mean) [95% CI]", "ours (sd)", "paper VR", "paper real world"],
        rows=[["sidewalk", _with_ci(speed["sidewalk"], sci["sidewalk"]),
               fmt(speed["sidewalk_sd"]), fmt(pv["vr_sidewalk"]), fmt(pv["real_sidewalk"])],
              ["crossing", _with_ci(speed["crossing"], sci["crossing"]),
               fmt(speed["crossing_sd"]), fmt(pv["vr_crossing"]), fmt(pv["real_crossing"])]],
        protocol=f"{fmt(speed['n_crossings'])} crossings of "
                 f"{fmt(speed['n_participants'])} participants"
                 + (f"; {c.walking_speed_definition}" if c.walking_speed_definition else ""),
        note="paper: section V-C (VR study; real world after its reference [33]).")]
    for value, title in (
            (c.walking_speed_test, "Crossing faster than sidewalk? (paired test over "
             "participants)"),
            (c.walking_speed_reference_note, "Real-world sidewalk speed: the paper's text and "
             "the authors' plot"),
            (c.walking_speed_references, "Walking speed against each reference"),
            (c.walking_speed_by_condition, "Walking speed by condition")):
        if value:
            blocks.append(_kv_table(f"{title} — {label}", value))
    return blocks


def _reference_provenance(label: str, c: ComparisonResult) -> list[Block]:
    """The provenance of each reference curve."""
    if not c.references:
        return []
    wanted = ["name", "kind", "citation", "obtained", "measure", "units", "file", "sha256"]
    cols = [k for k in wanted if any(k in r for r in c.references)]
    return [Table(title=f"Reference curves (provenance; the rest is in comparison.json) — "
                        f"{label}",
                  columns=cols, rows=[[fmt(r.get(k)) for k in cols] for r in c.references])]


def _comparison_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """Every table of one comparison.json."""
    extra = {k: v for k, v in c.to_dict().items() if k not in _COMPARISON_SHOWN}
    return [*_gap_reference_blocks(label, c), *_hdv_blocks(label, c),
            *_acceptance_curve_blocks(label, c),
            _kv_table(f"Accepted-gap sample — {label}", c.gap_sample),
            *_walking_speed_blocks(label, c),
            *([_kv_table(f"Further comparison results — {label}", extra)] if extra else []),
            *_reference_provenance(label, c)]


def comparison_section(dirs: list[ResultDir]) -> Section:
    """Crossing behaviour against the references and the HDV study (comparison.json) and
    the compare stage's figures."""
    sec = Section("Crossing behaviour vs human-driven vehicles (Fig. 5, KL divergence)")
    found = [d for d in dirs if d.has(ComparisonResult.FILE)]
    if not found:
        sec.blocks.append(_not_produced("Comparison with HDV references", "comparison.json"))
    for d in found:
        sec.blocks += _comparison_blocks(d.label, d.result(ComparisonResult))
    for name, title, caption in (
            ("gap_cdf.png", "Fig. 5a", "Cumulative distribution of accepted gaps, ours "
             "against the HDV study and each accepted-gap reference (the paper's Fig. 5a)."),
            ("acceptance_curve.png", "P(accept | gap)", "The logit fitted to this study's "
             "evaluated gaps with its 95% band, against each logit reference."),
            ("walking_speed.png", "Fig. 5b", "Sidewalk and crossing walking speeds against the "
             "references (the paper's Fig. 5b).")):
        figs = [d for d in dirs if d.has(name)]
        if not figs:
            sec.blocks.append(_not_produced(title, name))
        for d in figs:
            proto = protocol_text(d.result(ComparisonResult).binning) \
                if d.has(ComparisonResult.FILE) and name == "gap_cdf.png" else ""
            sec.blocks.append(Figure(title=f"{title} — {d.label}", path=d.files[name],
                                     caption=caption, protocol=proto))
    return sec


def _flatten(obj: Any, prefix: str = "", depth: int = 3) -> list[tuple[str, Any]]:
    if isinstance(obj, dict) and depth > 0:
        out: list[tuple[str, Any]] = []
        for k in sorted(obj, key=str):
            out += _flatten(obj[k], f"{prefix}{k}.", depth - 1)
        return out
    return [(prefix.rstrip("."), obj)]


def _kv_table(title: str, obj: Any, limit: int = 60, protocol: str = "") -> Table:
    items = _flatten(obj)
    rows = [[k, fmt(v)] for k, v in items[:limit]]
    note = f"{len(items) - limit} more entries in the file." if len(items) > limit else ""
    return Table(title=title, columns=["key", "value"], rows=rows, note=note, protocol=protocol)


# features_report.json's per-session counts shown in the report, in this order
_SESSION_COLUMNS = (("condition", "condition"), ("pedestrians", "pedestrians"),
                    ("pedestrian_samples", "samples"), ("crossings", "crossings"),
                    ("gaps_evaluated", "gaps evaluated"),
                    ("gaps_evaluated_at_zone_entry", "at zone entry"),
                    ("gaps_accepted", "accepted"), ("gaze_missing", "no gaze"))


def _features_table(d: ResultDir) -> Table:
    """The features report of ``d``: one row per session and a total row."""
    report = d.result(FeaturesReport)
    rows = [[s["session_id"], *(fmt(s.get(k)) for k, _ in _SESSION_COLUMNS)]
            for s in report.sessions]
    rows.append(["total", "", *(fmt(report.totals.get(k)) for k, _ in _SESSION_COLUMNS[1:-1]),
                 str(len(report.sessions_without_gaze))])
    origin = report.origin()
    note = (f"{len(report.sessions)} session(s), {origin} data; every count per session in "
            f"{d.files[FeaturesReport.FILE]}.")
    return Table(title=f"Features report — {d.label}",
                 columns=["session", *(label for _, label in _SESSION_COLUMNS)], rows=rows,
                 note=note, protocol="; ".join(f"{k}: {v}" for k, v in report.protocol.items()))


INGEST_STREAMS = ("pedestrians", "vehicles", "gaze")  # samples kept, one column each


def _ingest_table(d: ResultDir) -> Table:
    """The ingest report of ``d``: samples kept per stream, repaired and rejected records and
    warnings, one row per session and a total row."""
    report = d.result(IngestReport)

    def kept(streams: dict[str, Any], name: str) -> Cell:
        return fmt(streams.get(name, {}).get("kept"))

    rows = [[s["session_id"], s["source_format"], *(kept(s["streams"], n) for n in INGEST_STREAMS),
             fmt(s["repaired_records"]), fmt(s["rejected_records"]), str(len(s["warnings"]))]
            for s in report.sessions]
    rows.append(["total", "", *(kept(report.totals, n) for n in INGEST_STREAMS),
                 fmt(report.repaired_records), fmt(report.rejected_records),
                 str(len(report.warnings))])
    params = report.parameters
    warned = "; ".join(report.warnings[:3]) + (
        f" (and {len(report.warnings) - 3} more)" if len(report.warnings) > 3 else "")
    return Table(
        title=f"Ingest report — {d.label}",
        columns=["session", "format", *(f"{n} kept" for n in INGEST_STREAMS), "repaired",
                 "rejected", "warnings"], rows=rows,
        protocol=f"inputs: {_compact(params['inputs'])}; strict: {fmt(params['strict'])}; "
                 f"frame: {report.frame}",
        note=f"{report.session_count} session(s), pedcli {report.pedcli_version}; samples "
             f"kept per stream; every count per stream in {d.files[IngestReport.FILE]}."
             + (f" Warnings: {warned}" if warned else ""))


def data_section(dirs: list[ResultDir]) -> Section:
    sec = Section("Data")
    found = [d for d in dirs if d.has(IngestReport.FILE)]
    if not found:
        sec.blocks.append(_not_produced("Ingest report", IngestReport.FILE))
    sec.blocks.extend(_ingest_table(d) for d in found)
    found = [d for d in dirs if d.has(FeaturesReport.FILE)]
    if not found:
        sec.blocks.append(_not_produced("Features report", FeaturesReport.FILE))
    sec.blocks.extend(_features_table(d) for d in found)
    return sec


def provenance_section(dirs: list[ResultDir], inputs: list[InputFile]) -> Section:
    sec = Section("Provenance: inputs, parameters, seeds, versions")
    sec.blocks.append(Table(
        title="Files this report read", columns=["file", "sha256", "bytes"],
        rows=[[f.path, f.sha256, str(f.size_bytes)] for f in inputs]))
    params = [d for d in dirs if d.has("params.json")]
    if not params:
        sec.blocks.append(_not_produced("Stage parameters", "params.json"))
    for d in params:
        sec.blocks.append(_kv_table(f"Parameters of {d.label} ({d.files['params.json']})",
                                    d.json("params.json")))
    sec.blocks.append(Table(title="Versions (of the run that wrote this report)",
                            columns=["package", "version"],
                            rows=[[k, v] for k, v in sorted(library_versions().items())]))
    return sec


def build_document(dirs: list[ResultDir], inputs: list[InputFile], version: str) -> Document:
    """The whole report; every section present, with "not produced" where a piece is missing."""
    intro = [
        f"Written by pedcli {version} from {len(inputs)} result files in {len(dirs)} folders. "
        "Every number below is read from those files; values marked *paper* are the "
        f"published ones ({paper.CITATION}), shown beside ours where the paper gives them.",
        "Each table and figure names its folder and its data: *real* (recorded: said by the "
        "folder's own files or given with --real) or *simulated* (a check of the pipeline, "
        "not evidence: simulator truth in the files or given with --simulated); a folder "
        "with neither label was not said to be either.",
    ]
    realworld = realworld_section(dirs)  # only for reports on real recordings
    return Document(title="pedcli report", intro=intro, sections=[
        classifier_section(dirs), trajectory_section(dirs),
        *([realworld] if realworld is not None else []), comparison_section(dirs),
        data_section(dirs), provenance_section(dirs, inputs)])
