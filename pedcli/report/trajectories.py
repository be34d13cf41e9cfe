"""The report's trajectory sections: errors by horizon and by state (Fig. 6) and the
real-world validation on the DUT clips (hybrid vs constant velocity)."""

from __future__ import annotations

from typing import Any

from pedcli.convert.dut_analysis import tuning_phrase
from pedcli.report.blocks import Block, Cell, Figure, Section, Table, Text
from pedcli.report.cells import (
    compact,
    fmt,
    kv_table,
    not_produced,
    number,
    pct,
    protocol_text,
    signed,
    value_cell,
)
from pedcli.report.collect import ResultDir
from pedcli.results import (
    DutBreakdown,
    TrajectoryMetrics,
    TrajectoryMetricsByState,
)

_METRIC_COLS = ("ade_m", "fde_m", "rmse_m", "min_ade_m", "min_fde_m")


def _pivot(rows: list[dict[str, Any]], keys: list[str]) -> tuple[list[str], list[list[Cell]]]:
    """Rows per (keys..., horizon), one column per metric and model: models side by side."""
    if not rows:
        return [], []
    models = sorted({str(r["model"]) for r in rows}, key=lambda m: (m != "hybrid", m))
    metrics = [m for m in _METRIC_COLS if any(r.get(m) is not None for r in rows)]
    groups: dict[tuple[Any, ...], dict[str, dict[str, Any]]] = {}
    for r in rows:
        g = (*[str(r.get(k)) for k in keys], number(r.get("horizon_s")) or 0.0)
        groups.setdefault(g, {})[str(r["model"])] = r
    cols = [*keys, "horizon_s"] + [f"{m} {model}" for m in metrics for model in models] + \
        [f"n {model}" for model in models]
    out = []
    for g in sorted(groups):
        by_model = groups[g]
        row: list[Cell] = [*(str(x) for x in g[:-1]), compact(g[-1])]
        row += [value_cell(by_model.get(model, {}), m) for m in metrics for model in models]
        row += [fmt(by_model.get(model, {}).get("n")) for model in models]
        out.append(row)
    return cols, out


def _metrics_tables(dirs: list[ResultDir], cls: type[TrajectoryMetrics], keys: list[str],
                    title: str, note: str) -> list[Block]:
    """One pivoted table of ``cls`` (models side by side) per folder holding it."""
    found = [d for d in dirs if d.has(cls.FILE)]
    if not found:
        return [not_produced(f"Trajectory metrics {title}", cls.FILE)]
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
        sec.blocks.append(not_produced("Fig. 6", "error_vs_horizon.png"))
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


_RW_COLS = ["ADE cv", "ADE hybrid", "ADE hybrid − cv", "FDE cv", "FDE hybrid",
            "FDE hybrid − cv", "RMSE cv", "RMSE hybrid", "RMSE hybrid − cv", "n"]


def _rw_cells(r: dict[str, Any]) -> list[Cell]:
    out: list[Cell] = []
    for k in ("ade", "fde", "rmse"):
        out += [fmt(r.get(f"{k}_cv_m")), fmt(r.get(f"{k}_hybrid_m")),
                f"{signed(r.get(f'{k}_diff_m'))} ({pct(r.get(f'{k}_diff_pct'))})"]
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
            rows=[[compact(r["horizon_s"]), *_rw_cells(r)] for r in by_h],
            protocol=proto,
            note="Most likely future of the hybrid model (sample 0) and the "
                 "constant-velocity baseline from the same filter state."))
    else:
        blocks.append(not_produced("Real-world errors by horizon",
                                        "by_horizon in dut_breakdown.json"))
    goal = b.goal
    if goal:
        beyond = ", ".join(f"{h} s: {'yes' if ok else 'no'}"
                           for h, ok in goal["better_beyond"].items())
        blocks.append(Text(
            f"**Goal** (on real data the hybrid is no worse than constant velocity "
            f"at {compact(goal['at_s'])} s and better beyond; "
            f"{goal['metric']}): **{'met' if goal['met'] else 'not met'}** "
            f"— no worse at {compact(goal['at_s'])} s: "
            f"{'yes' if goal['no_worse_at'] else 'no'}; better at {beyond or '–'}."))
    held = b.held_out or {}
    held_rows = held.get("by_horizon") or []
    if held_rows:
        hg = held["goal"]
        blocks.append(Table(
            title=f"Real world, held-out clips only: errors by horizon — {d.label}",
            columns=["horizon_s", *_RW_COLS],
            rows=[[compact(r["horizon_s"]), *_rw_cells(r)] for r in held_rows],
            protocol=f"clips {', '.join(map(str, held['sessions']))}; "
                     f"{tuning_phrase(held['tuning_sessions'])}; otherwise as above",
            note=f"Goal on the held-out clips: {'met' if hg['met'] else 'not met'} "
                 f"(no worse at {compact(hg['at_s'])} s: "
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
            rows=[[str(r.get("origin_state")), compact(r.get("horizon_s")), *_rw_cells(r)]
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
            rows=[[signed(r.get(c)) if c == "ade_diff_sum_m" else
                   pct(r.get(c), 100.0) if c == "share_of_ade_difference" else
                   fmt(r.get(c)) for c in cols] for r in trans],
            protocol=protocol_text(tp),
            note="sequence: the discrete states of the hybrid's most likely future; "
                 "ade3 = ADE up to 3 s, ade/fde at the horizon. Where the sequence never "
                 "leaves the origin state the hybrid predicts exactly what constant "
                 "velocity predicts. share: of the net difference over all origins (gains "
                 "and losses of the groups partly cancel)."))
    if b.gap_model:
        blocks.append(kv_table(f"Real world: how often the gap model fired — "
                                    f"{d.label}", b.gap_model,
                                    protocol="gap evaluations and accepting futures over "
                                             "all origins and all K + 1 futures"))
    if obs:
        blocks.append(kv_table(f"Real world: observed behaviour (features stage) — "
                                    f"{d.label}", obs))
    return blocks

