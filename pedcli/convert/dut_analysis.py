"""Why the hybrid model wins or loses on the DUT clips: errors by predicted transition.

``python -m pedcli.convert.dut_analysis RESULTS --out DIR`` reads the stage outputs of
``pipelines/dut.yaml`` under ``RESULTS`` (``predictions/``, ``features/``, ``logs/``) and
writes ``dut_breakdown.{json,csv,md}`` (the Markdown also holds ``pedcli evaluate``'s tables
by horizon and by origin state, for docs/dut.md):

- **by transition**: every prediction origin whose measured track covers the whole horizon
  (the protocol of ``pedcli evaluate``) is grouped by its discrete state at the origin and the
  sequence of states of the hybrid model's most likely future (``approach>wait``: the
  automaton stopped the pedestrian at the crosswalk line). Per group: origins, ADE at 3 s and
  at the horizon and FDE at the horizon of the hybrid and the constant-velocity model (same
  filter, same origins), and the group's share of the total ADE difference (positive: the
  hybrid is worse). Groups whose future never leaves the origin state predict exactly what CV
  predicts (difference 0): the hybrid can only gain or lose through its transitions.
- **gap model**: which model file predict used (``file``, ``sha256``, as the predict
  stage's ``params.json`` names it; null without one), how often it was asked (gap
  evaluations in all K + 1 futures of all origins, from the same file) and how often it
  accepted.
- **observed behaviour** (features stage): crossings and how long people waited before them,
  evaluated gaps and how many were accepted, how many had a next approaching vehicle at all,
  and the speed of the cars that drive through the crosswalk (convert report).
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from pedcli.errors import InputError, PedcliWarning
from pedcli.io.atomic import atomic_outputs, write_text_atomic
from pedcli.io.files import check_regular
from pedcli.io.outdir import check_out
from pedcli.io.parquet_footer import verify_parquet
from pedcli.results import DutBreakdown, TrajectoryMetrics, TrajectoryMetricsByState

KEY = ["session_id", "pedestrian_id", "origin_s"]


def _read(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise InputError("missing; run pipelines/dut.yaml first", path)
    verify_parquet(path)  # a damaged footer can abort or hang pyarrow
    try:
        return pd.read_parquet(path)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise InputError(f"not a readable Parquet table: {exc}", path) from exc


def _report_clips(rep: dict[str, Any], path: Path) -> list[dict[str, Any]]:
    """The clips of convert_report.json, each with the two entries the breakdown reads."""
    clips = rep.get("clips", [])
    ok = isinstance(clips, list) and all(
        isinstance(c, dict) and isinstance(c.get("crosswalk_vehicles"), list)
        and isinstance(c.get("crosswalk_vehicle_speed_mps"), dict)
        and "median" in c["crosswalk_vehicle_speed_mps"] for c in clips)
    if not ok:
        raise InputError("clips: expected a list of clip entries with crosswalk_vehicles and "
                         "crosswalk_vehicle_speed_mps.median (the report of `pedcli convert "
                         "dut`)", path)
    return clips


def _read_json(path: Path) -> dict[str, Any]:
    """A JSON object file of an earlier stage (InputError naming it when unreadable)."""
    check_regular(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        raise InputError(f"not a readable JSON file: {exc}", path) from exc
    if not isinstance(data, dict):
        raise InputError(f"expected a JSON object, found {type(data).__name__}", path)
    return data


def transition_table(pred: pd.DataFrame, horizon_s: float,
                     mid_s: float = 3.0) -> tuple[pd.DataFrame, int]:
    """Per (origin state, hybrid state sequence): origins and errors of hybrid and CV (m).

    ``pred``: the PREDICTIONS table. Only origins with truth up to ``horizon_s`` count.
    Returns the table and the number of origins.
    """
    ml = pred[pred["sample"] == 0]
    hyb = ml[ml["model"] == "hybrid"]
    cv = ml[ml["model"] == "cv"]
    cols = [*KEY, "horizon_s"]
    j = hyb.merge(cv[[*cols, "x_m", "y_m"]], on=cols, suffixes=("", "_cv"))
    seq = (j.sort_values("horizon_s").groupby(KEY, sort=True)["state"]
           .agg(lambda s: ">".join(pd.unique(s))).rename("sequence"))
    truth = j.dropna(subset=["true_x_m", "true_y_m"])
    covered = truth.groupby(KEY)["horizon_s"].max()
    full = covered[covered >= horizon_s - 1e-6].index
    t = truth.set_index(KEY).loc[full].reset_index()
    t["e_h"] = np.hypot(t["x_m"] - t["true_x_m"], t["y_m"] - t["true_y_m"])
    t["e_cv"] = np.hypot(t["x_m_cv"] - t["true_x_m"], t["y_m_cv"] - t["true_y_m"])
    g = t.groupby(KEY)
    mid = t[t["horizon_s"] <= mid_s + 1e-6].groupby(KEY)
    end = t[np.isclose(t["horizon_s"], horizon_s)].set_index(KEY)
    per = pd.DataFrame({
        "origin_state": g["origin_state"].first(),
        f"ade{mid_s:g}_hybrid_m": mid["e_h"].mean(), f"ade{mid_s:g}_cv_m": mid["e_cv"].mean(),
        "ade_hybrid_m": g["e_h"].mean(), "ade_cv_m": g["e_cv"].mean(),
        "fde_hybrid_m": end["e_h"], "fde_cv_m": end["e_cv"],
    }).join(seq)
    per["diff"] = per["ade_hybrid_m"] - per["ade_cv_m"]
    total = float(per["diff"].sum())
    tab = per.groupby(["origin_state", "sequence"], sort=True).agg(
        origins=("diff", "size"),
        **{f"ade{mid_s:g}_hybrid_m": (f"ade{mid_s:g}_hybrid_m", "mean"),
           f"ade{mid_s:g}_cv_m": (f"ade{mid_s:g}_cv_m", "mean")},
        ade_hybrid_m=("ade_hybrid_m", "mean"), ade_cv_m=("ade_cv_m", "mean"),
        fde_hybrid_m=("fde_hybrid_m", "mean"), fde_cv_m=("fde_cv_m", "mean"),
        ade_diff_sum_m=("diff", "sum"),
    ).reset_index()
    tab["share_of_ade_difference"] = tab["ade_diff_sum_m"] / total if total else math.nan
    tab = tab.sort_values(["origins"], ascending=False, kind="stable").reset_index(drop=True)
    return tab, len(per)


def observed_behaviour(features: Path, convert_report: Path) -> dict[str, Any]:
    """Crossings, waits, gaps and car speeds measured on the clips themselves."""
    crossings = _read(features / "crossings.parquet")
    gaps = _read(features / "gaps.parquet")
    actions = _read(features / "actions.parquet")
    rep = _read_json(convert_report) if convert_report.is_file() else {}
    clips = _report_clips(rep, convert_report)
    speeds = [c["crosswalk_vehicle_speed_mps"]["median"] for c in clips]
    wait = crossings["wait_time_s"].dropna()
    return {
        "pedestrians": int(actions.groupby(["session_id", "pedestrian_id"]).ngroups),
        "samples_by_action": {str(k): int(v) for k, v in actions["action"].value_counts().items()},
        "crossings": len(crossings),
        "crossings_waited_over_0_5_s": int((wait > 0.5).sum()),
        "wait_time_s": {"median": float(wait.median()) if len(wait) else math.nan,
                        "max": float(wait.max()) if len(wait) else math.nan},
        "crossing_speed_mps_mean": float(crossings["crossing_speed_mps"].mean()),
        "crossings_with_a_vehicle": int(crossings["accepted_gap_s"].notna().sum()),
        "crossings_vehicle_stopped": int(crossings["vehicle_stopped"].fillna(False).sum()),
        "gaps_evaluated": len(gaps),
        "gaps_accepted": int(gaps["accepted"].sum()),
        "gaps_with_a_next_approaching_vehicle": int(gaps["av_distance_m"].notna().sum()),
        "crosswalk_cars": sum(len(c["crosswalk_vehicles"]) for c in clips),
        "crosswalk_car_median_speed_mps_by_clip": speeds,
    }


METRICS = ("ade_m", "fde_m", "rmse_m")


def clip_group_comparison(pred: pd.DataFrame, horizon_s: float, sessions: list[str],
                          horizons_s: tuple[float, ...] = (1, 2, 3, 4, 5)
                          ) -> list[dict[str, Any]]:
    """Hybrid vs CV on the origins of ``sessions`` only, by horizon (rows as
    :func:`model_comparison`), with ``pedcli evaluate``'s definitions and selection (origins
    measured over the whole ``horizon_s``; most likely future)."""
    ml = pred[(pred["sample"] == 0) & pred["session_id"].isin(sessions)]
    ml = ml.dropna(subset=["true_x_m", "true_y_m"])
    covered = ml.groupby([*KEY, "model"])["horizon_s"].transform("max")
    ml = ml[covered >= horizon_s - 1e-6]
    err = np.hypot(ml["x_m"] - ml["true_x_m"], ml["y_m"] - ml["true_y_m"])
    d = ml.assign(e=err)
    rows = []
    for h in horizons_s:
        if h > horizon_s + 1e-9:
            continue
        upto = d[d["horizon_s"] <= h + 1e-6]
        for model in ("cv", "hybrid"):
            u = upto[upto["model"] == model]
            if u.empty:
                continue
            per = u.groupby(KEY)["e"]
            at = u[np.isclose(u["horizon_s"], h)]
            rows.append({"model": model, "horizon_s": float(h), "ade_m": float(per.mean().mean()),
                         "fde_m": float(at["e"].mean()),
                         "rmse_m": float(np.sqrt((u["e"] ** 2).mean())),
                         "n": int(per.ngroups)})
    return model_comparison(rows)


def model_comparison(rows: list[dict[str, Any]], keys: tuple[str, ...] = ()
                     ) -> list[dict[str, Any]]:
    """Hybrid against constant velocity per (keys..., horizon) from ``pedcli evaluate`` rows.

    ``rows``: the ``rows`` of ``trajectory_metrics.json`` (or ``..._by_state.json`` with
    ``keys=("origin_state",)``). Per group: each metric of both models, the difference
    hybrid - CV (m) and its ratio to CV (``*_diff_pct``, percent), and ``n`` origins.
    """
    groups: dict[tuple[Any, ...], dict[str, dict[str, Any]]] = {}
    for r in rows:
        g = (*[r.get(k) for k in keys], float(r["horizon_s"]))
        groups.setdefault(g, {})[str(r["model"])] = r
    out = []
    for g in sorted(groups, key=lambda t: tuple(str(x) if isinstance(x, str) else x
                                                for x in t)):
        m = groups[g]
        if "cv" not in m or "hybrid" not in m:
            continue
        row: dict[str, Any] = dict(zip([*keys, "horizon_s"], g, strict=True))
        for k in METRICS:
            c, h = float(m["cv"][k]), float(m["hybrid"][k])
            row[f"{k[:-2]}_cv_m"] = c
            row[f"{k[:-2]}_hybrid_m"] = h
            row[f"{k[:-2]}_diff_m"] = h - c
            row[f"{k[:-2]}_diff_pct"] = (h / c - 1.0) * 100.0 if c > 0 else math.nan
        row["n"] = int(m["hybrid"]["n"])
        out.append(row)
    return out


def goal_check(by_horizon: list[dict[str, Any]], at_s: float = 3.0) -> dict[str, Any]:
    """Issue 9's goal on ADE: hybrid no worse than CV at ``at_s`` and better beyond."""
    at = [r for r in by_horizon if math.isclose(r["horizon_s"], at_s)]
    beyond = [r for r in by_horizon if r["horizon_s"] > at_s + 1e-9]
    no_worse = bool(at) and at[0]["ade_hybrid_m"] <= at[0]["ade_cv_m"]
    better = {f"{r['horizon_s']:g}": r["ade_hybrid_m"] < r["ade_cv_m"] for r in beyond}
    return {"metric": "ADE of the most likely future", "at_s": at_s,
            "no_worse_at": no_worse, "better_beyond": better,
            "met": no_worse and bool(better) and all(better.values())}


def tuning_phrase(tuned: list[str]) -> str:
    """How a table of the held-out clips names the clips the automaton was tuned on: none of
    them may be here (a pipeline naming clips 01-05 run on clips 11-17)."""
    if not tuned:
        return ("no clip here was used to choose the automaton's parameters (its tuning "
                "clips are not among them)")
    return f"a parameter of the automaton was chosen on {', '.join(map(str, tuned))}"


def _warn_absent_tuning(tuning: list[str], sessions: list[str], path: Path) -> None:
    """A warning for tuning clips the predictions do not hold (a pipeline may name clips
    01-05 on purpose: on other clips every one is then held out, which the warning says)."""
    absent = [x for x in tuning if x not in set(sessions)]
    if absent:
        rest = ("no tuning clip is here: every clip is held out" if len(absent) == len(tuning)
                else "those are ignored")
        warnings.warn(PedcliWarning(
            f"{path}: --tuning-clips {', '.join(absent)} not among the predicted clips "
            f"({', '.join(sessions)}); {rest}"), stacklevel=3)


def breakdown(results: str | Path, tuning_sessions: list[str] | None = None) -> dict[str, Any]:
    """The whole breakdown as a JSON-able dict (see the module docstring).

    ``tuning_sessions``: clips used to choose a parameter of the automaton; the comparison is
    then also given on the other (held-out) clips alone, with the goal check there.
    """
    root = Path(results)
    pred_dir = root / "predictions"
    pred = _read(pred_dir / "predictions.parquet")
    params_path = pred_dir / "params.json"
    params = _read_json(params_path) if params_path.is_file() else {}
    horizon = float(params.get("protocol", {}).get("horizon_s", pred["horizon_s"].max()))
    tab, n = transition_table(pred, horizon)
    split: dict[str, Any] = {}
    if tuning_sessions:
        allsess = sorted(str(x) for x in pred["session_id"].unique())
        held = [x for x in allsess if x not in set(tuning_sessions)]
        tuned = [x for x in allsess if x in set(tuning_sessions)]
        _warn_absent_tuning(tuning_sessions, allsess, pred_dir / "predictions.parquet")
        by_h = clip_group_comparison(pred, horizon, held)
        split = {"held_out": {"sessions": held, "tuning_sessions": tuned, "by_horizon": by_h,
                              "goal": goal_check(by_h)},
                 "tuning": {"sessions": tuned,
                            "by_horizon": clip_group_comparison(pred, horizon, tuned)}}
    summary = params.get("summary", {})
    n_futures = summary.get("n_origins", 0) * (params.get("protocol", {}).get("samples", 0) + 1)
    return {
        "protocol": {"horizon_s": horizon, "mid_horizon_s": 3.0, "origins": n,
                     "selection": "origins with measured positions over the whole horizon "
                                  "(as pedcli evaluate); most likely futures (sample 0)",
                     "ade_diff": "hybrid minus constant velocity, summed over the origins "
                                 "of a group (m); share: of the sum over all origins"},
        "by_transition": tab.to_dict(orient="records"),
        "gap_model": {**_model_file(params),
                      "gap_evaluations": summary.get("n_gap_evaluations"),
                      "accepted_futures": summary.get("n_accepted_futures"),
                      "futures": n_futures, "origins": summary.get("n_origins"),
                      "origins_by_state": summary.get("origins_by_state")},
        "observed": observed_behaviour(root / "features", root / "logs" / "convert_report.json"),
        **evaluation_comparison(root / "evaluation"),
        **split,
    }


def _model_file(params: dict[str, Any]) -> dict[str, Any]:
    """The gap model predict used, as its params.json names it: ``file``, ``sha256``
    (None for a run without one, or text pedcli did not write)."""
    name, sha = params.get("model_file"), params.get("model_sha256")
    ok = isinstance(name, str) and isinstance(sha, str)
    return {"file": name if ok else None, "sha256": sha if ok else None}


def evaluation_comparison(evaluation: Path) -> dict[str, Any]:
    """Hybrid vs CV by horizon and by origin state, from ``pedcli evaluate``'s JSON files."""
    out: dict[str, Any] = {}
    m, s = evaluation / "trajectory_metrics.json", evaluation / "trajectory_metrics_by_state.json"
    if m.is_file():
        metrics = TrajectoryMetrics.load(m)
        out["evaluation_protocol"] = metrics.protocol
        params = evaluation / "params.json"
        if params.is_file():
            out["evaluation_protocol"] = {
                **out["evaluation_protocol"],
                "scoring": _read_json(params).get("scoring")}
        out["by_horizon"] = model_comparison(metrics.rows)
        out["goal"] = goal_check(out["by_horizon"])
    if s.is_file():
        out["by_state"] = model_comparison(TrajectoryMetricsByState.load(s).rows,
                                           ("origin_state",))
    return out


def evaluation_tables(evaluation: Path) -> str:
    """Markdown tables of ``pedcli evaluate``'s metrics: by horizon, and by origin state."""
    m = pd.read_csv(evaluation / "trajectory_metrics.csv")
    s = pd.read_csv(evaluation / "trajectory_metrics_by_state.csv")
    lines = ["| horizon (s) | ADE CV | ADE hybrid | FDE CV | FDE hybrid | RMSE CV | RMSE hybrid "
             "| minADE_K hybrid | hybrid - CV (ADE) |", "|" + "---|" * 9]
    for h in sorted(m["horizon_s"].unique()):
        c = m[(m["model"] == "cv") & (m["horizon_s"] == h)].iloc[0]
        y = m[(m["model"] == "hybrid") & (m["horizon_s"] == h)].iloc[0]
        lines.append(f"| {h:g} | {c.ade_m:.3f} | {y.ade_m:.3f} | {c.fde_m:.3f} | {y.fde_m:.3f} "
                     f"| {c.rmse_m:.3f} | {y.rmse_m:.3f} | {y.min_ade_m:.3f} "
                     f"| {y.ade_m - c.ade_m:+.3f} m ({(y.ade_m / c.ade_m - 1) * 100:+.1f} %) |")
    lines += ["", "| state at origin | origins | ADE@3 s CV | ADE@3 s hybrid | ADE@5 s CV "
              "| ADE@5 s hybrid | FDE@5 s CV | FDE@5 s hybrid |", "|" + "---|" * 8]
    hmax = float(m["horizon_s"].max())
    for st in ("approach", "wait", "cross", "walkaway"):
        def row(model: str, h: float, st: str = st) -> pd.Series:
            return s[(s["origin_state"] == st) & (s["model"] == model)
                     & np.isclose(s["horizon_s"], h)].iloc[0]
        if not ((s["origin_state"] == st).any()):
            continue
        lines.append(f"| {st} | {row('cv', 3).n} | {row('cv', 3).ade_m:.3f} "
                     f"| {row('hybrid', 3).ade_m:.3f} | {row('cv', hmax).ade_m:.3f} "
                     f"| {row('hybrid', hmax).ade_m:.3f} | {row('cv', hmax).fde_m:.3f} "
                     f"| {row('hybrid', hmax).fde_m:.3f} |")
    return "\n".join(lines) + "\n"


def _markdown(b: dict[str, Any]) -> str:
    cols = ["origin_state", "sequence", "origins", "ade3_hybrid_m", "ade3_cv_m", "ade_hybrid_m",
            "ade_cv_m", "fde_hybrid_m", "fde_cv_m", "ade_diff_sum_m", "share_of_ade_difference"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in b["by_transition"]:
        lines.append("| " + " | ".join(
            f"{r[c]:.3f}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    p = b["protocol"]
    return (f"Errors by predicted transition, horizon {p['horizon_s']:g} s ({p['origins']} "
            f"origins; {p['selection']}; ade3 = ADE up to 3 s; {p['ade_diff']}).\n\n"
            + "\n".join(lines) + "\n\n```json\n"
            + json.dumps({"gap_model": b["gap_model"], "observed": b["observed"]}, indent=2)
            + "\n```\n")


def _held_out_markdown(b: dict[str, Any]) -> str:
    held = b.get("held_out")
    if not held:
        return ""
    lines = ["", f"Held-out clips only ({', '.join(held['sessions'])}; "
             f"{tuning_phrase(held['tuning_sessions'])}):", "",
             "| horizon (s) | ADE CV | ADE hybrid | FDE CV | FDE hybrid | RMSE CV | RMSE hybrid "
             "| origins | hybrid - CV (ADE) |", "|" + "---|" * 9]
    for r in held["by_horizon"]:
        lines.append(f"| {r['horizon_s']:g} | {r['ade_cv_m']:.3f} | {r['ade_hybrid_m']:.3f} "
                     f"| {r['fde_cv_m']:.3f} | {r['fde_hybrid_m']:.3f} | {r['rmse_cv_m']:.3f} "
                     f"| {r['rmse_hybrid_m']:.3f} | {r['n']} | {r['ade_diff_m']:+.3f} m "
                     f"({r['ade_diff_pct']:+.1f} %) |")
    return "\n".join(lines) + "\n"


def write_breakdown(results: str | Path, out: str | Path,
                    tuning_sessions: list[str] | None = None) -> dict[str, Any]:
    """Compute :func:`breakdown` and write ``dut_breakdown.{json,csv,md}`` into ``out``."""
    check_out(out, "convert dut-breakdown", roots=[results])
    b = breakdown(results, tuning_sessions)
    ev = Path(results) / "evaluation"
    tables = evaluation_tables(ev) if (ev / "trajectory_metrics.csv").is_file() else ""
    with atomic_outputs(out, "convert dut-breakdown") as stage:
        DutBreakdown(**b).save(stage)
        write_text_atomic(stage / "dut_breakdown.csv",
                          pd.DataFrame(b["by_transition"]).to_csv(index=False,
                                                                  lineterminator="\n"))
        write_text_atomic(stage / "dut_breakdown.md", tables + _held_out_markdown(b) + "\n"
                          + _markdown(b))
    return b


if __name__ == "__main__":  # pragma: no cover - command-line use
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="the work folder of pipelines/dut.yaml (results/dut)")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    print(_markdown(write_breakdown(a.results, a.out)))
