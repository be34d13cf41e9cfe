"""The compare stage: crossings table + reference files -> comparison.json, CSVs, figures.

Accepted gaps enter the gap CDF by the gap policy of :mod:`pedcli.compare.gaps`.
Walking speeds use every crossing, measured from the labelled tracks as the authors did
(:mod:`pedcli.compare.track_speeds`, pooled by :mod:`pedcli.compare.speeds`); P(accept | gap
size) uses the evaluated gaps (:mod:`pedcli.compare.acceptance`).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pedcli.compare import acceptance as acc
from pedcli.compare import distributions as dist
from pedcli.compare import plots
from pedcli.compare.config import CompareConfig
from pedcli.compare.gaps import GapSample, participant_unit, select_accepted_gaps
from pedcli.compare.paper import WALKING_SPEED_NOTE, origin_label, paper_kl_record
from pedcli.compare.references import (
    AcceptanceCurveReference,
    AnyReference,
    GapCdfReference,
    SpeedReference,
    load_references,
)
from pedcli.compare.result import ComparisonResult
from pedcli.compare.speeds import (
    SIDEWALK_COLUMNS,
    crossing_values,
    paired_speed_test,
    per_participant_speeds,
    sidewalk_values,
    speed_record,
    walking_speeds,
)
from pedcli.compare.studies import compare_studies
from pedcli.compare.track_speeds import METHOD as SPEED_METHOD
from pedcli.compare.track_speeds import crossing_speeds
from pedcli.errors import InputError, PedcliWarning
from pedcli.gapmodel.dataset import (
    SCENE_CEILINGS,
    check_wait_clock,
    check_walking,
    label_notes,
)
from pedcli.io.atomic import atomic_outputs, write_text_atomic
from pedcli.io.files import check_unchanged, fingerprint
from pedcli.io.jsonio import write_json
from pedcli.io.outdir import check_out
from pedcli.io.parquet import find_table, read_table
from pedcli.plausible import LIMITS
from pedcli.provenance import file_sha256, library_versions
from pedcli.results import FeaturesReport
from pedcli.tables import ACTIONS_TABLE, CROSSINGS, GAPS, TableSpec, validate

ProgressFn = Callable[[int, int], None]

HDV_KL_DIRECTION = ("kl_divergence = KL(P || Q), kl_divergence_reverse = KL(Q || P), nats: P = "
                    "histogram of this study's accepted gaps, Q = the other study's (--hdv), "
                    "same bins, same gap policy")
KL_DIRECTION = ("KL(P || Q) in nats (natural log): P = histogram of this study's accepted gaps "
                "(crossings.parquet accepted_gap_s), Q = the reference curve's probability mass "
                "in the same bins")
GAP_POLICY = ("gap CDF uses crossings with a non-empty accepted_gap_s whose vehicle did not "
              "stop (vehicle_stopped not true); vehicle_stopped = true is excluded (the vehicle "
              "yielded, no traffic gap was accepted); vehicle_stopped empty is included; "
              "every exclusion is counted here")
KS_NOTE = ("one-sample KS against the reference's continuous CDF (scipy.stats.kstest); the "
           "p-value treats gaps as independent, which gaps of one participant are not: "
           "read the participant-bootstrap interval instead")
WASSERSTEIN_NOTE = (f"Wasserstein-1 between the gap sample and the reference discretised into "
                    f"{dist.WASSERSTEIN_CELLS} equal cells of [0, upper] "
                    "(scipy.stats.wasserstein_distance), in seconds")
OUTPUT_FILES = ("comparison.json", "comparison.csv", "walking_speed.csv",
                "walking_speed_participants.csv", "gap_bins.csv", "gap_cdf.png",
                "acceptance_curve.png", "walking_speed.png", "params.json")


@dataclass
class Comparison:
    """Everything compare computes; ``summary`` is comparison.json."""

    summary: dict[str, Any]
    comparison_table: pd.DataFrame
    speed_table: pd.DataFrame
    participants: pd.DataFrame
    gap_bins: pd.DataFrame
    gap_sample: GapSample
    gap_references: list[GapCdfReference]
    speed_references: list[SpeedReference]
    curve_references: list[AcceptanceCurveReference] = field(default_factory=list)
    hdv_sample: GapSample | None = None
    files: list[Path] = field(default_factory=list)


def check_crossings(crossings: pd.DataFrame, path: str | Path | None = None) -> pd.DataFrame:
    """Validate a crossings table (schema, gaps >= 0, speeds >= 0); return it in schema order."""
    df = validate(crossings, CROSSINGS, path)
    if df.empty:
        raise InputError("crossings table has no rows; expected at least one crossing", path)

    def at(i: int) -> str:
        return f"at session {df['session_id'].iloc[i]} crossing {df['crossing_id'].iloc[i]}"

    for col in ("accepted_gap_s", *SIDEWALK_COLUMNS, "crossing_speed_mps", "start_speed_mps",
                "wait_time_s"):
        vals = df[col].to_numpy(dtype=float)
        limit = LIMITS["speed_mps"] if col.endswith("_mps") else LIMITS["t_s"]
        _refuse_first("crossings", col, vals, np.isinf(vals) | (vals < 0),
                      "negative or infinite value(s)", "a finite value >= 0 or empty", at, path)
        _refuse_first("crossings", col, vals, vals > limit, "value(s) no crosswalk scene holds",
                      f"at most {limit:g}", at, path)
    return df


def check_finite(df: pd.DataFrame, spec: TableSpec, path: str | Path | None = None) -> None:
    """Every float column of a features table is empty (NaN: not measured) or a finite value
    a scene holds (metres, seconds, m/s by its name): features never writes inf, and an inf
    distance would pass as "no approaching vehicle", an inf time shift a crossing."""
    for f in spec.schema:
        if not pa.types.is_floating(f.type) or f.name not in df.columns:
            continue
        unit = "speed_mps" if f.name.endswith("_mps") else (
            "x_m" if f.name.endswith("_m") else "t_s")
        vals = df[f.name].to_numpy(dtype=float)
        _refuse_first(spec.name, f.name, vals, np.isinf(vals) | (np.abs(vals) > LIMITS[unit]),
                      "infinite or implausible value(s)",
                      f"a finite value with |value| <= {LIMITS[unit]:g} or empty",
                      lambda i: f"in row {i}", path)
        ceiling = SCENE_CEILINGS.get(f.name)  # train's ceilings: one list for both
        if ceiling is not None:
            _refuse_first(spec.name, f.name, vals, np.abs(vals) > ceiling,
                          "value(s) no gap or crossing at a crosswalk has",
                          f"|value| <= {ceiling:g} (millimetres or milliseconds?)",
                          lambda i: f"in row {i}", path)
    check_units(df, spec, path)


# the pedestrian speeds of each table compare reads that are walking speeds when moving
WALKING_COLUMNS = {"crossings": ("crossing_speed_mps", "start_speed_mps"),
                   "gaps": ("ped_speed_mps",)}


def check_units(df: pd.DataFrame, spec: TableSpec, path: str | Path | None = None) -> None:
    """The checks train makes of a gaps table's units (pedcli.gapmodel.dataset): the
    median moving pedestrian at a walk (km/h refused), waits growing one second per second
    of gap_start_s (minutes refused), accepted gaps not the shorter ones (a warning)."""
    for col in WALKING_COLUMNS.get(spec.name, ()):
        if col in df.columns:
            check_walking(df[col], spec.name, path, col)
    if spec.name == "gaps":
        check_wait_clock(df, spec.name, path)
        for note in label_notes(df):
            warnings.warn(PedcliWarning(f"{path}: {note}" if path else note), stacklevel=3)


def _refuse_first(table: str, col: str, vals: np.ndarray, bad: np.ndarray, what: str,
                  expected: str, where: Callable[[int], str],
                  path: str | Path | None) -> None:
    """Raise :class:`InputError` naming how many ``vals`` of ``col`` are ``bad`` and where
    the first one is (``where(row)``); nothing when none is."""
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{table} table: column {col} has {int(bad.sum())} {what}, first {vals[i]:g} "
            f"{where(i)}; expected {expected}", path)


# one row per key in each features table compare reads: a copy would count a crossing, a
# gap or a sample twice in every distribution (gaps: two vehicles may open gaps at one
# instant, so only a row repeated in every column is a copy)
_ROW_KEYS = {"crossings": ("session_id", "pedestrian_id", "crossing_id"),
             "actions": ("session_id", "pedestrian_id", "t_s")}


def check_unique_rows(df: pd.DataFrame, name: str, path: str | Path | None = None) -> None:
    """Raise :class:`InputError` when two rows of the ``name`` table share their key."""
    keys = [k for k in _ROW_KEYS.get(name, tuple(df.columns)) if k in df.columns]
    if not keys or df.empty:
        return
    dup = df.duplicated(keys)
    if dup.any():
        same = ", ".join(keys) if name in _ROW_KEYS else "values in every column"
        first = df.iloc[int(np.flatnonzero(dup.to_numpy())[0])]
        where = ", ".join(f"{k} {first[k]}" for k in keys[:3])
        raise InputError(f"{name} table: {int(dup.sum())} duplicated row(s) (same {same}), "
                         f"first {where}; expected each once", path)


@dataclass
class Study:
    """One study's tables from a features folder (validated) and where they came from."""

    crossings: pd.DataFrame
    gaps: pd.DataFrame | None = None
    actions: pd.DataFrame | None = None
    origin: str = "unknown"  # "simulated" (the logs held simulator truth), "recorded"
    inputs: dict[str, Any] = field(default_factory=dict)
    # where the tables came from: {"folder": absolute path, "tables": {name: {"file":
    # absolute path, "sha256"}}} (comparison.json's "compared"); {} for tables in memory
    source: dict[str, Any] = field(default_factory=dict)


def compare_study(study: Study, references: Sequence[AnyReference], *,
                  hdv: Study | None = None, seed: int = 0, bootstrap: int = 1000,
                  binning: dist.Binning | None = None,
                  progress: ProgressFn | None = None) -> Comparison:
    """Compare a study with references and, optionally, with a human-driven-vehicle study.

    ``study`` needs ``gaps`` (acceptance curve) and ``actions`` (walking speeds).
    """
    binning = binning or dist.Binning()
    if bootstrap < 0:
        raise InputError(f"bootstrap replicates must be >= 0, found {bootstrap}")
    if study.gaps is None or study.actions is None:
        raise InputError("the study needs its gaps and actions tables (pedcli features)")
    gap_refs = [r for r in references if isinstance(r, GapCdfReference)]
    curve_refs = [r for r in references if isinstance(r, AcceptanceCurveReference)]
    speed_refs = [r for r in references if isinstance(r, SpeedReference)]
    sample = select_accepted_gaps(study.crossings)
    total = (3 + (hdv is not None)) * bootstrap
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    gap = _gap_metrics(sample, gap_refs, binning, seed, bootstrap, tick)
    speeds = crossing_speeds(study.actions, study.crossings)
    speed = _speed_metrics(speeds, speed_refs, seed, bootstrap, tick)
    speed["summary"]["walking_speed_test"].update(origin_label(study.origin))
    evaluated = acc.select_evaluated_gaps(study.gaps, study.crossings)
    summary: dict[str, Any] = {
        **gap["summary"], **speed["summary"],
        "acceptance_curve": acc.acceptance_curves(evaluated, curve_refs, binning.max_s, seed,
                                                  bootstrap, tick),
        "acceptance_curve_protocol": acc.CURVE_PROTOCOL,
        "hdv_study": None if hdv is None else _hdv_metrics(sample, hdv, binning, seed,
                                                           bootstrap, tick),
        "paper_kl": paper_kl_record(gap_refs, gap["summary"]["kl_divergence"], binning,
                                    study.origin, sample.counts),
        "references": [r.provenance() for r in references],
        "binning": binning.describe(),
        "bootstrap": _bootstrap_record(bootstrap, seed, sample, study.crossings),
        "protocol": _protocol(binning, bootstrap, seed, sample.unit),
        "data_origin": study.origin,
        "inputs": study.inputs,
        "participant_unit": {"study": sample.unit,
                             "hdv_study": None if hdv is None else participant_unit(
                                 hdv.crossings)},
        "compared": {"study": study.source or None,
                     "hdv_study": None if hdv is None else hdv.source or None},
        "versions": library_versions(),
    }
    return Comparison(summary=summary, comparison_table=pd.concat(
        [gap["table"], speed["table"]], ignore_index=True),
        speed_table=speed["speed_table"], participants=speed["participants"],
        gap_bins=_with_hdv_bins(gap["bins"], hdv, binning), gap_sample=sample,
        gap_references=gap_refs, speed_references=speed_refs, curve_references=curve_refs,
        hdv_sample=None if hdv is None else select_accepted_gaps(hdv.crossings))


def _bootstrap_record(bootstrap: int, seed: int, sample: GapSample,
                      crossings: pd.DataFrame) -> dict[str, Any]:
    unit = sample.unit  # "session" for clips whose every session is its own participant id
    return {
        "replicates": bootstrap, "seed": seed, "unit": unit,
        "method": f"percentile bootstrap over {unit}s (scipy.stats.bootstrap, "
                  f"method='percentile'): {unit}s resampled with replacement, each "
                  f"bringing all its crossings (hdv_study: the {unit}s of each study "
                  "resampled independently; a clip's session is its own participant id)",
        "confidence_level": 0.95,
        "n_participants": {
            "accepted_gap": sample.counts["n_participants"],
            "walking_speed": int(crossings["participant_id"].nunique()),
        },
    }


def _protocol(binning: dist.Binning, bootstrap: int, seed: int,
              unit: str = "participant") -> str:
    return (
        "Section V-C of Jayaraman et al. (2020), like for like: accepted gaps (Yannis et al.'s "
        "measure, crossings.parquet accepted_gap_s, s) against each gap_cdf reference (an "
        "accepted-gap distribution) and against another study measured by the same code "
        f"(hdv_study) by KL divergence on {binning.n_bins} bins of {binning.width_s:g} s from 0 "
        f"to {binning.max_s:g} s, KS and Wasserstein-1; P(accept | gap size) fitted to the "
        "evaluated gaps against each acceptance_curve reference, curve against curve "
        "(acceptance_curve); walking speeds measured as the authors did against each "
        f"walking_speed reference; 95% intervals from a {unit} bootstrap with "
        f"{bootstrap} replicates, seed {seed}")


def _hdv_metrics(sample: GapSample, hdv: Study, binning: dist.Binning, seed: int,
                 bootstrap: int, tick: Callable[[], None]) -> dict[str, Any]:
    other = select_accepted_gaps(hdv.crossings)
    out = compare_studies(sample.groups(), other.groups(), binning, seed, bootstrap, tick)
    out["gap_sample"] = {"study": sample.counts, "hdv_study": other.counts}
    out["kl_direction"] = HDV_KL_DIRECTION
    out["hdv_data_origin"] = hdv.origin
    out["hdv_label"] = plots.other_study_label(hdv.crossings["session_id"], hdv.origin)
    out["hdv_inputs"] = hdv.inputs
    return out


def _with_hdv_bins(bins: pd.DataFrame, hdv: Study | None, binning: dist.Binning
                   ) -> pd.DataFrame:
    if hdv is None:
        return bins
    x = select_accepted_gaps(hdv.crossings).values_s
    return bins.assign(n_gaps_hdv_study=dist.sample_bin_counts(x, binning),
                       p_hdv_study=dist.sample_bin_probabilities(x, binning))


def _ci(bounds: tuple[np.ndarray, np.ndarray] | None, i: int) -> list[float] | None:
    if bounds is None:
        return None
    lo, hi = float(bounds[0][i]), float(bounds[1][i])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    return [lo, hi]


def _gap_metrics(sample: GapSample, refs: list[GapCdfReference], binning: dist.Binning,
                 seed: int, bootstrap: int, tick: Callable[[], None]) -> dict[str, Any]:
    x = sample.values_s
    p = dist.sample_bin_probabilities(x, binning)
    qs = [dist.cdf_bin_probabilities(r.cdf, binning) for r in refs]
    upper = float(x.max()) if x.size else 0.0
    cells = [dist.reference_cells(r.cdf, max(r.upper_s, upper)) for r in refs]
    kl = {r.name: dist.kl_divergence(p, q, binning.epsilon) for r, q in zip(refs, qs,
                                                                              strict=True)}
    ks_pairs = {r.name: dist.ks_test(x, r.cdf) for r in refs}
    ws = {r.name: dist.wasserstein_to_cells(x, c) for r, c in zip(refs, cells, strict=True)}
    groups = sample.groups()

    def statistic(idx: np.ndarray) -> np.ndarray:
        tick()
        xs = np.concatenate([groups[k] for k in idx])
        pb = dist.sample_bin_probabilities(xs, binning)
        out = []
        for r, q, c in zip(refs, qs, cells, strict=True):
            out += [dist.kl_divergence(pb, q, binning.epsilon),
                    dist.ks_test(xs, r.cdf, method="asymp")[0],
                    dist.wasserstein_to_cells(xs, c)]
        return np.array(out)

    bounds = None
    if refs and x.size:
        bounds = dist.cluster_bootstrap(len(groups), statistic, bootstrap,
                                        np.random.default_rng([seed, 1]))
    note = None
    if not x.size:
        note = "no accepted gaps passed the gap policy: gap metrics are empty"
    elif bootstrap and len(groups) < 2:
        note = "fewer than 2 participants with gaps: no participant-bootstrap interval"
    summary: dict[str, Any] = {
        "kl_divergence": kl,
        "kl_divergence_ci95": {r.name: _ci(bounds, 3 * i) for i, r in enumerate(refs)},
        "kl_direction": KL_DIRECTION,
        "ks": {k: v[0] for k, v in ks_pairs.items()},
        "ks_pvalue": {k: v[1] for k, v in ks_pairs.items()},
        "ks_ci95": {r.name: _ci(bounds, 3 * i + 1) for i, r in enumerate(refs)},
        "ks_note": KS_NOTE,
        "wasserstein_s": ws,
        "wasserstein_s_ci95": {r.name: _ci(bounds, 3 * i + 2) for i, r in enumerate(refs)},
        "wasserstein_note": WASSERSTEIN_NOTE,
        "gap_sample": {
            **sample.counts,
            "n_beyond_max_gap": int((x > binning.max_s).sum()),
            "mean_s": float(x.mean()) if x.size else math.nan,
            "median_s": float(np.median(x)) if x.size else math.nan,
            "policy": GAP_POLICY, "note": note,
        },
    }
    rows = []
    for r in refs:
        for metric, val, units, ci in (
                ("kl_divergence", kl[r.name], "nats", summary["kl_divergence_ci95"][r.name]),
                ("ks_statistic", ks_pairs[r.name][0], "", summary["ks_ci95"][r.name]),
                ("ks_pvalue", ks_pairs[r.name][1], "", None),
                ("wasserstein", ws[r.name], "s", summary["wasserstein_s_ci95"][r.name])):
            rows.append(_row(r.name, "accepted_gap", metric, val, units, ci,
                             sample.counts["n_used"], sample.counts["n_participants"]))
    edges = binning.edges_s
    counts = dist.sample_bin_counts(x, binning)
    bins = pd.DataFrame({"bin_low_s": edges[:-1], "bin_high_s": edges[1:],
                         "n_gaps": counts, "p_measured": p})
    for r, q in zip(refs, qs, strict=True):
        bins[f"q_{r.name}"] = q
    return {"summary": summary, "table": pd.DataFrame(rows), "bins": bins}


def _row(ref: str, measure: str, metric: str, val: float, units: str,
         ci: list[float] | None, n_obs: int, n_part: int) -> dict[str, Any]:
    return {"reference": ref, "measure": measure, "metric": metric, "value": val,
            "ci95_low": ci[0] if ci else math.nan, "ci95_high": ci[1] if ci else math.nan,
            "units": units, "n_observations": n_obs, "n_participants": n_part}


def _speed_metrics(crossings: pd.DataFrame, refs: list[SpeedReference], seed: int,
                   bootstrap: int, tick: Callable[[], None]) -> dict[str, Any]:
    ws, ws_counts = speed_record(walking_speeds(crossings))
    parts = per_participant_speeds(crossings)
    test = paired_speed_test(parts)
    groups = [(sidewalk_values(g), crossing_values(g))
              for _, g in crossings.groupby("participant_id", sort=True)]

    def statistic(idx: np.ndarray) -> np.ndarray:
        tick()
        side = np.concatenate([groups[k][0] for k in idx])
        cross = np.concatenate([groups[k][1] for k in idx])
        return np.array([side.mean() if side.size else math.nan,
                         cross.mean() if cross.size else math.nan])

    bounds = dist.cluster_bootstrap(len(groups), statistic, bootstrap,
                                    np.random.default_rng([seed, 2]))
    ci = {"sidewalk": _ci(bounds, 0), "crossing": _ci(bounds, 1)}
    by_condition = {}
    for cond, grp in crossings.groupby("condition", sort=True):
        by_condition[str(cond)] = walking_speeds(grp)
    ref_summary = {}
    rows = []
    for r in refs:
        d_side, d_cross = ws["sidewalk"] - r.sidewalk_mps, ws["crossing"] - r.crossing_mps
        ref_summary[r.name] = {
            "sidewalk_mps": r.sidewalk_mps, "crossing_mps": r.crossing_mps,
            "sidewalk_difference_mps": d_side, "crossing_difference_mps": d_cross,
            "sidewalk_in_ci95": _inside(r.sidewalk_mps, ci["sidewalk"]),
            "crossing_in_ci95": _inside(r.crossing_mps, ci["crossing"]),
            "reference_crossing_faster": r.crossing_mps > r.sidewalk_mps,
        }
        rows.append(_row(r.name, "walking_speed", "sidewalk_difference_mps", d_side, "m/s",
                         None, ws_counts["n_sidewalk_values"], ws["n_participants"]))
        rows.append(_row(r.name, "walking_speed", "crossing_difference_mps", d_cross, "m/s",
                         None, ws_counts["n_crossing_values"], ws["n_participants"]))
    speed_rows = [{"source": "this study", "kind": "measured", "condition": "all",
                   "sidewalk_mps": ws["sidewalk"], "sidewalk_sd_mps": ws["sidewalk_sd"],
                   "crossing_mps": ws["crossing"], "crossing_sd_mps": ws["crossing_sd"],
                   "sidewalk_ci95_low": ci["sidewalk"][0] if ci["sidewalk"] else math.nan,
                   "sidewalk_ci95_high": ci["sidewalk"][1] if ci["sidewalk"] else math.nan,
                   "crossing_ci95_low": ci["crossing"][0] if ci["crossing"] else math.nan,
                   "crossing_ci95_high": ci["crossing"][1] if ci["crossing"] else math.nan,
                   "n_crossings": ws["n_crossings"], "n_participants": ws["n_participants"]}]
    for cond, rec in by_condition.items():
        speed_rows.append({"source": "this study", "kind": "measured", "condition": cond,
                           "sidewalk_mps": rec["sidewalk"], "sidewalk_sd_mps": rec["sidewalk_sd"],
                           "crossing_mps": rec["crossing"], "crossing_sd_mps": rec["crossing_sd"],
                           "n_crossings": rec["n_crossings"],
                           "n_participants": rec["n_participants"]})
    for r in refs:
        speed_rows.append({"source": r.name, "kind": "reference", "condition": "",
                           "sidewalk_mps": r.sidewalk_mps,
                           "sidewalk_sd_mps": _nan(r.sidewalk_sd_mps),
                           "crossing_mps": r.crossing_mps,
                           "crossing_sd_mps": _nan(r.crossing_sd_mps)})
    speed_cols = ["source", "kind", "condition", "sidewalk_mps", "sidewalk_sd_mps",
                  "crossing_mps", "crossing_sd_mps", "sidewalk_ci95_low", "sidewalk_ci95_high",
                  "crossing_ci95_low", "crossing_ci95_high", "n_crossings", "n_participants"]
    summary: dict[str, Any] = {
        "walking_speed_mps": ws,
        "walking_speed_counts": ws_counts,
        "walking_speed_definition": SPEED_METHOD,
        "walking_speed_reference_note": WALKING_SPEED_NOTE,
        "walking_speed_ci95": ci,
        "walking_speed_by_condition": by_condition,
        "walking_speed_test": test,
        "walking_speed_references": ref_summary,
    }
    return {"summary": summary, "table": pd.DataFrame(rows),
            "speed_table": pd.DataFrame(speed_rows, columns=speed_cols),
            "participants": parts}


def _inside(val: float, ci: list[float] | None) -> bool | None:
    return None if ci is None else bool(ci[0] <= val <= ci[1])


def _nan(val: float | None) -> float:
    return math.nan if val is None else float(val)


def _csv(df: pd.DataFrame) -> str:
    return df.to_csv(index=False, float_format="%.10g", lineterminator="\n")


def write_comparison(result: Comparison, folder: Path) -> list[Path]:
    """Write comparison.json, the CSVs and the figures into ``folder``; return the paths."""
    ComparisonResult.from_summary(result.summary).save(folder / "comparison.json")
    write_text_atomic(folder / "comparison.csv", _csv(result.comparison_table))
    write_text_atomic(folder / "walking_speed.csv", _csv(result.speed_table))
    write_text_atomic(folder / "walking_speed_participants.csv", _csv(result.participants))
    write_text_atomic(folder / "gap_bins.csv", _csv(result.gap_bins))
    study = plots.study_label(result.summary["data_origin"])
    unit = result.gap_sample.unit
    plots.plot_gap_cdf(result.gap_sample, result.gap_references, result.summary["kl_divergence"],
                       result.hdv_sample, folder / "gap_cdf.png", study,
                       (result.summary.get("hdv_study") or {}).get("hdv_label") or "HDV study")
    plots.plot_acceptance_curve(result.summary["acceptance_curve"], result.curve_references,
                                folder / "acceptance_curve.png", study, unit)
    plots.plot_walking_speed(result.summary["walking_speed_mps"], result.speed_references,
                             result.summary["walking_speed_test"], folder / "walking_speed.png",
                             study, unit)
    write_json(folder / "params.json", {
        "stage": "compare",
        "params": result.summary.get("parameters", {}),
        "inputs": {**result.summary.get("inputs", {}),
                   **{f"reference:{r['name']}": {"file": r["file"], "sha256": r["sha256"]}
                      for r in result.summary["references"]}},
        "compared": result.summary.get("compared"),
        "versions": result.summary["versions"],
    })
    return [folder / name for name in OUTPUT_FILES]


def _origin(folder: Path) -> str:
    """"simulated" when the features report saw simulator truth, else "recorded";
    "unknown" without one. Anything in its place (a pipe, a device, a folder, a broken
    link) is refused by the loader, not taken for an absent report (the study's label)."""
    path = folder / FeaturesReport.FILE
    present = path.exists() or path.is_symlink()
    return FeaturesReport.load(path).origin() if present else "unknown"


def _check_hdv_is_another_study(study: Study, other: Study) -> None:
    """``--hdv`` naming the study compared (the same folder, or a copy of its crossings
    table): every KL divergence against it is 0 and the figures show one study twice,
    labelled as two. Said in one warning naming both files (a test of the pipeline may
    compare a study with itself on purpose)."""
    mine = (study.source.get("tables") or {}).get("crossings") or {}
    theirs = (other.source.get("tables") or {}).get("crossings") or {}
    if mine.get("sha256") and mine.get("sha256") == theirs.get("sha256"):
        same = ("is the study's own" if mine.get("file") == theirs.get("file")
                else f"holds the same bytes as the study's {mine.get('file')}")
        warnings.warn(PedcliWarning(
            f"{theirs.get('file')}: --hdv: this crossings table {same}: the study is "
            "compared with itself (every KL divergence 0); name the human-driven-vehicle "
            "study's features folder"), stacklevel=2)


def load_study(features: str | Path, tables: Sequence[TableSpec] = (CROSSINGS, GAPS,
                                                                     ACTIONS_TABLE)) -> Study:
    """Read and check a features folder's tables (or those beside a crossings.parquet)."""
    given = Path(features)
    folder = given.parent if given.is_file() else given
    frames: dict[str, pd.DataFrame] = {}
    inputs: dict[str, Any] = {}
    files: dict[str, Any] = {}
    for spec in tables:
        path = given if spec is CROSSINGS and given.is_file() else find_table(folder, spec)
        read = fingerprint([path])  # the version read
        df = read_table(path, spec)
        check_unique_rows(df, spec.name, path)
        frames[spec.name] = check_crossings(df, path) if spec is CROSSINGS else df
        check_finite(frames[spec.name], spec, path)
        inputs[spec.name] = {"file": path.name, "sha256": file_sha256(path)}
        check_unchanged(read)  # the hash names the version the table came from
        files[spec.name] = {"file": os.path.abspath(path), "sha256": inputs[spec.name]["sha256"]}
    return Study(crossings=frames["crossings"], gaps=frames.get("gaps"),
                 actions=frames.get("actions"), origin=_origin(folder), inputs=inputs,
                 source={"folder": os.path.abspath(folder), "tables": files})


def run_compare(features: str | Path, out: str | Path, config: CompareConfig | None = None,
                *, progress: ProgressFn | None = None, **options: Any) -> Comparison:
    """``pedcli compare``: read FEATURES (and HDV_FEATURES), compare, write outputs atomically.

    ``config`` holds the options (checked here, once); ``options`` are its fields as keyword
    arguments instead (``run_compare(f, o, seed=3, hdv=other)``): ``references`` shipped
    names or YAML paths (default: every shipped reference), ``hdv`` the features folder of
    the human-driven-vehicle study (its crossings.parquet), the bootstrap and the KL bins.
    """
    if config is not None and options:
        raise TypeError("run_compare: give a CompareConfig or its fields, not both")
    cfg = (config if config is not None else CompareConfig(**options)).check()
    check_out(out, "compare", inputs=[features, *(r for r in cfg.references or ()
                                                   if Path(r).exists())])
    refs = load_references(cfg.references)
    study = load_study(features)
    if cfg.simulated:  # the user knows better than the features report (truth stripped)
        study.origin = "simulated"
    other = None if cfg.hdv is None else load_study(cfg.hdv, (CROSSINGS,))
    if other is not None:
        _check_hdv_is_another_study(study, other)
    result = compare_study(study, refs, hdv=other, seed=cfg.seed, bootstrap=cfg.bootstrap,
                           binning=cfg.binning, progress=progress)
    result.summary["parameters"] = cfg.parameters([r.name for r in refs])
    with atomic_outputs(out, "compare") as staging:
        write_comparison(result, staging)
    result.files = [Path(out) / name for name in OUTPUT_FILES]
    return result
