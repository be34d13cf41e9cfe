"""The report's comparison section: accepted gaps, P(accept | gap) and walking speeds
against the references and the HDV study (Fig. 5)."""

from __future__ import annotations

from pedcli.compare.result import ComparisonResult
from pedcli.report import paper_values as paper
from pedcli.report.blocks import Block, Figure, Section, Table, Text
from pedcli.report.cells import (
    fmt,
    kv_table,
    not_produced,
    protocol_text,
    sentence,
    with_ci,
)
from pedcli.report.collect import ResultDir

_COMPARISON_SHOWN = (
    "kl_divergence", "ks", "wasserstein_s", "walking_speed_mps", "references", "binning",
    "paper_kl", "hdv_study", "acceptance_curve", "acceptance_curve_protocol", "data_origin",
    "parameters",
    "kl_divergence_ci95", "ks_ci95", "wasserstein_s_ci95", "ks_pvalue", "kl_direction",
    "ks_note", "wasserstein_note", "protocol", "gap_sample", "walking_speed_ci95",
    "walking_speed_definition", "walking_speed_test", "walking_speed_references",
    "walking_speed_by_condition", "walking_speed_reference_note", "versions", "inputs",
    "compared", "participant_unit")


def _gap_reference_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """Accepted gaps against each accepted-gap reference, with the paper's KL beside the
    like-for-like ones (or the text saying nothing is like for like)."""
    refs = sorted({*c.kl_divergence, *c.ks, *c.wasserstein_s})
    pk = c.paper_kl
    beside = pk["beside"]
    rows = [[ref, with_ci(c.kl_divergence.get(ref), c.kl_divergence_ci95.get(ref)),
             with_ci(c.ks.get(ref), c.ks_ci95.get(ref)), fmt(c.ks_pvalue.get(ref)),
             with_ci(c.wasserstein_s.get(ref), c.wasserstein_s_ci95.get(ref)),
             fmt(paper.KL_DIVERGENCE) if ref in beside else "–"] for ref in refs]
    proto = "; ".join(x for x in (
        c.protocol, f"KL direction: {c.kl_direction}" if c.kl_direction else "",
        protocol_text(c.binning)) if x)
    notes = [n.rstrip(". ") + "." for n in (c.ks_note, c.wasserstein_note) if n]
    differs = [str(x) for x in pk["what_differs"] or [] if x]
    why_not = sentence(str(pk["note"] or "nothing of ours is like for like with it here"))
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
        title=f"Accepted gaps: this study (P) against the "
              f"{hdv.get('hdv_label') or 'HDV study'} (Q) — {label}",
        columns=["metric", "value [95% CI]"],
        rows=[[name, with_ci(hdv[key], hdv[f"{key}_ci95"])] for name, key in (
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
             with_ci(st["p50_gap_s"], st.get("p50_gap_s_ci95")), "–"]]
    rows += [[name, fmt(e["p50_gap_s"]), with_ci(e.get("max_abs_dp"), e.get("max_abs_dp_ci95"))]
             for name, e in sorted(curves.items()) if name != "study"]
    return [Table(title=f"P(accept | gap size): this study against logit references — {label}",
                  columns=["curve", "p50 gap (s) [95% CI]", "max |dP| [95% CI]"], rows=rows,
                  protocol=c.acceptance_curve_protocol)]


def _unit(c: ComparisonResult) -> str:
    """What the study's participant ids are ("participant", or "session" for clips)."""
    return str((c.participant_unit or {}).get("study") or "participant")


def _walking_speed_blocks(label: str, c: ComparisonResult) -> list[Block]:
    """Sidewalk and crossing speeds beside the paper's, and the tests and references."""
    speed, sci = c.walking_speed_mps, c.walking_speed_ci95
    pv = paper.WALKING_SPEED_MPS
    blocks: list[Block] = [Table(
        title=f"Walking speed (m/s) — {label}",
        columns=["where", "ours (mean) [95% CI]", "ours (sd)", "paper VR", "paper real world"],
        rows=[["sidewalk", with_ci(speed["sidewalk"], sci["sidewalk"]),
               fmt(speed["sidewalk_sd"]), fmt(pv["vr_sidewalk"]), fmt(pv["real_sidewalk"])],
              ["crossing", with_ci(speed["crossing"], sci["crossing"]),
               fmt(speed["crossing_sd"]), fmt(pv["vr_crossing"]), fmt(pv["real_crossing"])]],
        protocol=f"{fmt(speed['n_crossings'])} crossings of "
                 f"{fmt(speed['n_participants'])} {_unit(c)}s"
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
            blocks.append(kv_table(f"{title} — {label}", value))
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
            kv_table(f"Accepted-gap sample — {label}", c.gap_sample),
            *_walking_speed_blocks(label, c),
            *([kv_table(f"Further comparison results — {label}", extra)] if extra else []),
            *_reference_provenance(label, c)]


def comparison_section(dirs: list[ResultDir]) -> Section:
    """Crossing behaviour against the references and the HDV study (comparison.json) and
    the compare stage's figures."""
    sec = Section("Crossing behaviour vs human-driven vehicles (Fig. 5, KL divergence)")
    found = [d for d in dirs if d.has(ComparisonResult.FILE)]
    if not found:
        sec.blocks.append(not_produced("Comparison with HDV references", "comparison.json"))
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
            sec.blocks.append(not_produced(title, name))
        for d in figs:
            proto = protocol_text(d.result(ComparisonResult).binning) \
                if d.has(ComparisonResult.FILE) and name == "gap_cdf.png" else ""
            sec.blocks.append(Figure(title=f"{title} — {d.label}", path=d.files[name],
                                     caption=caption, protocol=proto))
    return sec

