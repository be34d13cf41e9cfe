"""Fig. 5a (gap_cdf.png) and Fig. 5b (walking_speed.png) with matplotlib's Agg canvas."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pedcli.compare.distributions import ecdf
from pedcli.compare.gaps import GapSample
from pedcli.compare.references import (
    AcceptanceCurveReference,
    GapCdfReference,
    SpeedReference,
)
from pedcli.io.atomic import atomic_path

_DPI = 150
_COLOURS = ("#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
_MEASURED = "#1f77b4"
_HDV = "#ff7f0e"


def study_label(origin: str) -> str:
    """How the figures and tables name the compared study: simulated data says so."""
    return "this study (simulated)" if origin == "simulated" else "this study"


def other_study_label(sessions: Iterable[Any], origin: str) -> str:
    """How the figures name the ``--hdv`` study: by its data, not only the option (DUT clips
    read "HDV study (recorded: dut-01 … dut-10)", a simulated one says so)."""
    names = sorted({str(s) for s in sessions})
    listed = ", ".join(names) if len(names) <= 3 else f"{names[0]} … {names[-1]}"
    kind = origin if origin in ("simulated", "recorded") else ""
    what = "; ".join(x for x in (kind, listed) if x)
    return f"HDV study ({what})" if what else "HDV study"


def counted(n: int, unit: str) -> str:
    """``10 participants`` / ``1 session``: ``unit`` is what a participant id stands for
    (:func:`pedcli.compare.gaps.participant_unit`)."""
    return f"{n} {unit}" + ("" if n == 1 else "s")


def _save(fig: Figure, path: Path) -> None:
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=_DPI, metadata={"Software": None},
                    bbox_inches="tight", pad_inches=0.1)


def _step_ecdf(ax: Any, gaps_s: np.ndarray, x_max: float, colour: str, label: str) -> None:
    q, prob = ecdf(gaps_s)
    ax.step(np.concatenate([[0.0], q, [x_max]]), np.concatenate([[0.0], prob, [1.0]]),
            where="post", color=colour, lw=2, label=label)


def plot_gap_cdf(sample: GapSample, refs: Sequence[GapCdfReference], kl: dict[str, float],
                 hdv: GapSample | None, path: Path, study: str = "this study",
                 hdv_name: str = "HDV study") -> None:
    """Cumulative probability of accepted gaps (s): this study's ECDF, the HDV study's, refs;
    ``study`` names the study in the legend (:func:`study_label`), ``hdv_name`` the other one
    (:func:`other_study_label`)."""
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.add_subplot()
    gaps_s = sample.values_s
    other = hdv.values_s if hdv is not None else np.zeros(0)
    tops = [float(np.max(gaps_s)) if len(gaps_s) else 0.0,
            float(np.max(other)) if len(other) else 0.0]
    for r in refs:
        pts = np.linspace(0.0, r.upper_s, 4001)
        c = r.cdf(pts)
        tops.append(float(pts[np.searchsorted(c, 0.995)]) if c[-1] >= 0.995 else r.upper_s)
    x_max = max(1.0, 1.05 * max(tops))
    n_part = sample.counts["n_participants"]
    if len(gaps_s):
        _step_ecdf(ax, gaps_s, x_max, _MEASURED,
                   f"{study} (n = {len(gaps_s)} gaps, {counted(n_part, sample.unit)})")
    else:
        ax.plot([], [], color=_MEASURED, label=f"{study} (no accepted gaps)")
    if hdv is not None and len(other):
        _step_ecdf(ax, other, x_max, _HDV, f"{hdv_name}, same measure (n = {len(other)} gaps, "
                   f"{counted(hdv.counts['n_participants'], hdv.unit)})")
    grid = np.linspace(0.0, x_max, 600)
    for i, r in enumerate(refs):
        val = kl.get(r.name, math.nan)
        kl_txt = f"KL(P||Q) = {val:.2f} nats" if math.isfinite(val) else "KL undefined"
        ax.plot(grid, r.cdf(grid), color=_COLOURS[i % len(_COLOURS)], lw=2,
                ls="--" if r.obtained == "parametric" else "-",
                label=textwrap.fill(f"{r.label} [{r.obtained}]; {kl_txt}", 75))
    ax.set_xlim(0.0, x_max)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("accepted gap (s): stepping onto the road to the vehicle passing")
    ax.set_ylabel("cumulative probability")
    ax.set_title("Accepted gaps (vehicles that stopped left out; Fig. 5a)", fontsize=10)
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=8)  # below the axes: never on a curve
    _save(fig, path)


def plot_acceptance_curve(curves: dict[str, Any], refs: Sequence[AcceptanceCurveReference],
                          path: Path, study_name: str = "this study",
                          unit: str = "participant") -> None:
    """P(accept | gap size): the study's logit with its 95 % band, and each reference's;
    ``study_name`` names the study (:func:`study_label`), ``unit`` what the bootstrap
    resamples (:func:`counted`)."""
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.add_subplot()
    study = curves["study"]
    g = np.array(study["curve"]["gap_s"], dtype=float)
    p = np.array(study["curve"]["p_accept"], dtype=float)
    lo = np.array(study["curve"]["p_accept_ci95_low"], dtype=float)
    hi = np.array(study["curve"]["p_accept_ci95_high"], dtype=float)
    n = study["gaps"]
    p50 = study["p50_gap_s"]
    ax.plot(g, p, color=_MEASURED, lw=2, label=(
        f"{study_name}, logit fit ({n['n_used']} evaluated gaps, {n['n_accepted_used']} "
        f"accepted); p50 = " + (f"{p50:.2f} s" if p50 is not None else "undefined")))
    if np.isfinite(lo).any():
        ax.fill_between(g, lo, hi, color=_MEASURED, alpha=0.2, lw=0,
                        label=f"95% {unit}-bootstrap band")
    rng = study["gap_size_range_s"]
    if rng:
        ax.axvspan(rng[0], rng[1], color="0.9", zorder=0, label="range of the study's gaps")
    for i, r in enumerate(refs):
        e = curves[r.name]
        dp = e["max_abs_dp"]
        ax.plot(g, np.array(e["curve"]["p_accept"], dtype=float),
                color=_COLOURS[i % len(_COLOURS)], lw=2, ls="--", label=textwrap.fill(
                    f"{r.label}; p50 = {e['p50_gap_s']:.2f} s; max |dP| = "
                    + (f"{dp:.2f}" if dp is not None else "–"), 75))
    ax.set_xlim(0.0, float(g[-1]) if g.size else 1.0)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("gap size (s): next vehicle's distance / speed at the gap start")
    ax.set_ylabel("P(accept | gap size)")
    ax.set_title(f"Gap acceptance curve: {study_name} vs logit references", fontsize=10)
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=8)
    _save(fig, path)


def plot_walking_speed(measured: dict[str, Any], refs: Sequence[SpeedReference],
                       test: dict[str, Any], path: Path, study: str = "this study",
                       unit: str = "participant") -> None:
    """Mean walking speed (m/s) on the sidewalk and while crossing: study vs references;
    ``study`` names the study (:func:`study_label`), ``unit`` what its participant ids are
    (:func:`counted`)."""
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.add_subplot()
    groups = ("sidewalk", "crossing")
    series: list[tuple[str, list[float], list[float] | None, str]] = [
        (f"{study} (mean ± sd; {measured['n_crossings']} crossings, "
         f"{counted(measured['n_participants'], unit)})",
         [measured["sidewalk"], measured["crossing"]],
         [measured["sidewalk_sd"], measured["crossing_sd"]], _MEASURED)]
    for i, r in enumerate(refs):
        sd = [r.sidewalk_sd_mps, r.crossing_sd_mps]
        series.append((textwrap.fill(r.label, 75), [r.sidewalk_mps, r.crossing_mps],
                       None if all(s is None for s in sd)
                       else [math.nan if s is None else s for s in sd],
                       _COLOURS[i % len(_COLOURS)]))
    width = 0.8 / len(series)
    x = np.arange(len(groups))
    top = 0.0
    for k, (label, vals, err, colour) in enumerate(series):
        pos = x - 0.4 + width * (k + 0.5)
        v = np.array([np.nan if val is None else val for val in vals], dtype=float)
        e = None if err is None else np.nan_to_num(np.array(err, dtype=float))
        ax.bar(pos, np.nan_to_num(v), width * 0.92, yerr=e, capsize=4, color=colour,
               label=label, edgecolor="black", linewidth=0.5)
        for px, pv, pe in zip(pos, v, e if e is not None else np.zeros(2), strict=True):
            if math.isfinite(pv):
                ax.text(px, pv + pe + 0.02, f"{pv:.2f}", ha="center", va="bottom", fontsize=8)
                top = max(top, pv + pe)
    ax.set_xticks(x, ["sidewalk (approach, walk away)", "crossing"])
    ax.set_ylabel("walking speed (m/s)")
    ax.set_ylim(0.0, max(2.0, top * 1.15))
    p = test.get("ttest_rel", {}).get("pvalue", math.nan)
    p_txt = f"paired t-test crossing > sidewalk: p = {p:.3g}" if math.isfinite(p) else \
        "paired t-test: not computable"
    ax.set_title(f"Walking speeds (Fig. 5b); {p_txt}", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=8)
    _save(fig, path)
