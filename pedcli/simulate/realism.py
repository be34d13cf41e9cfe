"""Realism table: a simulated study through pedcli's own pipeline against a real gaps table.

``python -m pedcli.simulate.realism --participants 30 --seed 2020 --real GAPS.csv
--work DIR [--workers 2] [--holdout p08,p09,p10] [--markdown FILE]`` runs the commands a
user would (``pedcli simulate``, ``ingest``, ``features``; ``pedcli train --split random
--seed 0 --models svm,logreg --no-ranking`` on the simulated ``gaps.parquet`` and on the real
table) and compares:

- per Table II feature and class (accepted / rejected), the two-sample Kolmogorov-Smirnov
  statistic between the simulated gaps (as ``pedcli features`` measured them from the logs)
  and the real ones, against the whole real table and, with ``--holdout``, against its
  held-out participants (those the simulator's parameters were not fitted to) and the rest;
- the accepted share of the evaluated gaps;
- the waits before crossing (one per accepted gap), median and mean: simulated = the
  accepted gap's ``wait_time_s`` plus, when waiting, its ``crossing_delay_s`` (the wait to
  the crossing start); real = ``wait_time_s`` of the accepted rows (the released table
  accumulates the wait to the crossing start);
- real against real: the largest KS between disjoint groups of real participants (the
  held-out size and half against the rest, every split), the spread two real samples of
  those sizes have, against which a simulated-vs-real KS is read;
- F1 of the SVM and of logistic regression under the same ``pedcli train`` protocol, and on
  the real table with ``--causal-wait`` too (the released ``wait_time_s`` of a rejected gap
  runs to the gap's end, which leaks the gap's length; pedcli's features, and so the
  simulated table, measure the wait at the gap start);
- with ``--repeats N``, the same F1 figures over the random splits of seeds 0..N-1 (mean and
  sd, and the mean and sd of the per-seed svm - logreg difference): the acceptance reads
  seed 0 alone, one draw of a split whose sd between seeds is 0.03-0.08 F1 on 939 gaps.

The simulated results are a check of the pipeline, not a reproduction of the paper.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from pedcli.errors import InputError
from pedcli.simulate.fit_decision import load_gaps

#: The features compared (``wait_time_s`` is compared through the waits instead: the released
#: table's column is not causal).
KS_FEATURES = ("av_distance_m", "av_speed_mps", "gaze_ratio", "curb_distance_m",
               "cw_distance_m", "ped_speed_mps")
TRAIN_ARGS = ("--split", "random", "--seed", "0", "--models", "svm,logreg", "--no-ranking")
#: The acceptance bounds of issue #16: largest KS, accepted share, SVM F1 difference.
MAX_KS, SHARE_TOLERANCE, F1_TOLERANCE = 0.15, 0.03, 0.05


def _pedcli(*args: str) -> None:
    """Run one pedcli command (the installed CLI of this interpreter), quietly."""
    cmd = [sys.executable, "-m", "pedcli", *args, "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise InputError(f"{' '.join(args[:1])} failed: {done.stderr.strip()[-500:]}")


def run_pipeline(participants: int, seed: int, work: Path, workers: int) -> Path:
    """Simulate, ingest and extract features into ``work``; returns the features folder."""
    w = str(workers)
    _pedcli("simulate", "--participants", str(participants), "--seed", str(seed),
            "--out", str(work / "logs"), "--workers", w)
    _pedcli("ingest", str(work / "logs"), "--out", str(work / "tracks"), "--workers", w)
    _pedcli("features", str(work / "tracks"), "--out", str(work / "features"), "--workers", w)
    return work / "features"


def train_f1(gaps: Path, out: Path, causal_wait: bool = False) -> dict[str, float]:
    """F1 of svm and logreg from ``pedcli train`` (:data:`TRAIN_ARGS`, plus
    ``--causal-wait`` when asked) on a gaps table."""
    _pedcli("train", str(gaps), "--out", str(out), *TRAIN_ARGS,
            *(["--causal-wait"] if causal_wait else []))
    metrics = json.loads((out / "classifier_metrics.json").read_text(encoding="utf-8"))
    return {name: float(metrics["models"][name]["f1"]) for name in ("svm", "logreg")}


def ks_table(sim: pd.DataFrame, real: pd.DataFrame) -> pd.DataFrame:
    """KS statistic (and sample sizes) per feature and class, simulated vs real."""
    rows = []
    for feat in KS_FEATURES:
        for acc in (True, False):
            a = sim.loc[sim["accepted"] == acc, feat].dropna().to_numpy(dtype=np.float64)
            b = real.loc[real["accepted"] == acc, feat].dropna().to_numpy(dtype=np.float64)
            ks = float(stats.ks_2samp(a, b).statistic) if len(a) and len(b) else float("nan")
            rows.append({"feature": feat, "gaps": "accepted" if acc else "rejected",
                         "ks": ks, "n_sim": len(a), "n_real": len(b),
                         "sim_p50": float(np.median(a)) if len(a) else float("nan"),
                         "real_p50": float(np.median(b)) if len(b) else float("nan")})
    return pd.DataFrame(rows)


def summary(gaps: pd.DataFrame, waits: np.ndarray) -> dict[str, float]:
    """Gaps, accepted share, wait median and mean (s)."""
    return {"gaps": len(gaps), "accepted_share": float(gaps["accepted"].mean()),
            "wait_median_s": float(np.median(waits)) if len(waits) else float("nan"),
            "wait_mean_s": float(np.mean(waits)) if len(waits) else float("nan")}


def real_vs_real(real: pd.DataFrame, group_size: int,
                 max_splits: int = 500) -> dict[str, float]:
    """The largest KS (over :data:`KS_FEATURES` x class) between disjoint groups of real
    participants: every way (up to ``max_splits``, in lexicographic order) of taking
    ``group_size`` participants against the rest. The spread two real samples of those
    sizes already have, to read a simulated-vs-real KS against."""
    ids = sorted(real["participant_id"].unique())
    if not 0 < group_size < len(ids):
        raise InputError(f"real vs real: {group_size} of {len(ids)} participants")
    worst = []
    for held in itertools.islice(itertools.combinations(ids, group_size), max_splits):
        mask = real["participant_id"].isin(held)
        worst.append(float(ks_table(real[mask], real[~mask])["ks"].max()))
    w = np.asarray(worst)
    return {"group_size": group_size, "participants": len(ids), "splits": len(w),
            "largest_ks_min": float(w.min()), "largest_ks_p10": float(np.quantile(w, 0.1)),
            "largest_ks_median": float(np.median(w)),
            "share_within_bound": float(np.mean(w <= MAX_KS))}


def compare(features_dir: Path, real_csv: Path, holdout: list[str]) -> dict[str, Any]:
    """KS tables and summaries of the simulated features against the real table (all rows,
    held-out participants, fitted participants)."""
    sim = pd.read_parquet(features_dir / "gaps.parquet")
    sim["accepted"] = sim["accepted"].astype(bool)
    acc = sim[sim["accepted"]]
    sim_waits = (acc["wait_time_s"] + acc["crossing_delay_s"].where(acc["wait_time_s"] > 0, 0.0))
    real = load_gaps(real_csv)
    parts = {"all": real}
    if holdout:
        held = real["participant_id"].isin(holdout)
        parts["held_out"] = real[held]
        parts["fitted"] = real[~held]
    out: dict[str, Any] = {
        "simulated": summary(sim, sim_waits.dropna().to_numpy(dtype=np.float64)),
        "real": {}, "ks": {}}
    for name, df in parts.items():
        acc_waits = df.loc[df["accepted"], "wait_time_s"].to_numpy(dtype=np.float64)
        out["real"][name] = summary(df, acc_waits)
        out["ks"][name] = ks_table(sim, df).to_dict(orient="records")
    n_ids = real["participant_id"].nunique()
    sizes = sorted({len(holdout) or n_ids // 2, n_ids // 2} - {0, n_ids})
    out["real_vs_real"] = [real_vs_real(real, k) for k in sizes]
    if holdout:
        held = real["participant_id"].isin(holdout)
        out["real_vs_real_holdout"] = float(ks_table(real[held], real[~held])["ks"].max())
    return out


def train_f1_repeats(gaps: Path, out: Path, repeats: int,
                     causal_wait: bool = False) -> dict[str, float]:
    """Mean and sd over the random splits of seeds 0..repeats-1 of the svm and logreg F1 and
    of their per-seed difference (keys ``svm``, ``svm_sd``, ``logreg``, ``logreg_sd``,
    ``gap``, ``gap_sd``, ``repeats``)."""
    _pedcli("train", str(gaps), "--out", str(out), *TRAIN_ARGS, "--repeats", str(repeats),
            *(["--causal-wait"] if causal_wait else []))
    metrics = json.loads((out / "classifier_metrics.json").read_text(encoding="utf-8"))
    per = {m: np.array([e["f1"] for e in metrics["per_evaluation"][m]], dtype=np.float64)
           for m in ("svm", "logreg")}
    diff = per["svm"] - per["logreg"]
    return {"svm": float(per["svm"].mean()), "svm_sd": _sd(per["svm"]),
            "logreg": float(per["logreg"].mean()), "logreg_sd": _sd(per["logreg"]),
            "gap": float(diff.mean()), "gap_sd": _sd(diff), "repeats": float(len(diff))}


def _sd(a: np.ndarray) -> float:
    """Sample sd (0 for one value)."""
    return float(np.std(a, ddof=1)) if len(a) > 1 else 0.0


def acceptance(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The four acceptance points, each against every real part the result holds (the F1
    points against the whole table only: the train runs are on it): ``point``, ``part``,
    ``simulated``, ``real``, ``bound`` and ``holds``."""
    rows: list[dict[str, Any]] = []
    share = result["simulated"]["accepted_share"]
    for part, ks in result["ks"].items():
        worst = max(ks, key=lambda r: r["ks"])
        rows.append({"point": f"largest KS <= {MAX_KS}", "part": part,
                     "simulated": worst["ks"], "real": None,
                     "bound": f"{worst['feature']} {worst['gaps']}",
                     "holds": bool(worst["ks"] <= MAX_KS)})
        real_share = result["real"][part]["accepted_share"]
        rows.append({"point": f"accepted share within +-{SHARE_TOLERANCE}", "part": part,
                     "simulated": share, "real": real_share, "bound": "",
                     "holds": bool(abs(share - real_share) <= SHARE_TOLERANCE)})
    f1s, f1r = result["f1_simulated"], result["f1_real"]
    rows.append({"point": f"F1 svm, sim - real within +-{F1_TOLERANCE}", "part": "all",
                 "simulated": f1s["svm"], "real": f1r["svm"], "bound": "",
                 "holds": bool(abs(f1s["svm"] - f1r["svm"]) <= F1_TOLERANCE)})
    gap_sim, gap_real = f1s["svm"] - f1s["logreg"], f1r["svm"] - f1r["logreg"]
    rows.append({"point": "svm - logreg F1, sim >= real", "part": "all",
                 "simulated": gap_sim, "real": gap_real, "bound": "",
                 "holds": bool(gap_sim >= gap_real)})
    return rows


def _acceptance_md(rows: list[dict[str, Any]]) -> list[str]:
    """The acceptance rows as Markdown table lines."""
    def num(v: float | None) -> str:
        return "" if v is None else f"{v:.3f}"
    return ["| acceptance point | real part | simulated | real | worst cell | holds |",
            "|---|---|---|---|---|---|",
            *[f"| {r['point']} | {r['part']} | {num(r['simulated'])} | {num(r['real'])} | "
              f"{r['bound']} | {'yes' if r['holds'] else 'no'} |" for r in rows]]


def markdown(result: dict[str, Any]) -> str:
    """The realism table (Markdown) of a :func:`realism` result."""
    ks = {k: pd.DataFrame(v) for k, v in result["ks"].items()}
    base = ks["all"][["feature", "gaps"]].copy()
    for name, df in ks.items():
        base[f"KS vs {name}"] = df["ks"].round(3)
    base["sim p50"] = ks["all"]["sim_p50"].round(2)
    base["real p50"] = ks["all"]["real_p50"].round(2)
    lines = [*_md_rows(base), "",
             "| | simulated | real (all) | " + " | ".join(
                 f"real ({k})" for k in result["real"] if k != "all") + " |",
             "|---|---|---|" + "---|" * (len(result["real"]) - 1)]
    sims, reals = result["simulated"], result["real"]
    for key in ("gaps", "accepted_share", "wait_median_s", "wait_mean_s"):
        vals = [sims[key], *[reals[k][key] for k in reals]]
        lines.append(f"| {key} | " + " | ".join(_fmt(v) for v in vals) + " |")
    f1s, f1r, f1c = result["f1_simulated"], result["f1_real"], result["f1_real_causal"]
    for m in ("svm", "logreg"):
        lines.append(f"| F1 {m} (train --split random --seed 0) | {f1s[m]:.3f} | "
                     f"{f1r[m]:.3f} |" + " |" * (len(reals) - 1))
    for m in ("svm", "logreg"):
        lines.append(f"| F1 {m}, real with --causal-wait | | {f1c[m]:.3f} |"
                     + " |" * (len(reals) - 1))
    lines += _repeats_md(result)
    lines += _real_vs_real_md(result)
    if "acceptance" in result:
        lines += ["", *_acceptance_md(result["acceptance"])]
    return "\n".join(lines) + "\n"


def _repeats_md(result: dict[str, Any]) -> list[str]:
    """F1 over seeds 0..N-1 (``--repeats``): mean ± sd per table; context for the seed-0
    acceptance points, not one of them."""
    rep = result.get("f1_repeats")
    if not rep:
        return []
    n = int(rep["simulated"]["repeats"])
    lines = ["", f"| train --split random, seeds 0-{n - 1} (mean ± sd) | svm F1 | logreg F1 | "
                 "svm - logreg |", "|---|---|---|---|"]
    names = {"simulated": "simulated", "real": "real (all)",
             "real_causal": "real (all), --causal-wait"}
    for key, label in names.items():
        r = rep[key]
        lines.append(f"| {label} | {r['svm']:.3f} ± {r['svm_sd']:.3f} | "
                     f"{r['logreg']:.3f} ± {r['logreg_sd']:.3f} | "
                     f"{r['gap']:.3f} ± {r['gap_sd']:.3f} |")
    return lines


def _real_vs_real_md(result: dict[str, Any]) -> list[str]:
    """Real against real: the largest KS between disjoint groups of real participants."""
    rows = result.get("real_vs_real", [])
    if not rows:
        return []
    lines = ["", "| real vs real: largest KS, k participants vs the rest | splits | min | "
                 f"10 % | median | share <= {MAX_KS} |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| k = {r['group_size']} of {r['participants']} | {r['splits']} | "
                     f"{r['largest_ks_min']:.3f} | {r['largest_ks_p10']:.3f} | "
                     f"{r['largest_ks_median']:.3f} | {r['share_within_bound']:.3f} |")
    if "real_vs_real_holdout" in result:
        lines.append(f"| held-out participants vs the rest | 1 | "
                     f"{result['real_vs_real_holdout']:.3f} | | | |")
    return lines


def _md_rows(df: pd.DataFrame) -> list[str]:
    """A DataFrame as Markdown table lines."""
    cols = [str(c) for c in df.columns]
    rows = [" | ".join(str(v) for v in r) for r in df.itertuples(index=False)]
    return ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols),
            *[f"| {r} |" for r in rows]]


def _fmt(v: float) -> str:
    return f"{v:.0f}" if float(v).is_integer() else f"{v:.3f}"


def realism(participants: int, seed: int, real_csv: Path, work: Path, workers: int = 1,
            holdout: list[str] | None = None, reuse_real: bool = False,
            repeats: int = 1) -> dict[str, Any]:
    """Run the pipeline on a simulated study and compare it with ``real_csv`` (see module).
    ``reuse_real``: read the real table's F1 from an earlier run's ``work/train_real`` and
    ``work/train_real_causal``. ``repeats`` > 1: also the F1 over seeds 0..repeats-1."""
    features_dir = run_pipeline(participants, seed, work, workers)
    result = {"participants": participants, "seed": seed, "real": str(real_csv),
              "holdout": holdout or [], **compare(features_dir, real_csv, holdout or [])}
    result["f1_simulated"] = train_f1(features_dir / "gaps.parquet", work / "train_sim")
    for key, folder, causal in (("f1_real", "train_real", False),
                                ("f1_real_causal", "train_real_causal", True)):
        real_out = work / folder
        if reuse_real and (real_out / "classifier_metrics.json").exists():
            metrics = json.loads((real_out / "classifier_metrics.json").read_text("utf-8"))
            result[key] = {m: float(metrics["models"][m]["f1"]) for m in ("svm", "logreg")}
        else:
            result[key] = train_f1(real_csv, real_out, causal)
    if repeats > 1:
        gaps = features_dir / "gaps.parquet"
        result["f1_repeats"] = {
            "simulated": train_f1_repeats(gaps, work / "train_sim_repeats", repeats),
            "real": train_f1_repeats(real_csv, work / "train_real_repeats", repeats),
            "real_causal": train_f1_repeats(real_csv, work / "train_real_causal_repeats",
                                            repeats, causal_wait=True)}
    ks_all = pd.DataFrame(result["ks"]["all"])
    result["max_ks_all"] = float(ks_all["ks"].max())
    result["acceptance"] = acceptance(result)
    return result


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Simulated study vs a real gaps table")
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--seed", type=int, default=2020)
    ap.add_argument("--real", required=True, type=Path, help="real gaps table (CSV)")
    ap.add_argument("--work", required=True, type=Path, help="folder for the pipeline outputs")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--holdout", default="", help="comma list of held-out participant ids")
    ap.add_argument("--markdown", type=Path, default=None, help="write the table here too")
    ap.add_argument("--reuse-real", action="store_true",
                    help="reuse the real table's F1 from an earlier run in --work")
    ap.add_argument("--repeats", type=int, default=1,
                    help="also train over seeds 0..N-1 (mean ± sd; context, not acceptance)")
    args = ap.parse_args(argv)
    holdout = [p for p in args.holdout.split(",") if p]
    result = realism(args.participants, args.seed, args.real, args.work, args.workers, holdout,
                     args.reuse_real, args.repeats)
    (args.work / "realism.json").write_text(json.dumps(result, indent=2) + "\n",
                                            encoding="utf-8")
    md = markdown(result)
    print(md)
    if args.markdown:
        args.markdown.write_text(md, encoding="utf-8")


if __name__ == "__main__":
    main()
