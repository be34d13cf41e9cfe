"""`pedcli compare`: crossing behaviour against human-driven-vehicle references (Fig. 5)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from pedcli.cli import options
from pedcli.cli.app import app
from pedcli.cli.common import console, progress_bar, warn
from pedcli.cli.jsonout import emit_json

# The same defaults as pedcli.compare.distributions (not imported here: scipy and matplotlib
# load only when the command runs, so other commands start fast); a test checks they agree.
DEFAULT_BIN_WIDTH_S = 0.5
DEFAULT_MAX_GAP_S = 20.0


def _val(value: float | None, ci: list[float] | None = None, digits: int = 3) -> str:
    """A value with its 95% interval, e.g. ``0.629 [0.488, 0.933]``."""
    if value is None or not math.isfinite(value):
        return "–"
    text = f"{value:.{digits}g}" if abs(value) < 1e-3 and value != 0 else f"{value:.{digits}f}"
    if ci:
        text += f" [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"
    return text


def _speed(mean: float, sd: float, ci: list[float] | None) -> str:
    """``1.31 ± 0.22 [1.21, 1.37]`` (m/s)."""
    if mean is None or not math.isfinite(mean):
        return "–"
    text = f"{mean:.2f}" + (f" ± {sd:.2f}" if sd is not None and math.isfinite(sd) else "")
    return text + (f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else "")


def _table(title: str, columns: list[str], rows: list[list[str]], caption: str) -> None:
    table = Table(title=title, caption=caption, caption_justify="left")
    for i, col in enumerate(columns):
        table.add_column(col, justify="left" if i == 0 else "right", no_wrap=i == 0)
    for row in rows:
        table.add_row(*row)
    console.print(table)


def _gap_cdf_table(s: dict[str, Any]) -> None:
    gs, b = s["gap_sample"], s["binning"]
    rows = [[name, _val(s["kl_divergence"][name], s["kl_divergence_ci95"][name]),
             _val(s["ks"][name], s["ks_ci95"][name]), _val(s["ks_pvalue"][name]),
             _val(s["wasserstein_s"][name], s["wasserstein_s_ci95"][name])]
            for name in s["kl_divergence"]]
    _table(f"Accepted gaps vs accepted-gap references (n = {gs['n_used']} gaps, "
           f"{gs['n_participants']} participants)",
           ["reference", "KL(P||Q) nats [95% CI]", "KS [95% CI]", "KS p", "W1 s [95% CI]"],
           rows,
           caption=f"P = this study, Q = reference; {_bins(b)}; 95% CI: participant "
                   f"bootstrap, {s['bootstrap']['replicates']} replicates, seed "
                   f"{s['bootstrap']['seed']}; KS p treats gaps as independent")


def _bins(b: dict[str, Any]) -> str:
    return (f"{b['n_bins']} bins of {b['bin_width_s']:g} s on [0, {b['max_gap_s']:g}] s, outer "
            f"bins open, epsilon {b['smoothing']['epsilon']:g}")


def _hdv_table(s: dict[str, Any]) -> None:
    h = s["hdv_study"]
    rows = [[label, _val(h[key], h[f"{key}_ci95"])] for label, key in (
        ("KL(P||Q) nats", "kl_divergence"), ("KL(Q||P) nats", "kl_divergence_reverse"),
        ("KS statistic", "ks_statistic"), ("Wasserstein-1 (s)", "wasserstein_s"))]
    left = h["gap_sample"]["hdv_study"]["excluded_vehicle_stopped"]
    _table(f"Accepted gaps: this study (P, {h['n_gaps'][0]} gaps) vs the HDV study (Q, "
           f"{h['n_gaps'][1]} gaps)", ["metric", "value [95% CI]"], rows,
           caption=f"same code and gap measure; vehicles that stopped left out "
                   f"({h['gap_sample']['study']['excluded_vehicle_stopped']} / {left}); "
                   f"{_bins(s['binning'])}; KL by bin width and epsilon: "
                   "comparison.json hdv_study.kl_sensitivity")


def _curve_table(s: dict[str, Any]) -> None:
    c = s["acceptance_curve"]
    st = c["study"]
    beyond = "" if st["p50_within_gap_size_range"] else " (beyond the gaps: extrapolated)"
    rows = [["this study (logit fit)" + beyond, _val(st["p50_gap_s"], st["p50_gap_s_ci95"], 2),
             "–"]]
    rows += [[name, _val(e["p50_gap_s"], None, 2), _val(e["max_abs_dp"], e["max_abs_dp_ci95"],
                                                        2)]
             for name, e in c.items() if name != "study"]
    _table(f"P(accept | gap size): {st['gaps']['n_used']} evaluated gaps, "
           f"{st['gaps']['n_accepted_used']} accepted", ["curve", "p50 gap s [95% CI]",
                                                         "max |dP| [95% CI]"], rows,
           caption="max |dP| over the study's range of gap sizes; gap size = next vehicle's "
                   "distance / speed at the gap start; 95% CI: participant bootstrap")


@app.command("compare")
def compare_cmd(
    features: Path = typer.Argument(..., help="Output folder of `pedcli features` (holds "
                                    "crossings.parquet), or the crossings.parquet file."),
    out: Path = options.out("Output folder (comparison.json, CSVs, PNGs)."),
    hdv: Path | None = typer.Option(
        None, "--hdv", metavar="HDV_FEATURES",
        help="Features folder of a study with human-driven vehicles (e.g. the DUT clips), "
        "measured by the same code: its accepted gaps against this study's (hdv_study)."),
    reference: list[str] | None = typer.Option(
        None, "--reference", metavar="NAME|FILE",
        help="A shipped reference name (e.g. brewer2006) or a YAML reference file; repeat for "
        "several. Default: every shipped reference."),
    seed: int = options.seed("Seed of the participant bootstrap."),
    bootstrap: int = options.ranged(1000, "--bootstrap", "Bootstrap replicates (0: no "
                                    "intervals).", min=0),
    bin_width: float = options.ranged(DEFAULT_BIN_WIDTH_S, "--bin-width", "KL bin width (s)."),
    max_gap: float = options.ranged(DEFAULT_MAX_GAP_S, "--max-gap",
                                    "Upper edge of the KL bins (s); the last bin is open."),
    simulated: bool = typer.Option(
        False, "--simulated",
        help="The study is simulated: say so in the figures and comparison.json even when "
        "its features report saw no simulator truth (found by itself otherwise)."),
    as_json: bool = options.as_json(),
    quiet: bool = options.quiet("No progress bar, warnings or tables."),
) -> None:
    """Accepted gaps, P(accept | gap) and walking speeds against references and an HDV study."""
    from pedcli.compare import CompareConfig, run_compare
    from pedcli.compare.plots import study_label
    with progress_bar(quiet) as prog:
        task = prog.add_task("bootstrap", total=(3 + (hdv is not None)) * bootstrap)

        def on_progress(done: int, total: int) -> None:
            prog.update(task, completed=done, total=total)

        config = CompareConfig(references=reference, hdv=hdv, seed=seed, bootstrap=bootstrap,
                               bin_width_s=bin_width, max_gap_s=max_gap, simulated=simulated)
        result = run_compare(features, out, config, progress=on_progress)
    s = result.summary
    if as_json:
        emit_json("compare", out, {**s, "files": [p.name for p in result.files]})
        return
    if quiet:
        return
    gs = s["gap_sample"]
    excluded = gs["excluded_vehicle_stopped"] + gs["excluded_no_accepted_gap"]
    if excluded:
        warn(f"{excluded} of {gs['n_crossings']} crossings left out of the gap CDF: "
             f"{gs['excluded_vehicle_stopped']} with a stopped vehicle, "
             f"{gs['excluded_no_accepted_gap']} without an accepted gap")
    if gs["note"]:
        warn(gs["note"])
    if s["kl_divergence"]:
        _gap_cdf_table(s)
    if s["hdv_study"] is not None:
        _hdv_table(s)
    _curve_table(s)
    ws, ci = s["walking_speed_mps"], s["walking_speed_ci95"]
    study = study_label(s["data_origin"])
    speed_rows = [[study, _speed(ws["sidewalk"], ws["sidewalk_sd"], ci["sidewalk"]),
                   _speed(ws["crossing"], ws["crossing_sd"], ci["crossing"]),
                   str(ws["n_crossings"]), str(ws["n_participants"])]]
    for name, ref in s["walking_speed_references"].items():
        speed_rows.append([name, _val(ref["sidewalk_mps"], None, 2),
                           _val(ref["crossing_mps"], None, 2), "", ""])
    t = s["walking_speed_test"]
    _table("Walking speed (m/s): mean ± sd [95% CI of the mean]",
           ["source", "sidewalk", "crossing", "crossings", "participants"], speed_rows,
           caption=f"paired over {t['n_participants']} participants, H1 crossing > "
                   f"sidewalk: mean difference {_val(t['mean_difference_mps'])} m/s, "
                   f"t-test p = {_val(t['ttest_rel']['pvalue'])}, Wilcoxon p = "
                   f"{_val(t['wilcoxon']['pvalue'])}" + (f" ({t['note']})" if t["note"] else "")
                   + f"; {t['label']}; {s['walking_speed_definition']}")
    console.print(f"wrote {len(result.files)} files to {out}", highlight=False)
