"""The report's gap-model section: Table III (an overview, then one table per training
folder), Table IV and the reliability diagrams, the paper's values beside ours."""

from __future__ import annotations

from pedcli.report import paper_values as paper
from pedcli.report.blocks import Block, Figure, Section, Table, Text
from pedcli.report.cells import (
    count_cell,
    fmt,
    mean_sd,
    not_produced,
    ordered_columns,
    protocol_text,
    value_cell,
)
from pedcli.report.collect import ResultDir
from pedcli.results import (
    ClassifierMetrics,
    FeatureRanking,
)

METRICS = ("accuracy", "precision", "recall", "f1")


def classifier_section(dirs: list[ResultDir]) -> Section:
    sec = Section("Gap acceptance models (Table III)")
    found = [d for d in dirs if d.has("classifier_metrics.json")]
    if not found:
        sec.blocks.append(not_produced("Table III", "classifier_metrics.json"))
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
                row += [mean_sd(vals, m), fmt(paper.TABLE_III.get(name, {}).get(m))]
            row += [value_cell(vals, "brier"), value_cell(vals, "roc_auc"),
                    count_cell(vals.get("n_test"))]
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
        sec.blocks.append(not_produced("Table IV", "feature_ranking.json"))
    for d in ranking:
        sec.blocks.append(_ranking_table(d))
    reli = [d for d in dirs if d.has("reliability_diagram.png")]
    if not reli:
        sec.blocks.append(not_produced("Reliability diagram", "reliability_diagram.png"))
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
                     wait, *(mean_sd(result.models.get(m, {}), "f1") for m in OVERVIEW_MODELS),
                     mean_sd(result.models.get("svm", {}), "accuracy")])
    return Table(
        title="Table III at a glance (F1, mean ± sd over the test parts)",
        columns=["folder", "gaps", "protocol", "wait time",
                 *(f"{m} F1" for m in OVERVIEW_MODELS), "svm accuracy"],
        rows=rows, protocol="each row's protocol as written in its classifier_metrics.json",
        note=(f"SVM labels: {'; '.join(sorted(rules))}. " if rules else "")
        + f"paper: svm {fmt(paper.TABLE_III.get('svm', {}).get('f1'))}, logreg "
        f"{fmt(paper.TABLE_III.get('logreg', {}).get('f1'))}, cpd "
        f"{fmt(paper.TABLE_III.get('cpd', {}).get('f1'))} ({paper.TABLE_III_PROTOCOL}).")


def _ranking_table(d: ResultDir) -> Block:
    result = d.result(FeatureRanking)
    rows = result.features
    if not rows:
        return Text(f"*{d.files['feature_ranking.json']}: no ranking rows found.*")
    # the paper's values are added below, once
    cols = [c for c in ordered_columns(rows, ["rank", "feature"]) if not c.startswith("paper_")]
    paper_order = list(paper.TABLE_IV)
    out = []
    for r in rows:
        key = str(r["feature"])
        p = paper.TABLE_IV.get(key, {})
        cells = [value_cell(r, c) for c in cols]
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

