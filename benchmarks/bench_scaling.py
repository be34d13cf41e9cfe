"""Cost against study size: ingest and predict wall time for 3, 10, 30, 100 participants.

    python benchmarks/bench_scaling.py [--sizes 3 10 30 100] [--seed 1] [--stride-s 1.0]
                                       [--budget-s 900] [--out benchmarks/results]

For each size it simulates the study (``pedcli simulate --participants N``, MCAP, not timed),
then times (wall clock, ``--workers 1``, in-process) :func:`pedcli.ingest.ingest` of the MCAP
logs and :func:`pedcli.predict.stage.run_predict` (hybrid + CV, default shipped model,
``--stride-s``, 5 samples, 10 s horizon) of the ingested tracks. The 1-minute load average
is recorded next to every timing (the machine's 2 cores are shared). A least-squares line
``time = a + b * participants`` is fitted to each series with its R²; growth is called
linear when R² >= 0.98 and the time per participant of the largest size is within 25 % of
the smallest size's (after the fitted intercept). Sizes are measured in increasing order and
stop when the cumulative time passes ``--budget-s``: nothing is extrapolated.

Writes ``scaling.json`` and the plot ``scaling.png`` (time and time per participant against
participants) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pedcli.ingest import ingest  # noqa: E402
from pedcli.predict.stage import run_predict  # noqa: E402


def linear_fit(x: list[float], y: list[float]) -> dict[str, float]:
    """Least-squares ``y = a + b x``; returns intercept, slope and R² (NaN below 3 points)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    if len(xa) < 2:
        return {"intercept_s": float("nan"), "slope_s_per_participant": float("nan"),
                "r2": float("nan")}
    b, a = np.polyfit(xa, ya, 1)
    resid = ya - (a + b * xa)
    ss_tot = float(((ya - ya.mean()) ** 2).sum())
    r2 = 1.0 - float((resid ** 2).sum()) / ss_tot if ss_tot > 0 and len(xa) >= 3 else float("nan")
    return {"intercept_s": float(a), "slope_s_per_participant": float(b), "r2": r2}


def is_linear(x: list[float], y: list[float], fit: dict[str, float]) -> bool | None:
    if len(x) < 3 or not np.isfinite(fit["r2"]):
        return None
    per_small = (y[0] - fit["intercept_s"]) / x[0]
    per_large = (y[-1] - fit["intercept_s"]) / x[-1]
    return bool(fit["r2"] >= 0.98 and abs(per_large / per_small - 1.0) <= 0.25)


def measure(n: int, seed: int, stride_s: float, work: Path) -> dict[str, Any]:
    logs, tracks = work / f"logs{n}", work / f"tracks{n}"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pedcli", "simulate", "--participants", str(n),
                    "--seed", str(seed), "--out", str(logs), "--format", "mcap", "--quiet"],
                   check=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)))
    t_sim = time.perf_counter() - t0
    files = sorted(logs.rglob("*.mcap"))
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    load_ingest = os.getloadavg()[0]
    t0 = time.perf_counter()
    ingest([logs], tracks)
    t_ingest = time.perf_counter() - t0
    load_predict = os.getloadavg()[0]
    t0 = time.perf_counter()
    summary = run_predict(tracks, work / f"pred{n}", stride_s=stride_s)
    t_predict = time.perf_counter() - t0
    return {"participants": n, "sessions": len(files), "mcap_mb": size_mb,
            "simulate_s": t_sim, "ingest_s": t_ingest, "load1_ingest": load_ingest,
            "predict_s": t_predict, "load1_predict": load_predict,
            "origins": summary.n_origins, "prediction_rows": summary.n_rows}


def plot(rows: list[dict[str, Any]], fits: dict[str, dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["participants"] for r in rows], float)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, colour in (("ingest_s", "tab:blue"), ("predict_s", "tab:orange")):
        y = np.array([r[key] for r in rows])
        f = fits[key]
        label = key.replace("_s", "")
        axes[0].plot(x, y, "o", color=colour, label=f"{label} (measured)")
        if np.isfinite(f["slope_s_per_participant"]):
            xs = np.linspace(0, x.max(), 50)
            axes[0].plot(xs, f["intercept_s"] + f["slope_s_per_participant"] * xs, "-",
                         color=colour, alpha=0.6,
                         label=f"{label} fit: {f['slope_s_per_participant']:.2f} s/participant,"
                               f" R²={f['r2']:.3f}")
        axes[1].plot(x, y / x, "o-", color=colour, label=label)
    axes[0].set(xlabel="participants (3 sessions each)", ylabel="wall time (s)",
                title="cost against study size (--workers 1)")
    axes[0].legend(fontsize=8)
    axes[1].set(xlabel="participants", ylabel="wall time per participant (s)",
                title="time per participant (flat = linear)", xscale="log")
    axes[1].set_ylim(bottom=0)
    axes[1].legend(fontsize=8)
    loads = ", ".join(f"{r['participants']}: {r['load1_ingest']:.1f}/{r['load1_predict']:.1f}"
                      for r in rows)
    fig.text(0.01, 0.01, f"1-min load average at ingest/predict start (2 shared cores): {loads}",
             fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 10, 30, 100])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--stride-s", type=float, default=1.0)
    ap.add_argument("--budget-s", type=float, default=900.0)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    ap.add_argument("--json", type=Path, default=None,
                    help="results file (default OUT/scaling.json)")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    skipped: list[int] = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_scaling_") as tmp:
        for n in sorted(args.sizes):
            if time.perf_counter() - start > args.budget_s:
                skipped.append(n)
                continue
            rows.append(measure(n, args.seed, args.stride_s, Path(tmp)))
            r = rows[-1]
            print(f"{n:4d} participants ({r['sessions']} sessions, {r['mcap_mb']:.0f} MB): "
                  f"ingest {r['ingest_s']:.2f} s (load {r['load1_ingest']:.1f}), predict "
                  f"{r['predict_s']:.2f} s (load {r['load1_predict']:.1f}), "
                  f"{r['origins']} origins", flush=True)
    x = [float(r["participants"]) for r in rows]
    fits = {k: linear_fit(x, [r[k] for r in rows]) for k in ("ingest_s", "predict_s")}
    result = {
        "protocol": ("wall time, --workers 1, in-process; simulate not timed; predict: hybrid + "
                     f"cv, default model, stride {args.stride_s} s, 5 samples, 10 s horizon; "
                     "fit time = a + b*participants by least squares; linear if R2 >= 0.98 and "
                     "per-participant time (minus intercept) of largest within 25% of smallest"),
        "seed": args.seed, "rows": rows, "fits": fits,
        "linear": {k: is_linear(x, [r[k] for r in rows], f) for k, f in fits.items()},
        "sizes_not_measured": skipped,
        "not_measured_reason": (f"time budget {args.budget_s:.0f} s exceeded on the shared "
                                "machine; not extrapolated") if skipped else None,
        "cpus": os.cpu_count(), "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.json or args.out / "scaling.json").write_text(json.dumps(result, indent=2) + "\n")
    if rows:
        plot(rows, fits, args.out / "scaling.png")
    for k, f in fits.items():
        print(f"{k}: {f['slope_s_per_participant']:.3f} s/participant + {f['intercept_s']:.2f} s,"
              f" R² {f['r2']:.4f}, linear: {result['linear'][k]}")
    if skipped:
        print(f"not measured (budget): {skipped}")


if __name__ == "__main__":
    main()
