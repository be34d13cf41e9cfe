"""Cost against study size: ingest and predict wall time for 3, 10, 30, 100 participants.

    python benchmarks/bench_scaling.py [--sizes 3 10 30 100] [--seed 1] [--stride-s 1.0]
                                       [--budget-s 900] [--out benchmarks/results]

For each size it simulates the study (``pedcli simulate --participants N``, MCAP, not timed),
then times (``--workers 1``, each call in a fresh process with the imports done before the
clock starts, so start-up costs the same at every size) :func:`pedcli.ingest.ingest` of the MCAP
logs and :func:`pedcli.predict.stage.run_predict` (hybrid + CV, default shipped model,
``--stride-s``, 5 samples, 10 s horizon) of the ingested tracks, both in wall-clock time and
in CPU time of the process (``time.process_time``: all its threads; far less sensitive than
wall time to other processes on a shared machine). The 1-minute load average is recorded
next to every timing. A least-squares line ``time = a + b * participants`` is fitted to each
series with its R²; growth is called linear when R² >= 0.98 and a fitted quadratic term
explains at most 15 % of the largest size's time (``quadratic_share``: 0 for a line, 1 for
x², ~0.3 for x log x; negative for concave growth). The verdict of record uses CPU time;
wall time is shown beside it. ``--replot FILE`` redoes fits, verdicts and plot from a saved
``scaling.json`` without measuring. Sizes are measured in
increasing order and stop when the cumulative time passes ``--budget-s``: nothing is extrapolated.

Writes ``scaling.json`` and the plot ``scaling.png`` (time and time per participant against
participants) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))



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


def quadratic_share(x: list[float], y: list[float]) -> float:
    """Share of the largest size's time that a fitted quadratic term explains
    (``c * x_max**2 / y_max`` of ``y = a + b x + c x^2``): about 0 for linear growth, 1 for
    pure quadratic growth, ~0.3 for ``x log x`` or ``x**1.2`` on 3..100; negative when the
    growth is concave (cheaper per participant at scale). NaN below 3 points."""
    if len(x) < 3:
        return float("nan")
    c2 = float(np.polyfit(np.asarray(x, float), np.asarray(y, float), 2)[0])
    return c2 * x[-1] ** 2 / y[-1]


def is_linear(x: list[float], y: list[float], fit: dict[str, float]) -> bool | None:
    """Linear (no superlinear growth): R² of the line >= 0.98 and quadratic share <= 0.15."""
    if len(x) < 3 or not np.isfinite(fit["r2"]):
        return None
    return bool(fit["r2"] >= 0.98 and quadratic_share(x, y) <= 0.15)


_TIMED = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from pedcli.ingest import ingest
from pedcli.predict.stage import run_predict
what, src, out, stride = sys.argv[2:6]
t0, c0 = time.perf_counter(), time.process_time()
res = ingest([src], out) if what == "ingest" else run_predict(src, out, stride_s=float(stride))
extra = {} if what == "ingest" else {"origins": res.n_origins, "rows": res.n_rows}
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                  **extra}))
"""


def timed_call(what: str, src: Path, out: Path, stride_s: float) -> dict[str, Any]:
    """Wall and CPU seconds of one library call (ingest or run_predict) in a fresh process,
    imports done before the clock starts; the 1-minute load average at its start."""
    load = os.getloadavg()[0]
    res = subprocess.run([sys.executable, "-c", _TIMED, str(REPO), what, str(src), str(out),
                          str(stride_s)], check=True, capture_output=True, text=True, cwd=REPO)
    out_json: dict[str, Any] = json.loads(res.stdout.strip().splitlines()[-1])
    out_json["load1"] = load
    return out_json


def measure(n: int, seed: int, stride_s: float, work: Path) -> dict[str, Any]:
    logs, tracks = work / f"logs{n}", work / f"tracks{n}"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pedcli", "simulate", "--participants", str(n),
                    "--seed", str(seed), "--out", str(logs), "--format", "mcap", "--quiet",
                    "--workers", str(os.cpu_count() or 1)],
                   check=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)))
    t_sim = time.perf_counter() - t0
    files = sorted(logs.rglob("*.mcap"))
    size_mb = sum(f.stat().st_size for f in files) / 1e6
    ing = timed_call("ingest", logs, tracks, stride_s)
    pre = timed_call("predict", tracks, work / f"pred{n}", stride_s)
    for folder in (logs, tracks, work / f"pred{n}"):  # keep the temporary folder small
        shutil.rmtree(folder, ignore_errors=True)
    return {"participants": n, "sessions": len(files), "mcap_mb": size_mb,
            "simulate_s": t_sim, "ingest_s": ing["wall_s"], "ingest_cpu_s": ing["cpu_s"],
            "load1_ingest": ing["load1"], "predict_s": pre["wall_s"],
            "predict_cpu_s": pre["cpu_s"], "load1_predict": pre["load1"],
            "origins": pre["origins"], "prediction_rows": pre["rows"]}


def plot(rows: list[dict[str, Any]], fits: dict[str, dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([r["participants"] for r in rows], float)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, colour in (("ingest_cpu_s", "tab:blue"), ("predict_cpu_s", "tab:orange"),
                        ("ingest_s", "tab:cyan"), ("predict_s", "tab:red")):
        if key not in fits:
            continue
        y = np.array([r[key] for r in rows])
        f = fits[key]
        label = key.removesuffix("_s").replace("_cpu", " CPU") + (
            "" if "cpu" in key else " wall")
        style = "o" if "cpu" in key else "x"
        axes[0].plot(x, y, style, color=colour, label=f"{label} (measured)")
        if np.isfinite(f["slope_s_per_participant"]):
            xs = np.linspace(0, x.max(), 50)
            axes[0].plot(xs, f["intercept_s"] + f["slope_s_per_participant"] * xs,
                         "-" if "cpu" in key else ":", color=colour, alpha=0.6,
                         label=f"{label} fit: {f['slope_s_per_participant']:.2f} s/participant,"
                               f" R²={f['r2']:.3f}")
        axes[1].plot(x, y / x, style + ("-" if "cpu" in key else ":"), color=colour,
                     label=label)
    axes[0].set(xlabel="participants (3 sessions each)", ylabel="time (s)",
                title="cost against study size (--workers 1; CPU and wall)")
    axes[0].legend(fontsize=8)
    axes[1].set(xlabel="participants", ylabel="time per participant (s)",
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
    ap.add_argument("--replot", type=Path, default=None,
                    help="recompute fits and plot from this scaling.json (no measuring)")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    skipped: list[int] = []
    start = time.perf_counter()
    if args.replot is not None:
        saved = json.loads(args.replot.read_text())
        rows, skipped = saved["rows"], saved.get("sizes_not_measured", [])
        args.seed = saved.get("seed", args.seed)
    with tempfile.TemporaryDirectory(prefix="bench_scaling_") as tmp:
        for n in ([] if args.replot is not None else sorted(args.sizes)):
            if time.perf_counter() - start > args.budget_s:
                skipped.append(n)
                continue
            rows.append(measure(n, args.seed, args.stride_s, Path(tmp)))
            r = rows[-1]
            print(f"{n:4d} participants ({r['sessions']} sessions, {r['mcap_mb']:.0f} MB): "
                  f"ingest {r['ingest_cpu_s']:.2f} s CPU / {r['ingest_s']:.2f} s wall (load "
                  f"{r['load1_ingest']:.1f}), predict {r['predict_cpu_s']:.2f} s CPU / "
                  f"{r['predict_s']:.2f} s wall (load {r['load1_predict']:.1f}), "
                  f"{r['origins']} origins", flush=True)
    x = [float(r["participants"]) for r in rows]
    keys = ("ingest_cpu_s", "predict_cpu_s", "ingest_s", "predict_s")
    fits = {k: linear_fit(x, [r[k] for r in rows]) for k in keys}
    result = {
        "protocol": ("CPU time (process_time) and wall time, --workers 1, each call in a fresh "
                     "process; simulate not timed; predict: hybrid + cv, default model, "
                     f"stride {args.stride_s} s, 5 samples, 10 s horizon; fit time = a + "
                     "b*participants by least squares; linear if R2 >= 0.98 and a fitted "
                     "quadratic term explains <= 15% of the largest size's time; verdict of "
                     "record on CPU time"),
        "seed": args.seed, "rows": rows, "fits": fits,
        "linear": {k: is_linear(x, [r[k] for r in rows], f) for k, f in fits.items()},
        "quadratic_share": {k: quadratic_share(x, [r[k] for r in rows]) for k in keys},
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
              f" R² {f['r2']:.4f}, quadratic share {result['quadratic_share'][k]:+.3f}, "
              f"linear: {result['linear'][k]}")
    if skipped:
        print(f"not measured (budget): {skipped}")


if __name__ == "__main__":
    main()
