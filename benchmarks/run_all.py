"""Run the whole benchmark suite and print each figure with the ratios that matter.

    python benchmarks/run_all.py [--quick] [--participants N] [--skip-scaling] [--out DIR]

Runs the existing benchmark scripts as subprocesses (each writes its figures with ``--json``
or ``--out``) on one simulated study and merges them:

- ingest (``bench_ingest.py``): MCAP ingest against the bare ``mcap`` + ``json.loads`` loop
  (time ratio, goal <= 1.0), CSV rows/s, peak RSS on a normal and a 10x longer log;
- features (``bench_features.py``) with ``--workers 1`` on the study;
- predict (``bench_predict.py``): hybrid against constant velocity (origins/s, cost ratio),
  and the ``predict`` stage wall time with ``--workers 1``;
- ``--workers 2`` against 1 (``bench_workers.py``) for ingest (the study, and one long MCAP
  file read as chunk ranges), features and predict: measured wall-time speed-up, CPU
  overhead, and the speed-up projected from CPU time (goal >= 1.7x);
- train (``bench_train.py``) on a sized gaps table;
- a pipeline (``bench_pipeline.py pipelines/default-model.yaml``, small study): first run and
  the all-up-to-date second run;
- cost against study size (``bench_scaling.py``) unless ``--skip-scaling`` (default in
  ``--quick``).

Every timing is recorded with the 1-minute load average at its start: the machine may be
shared, so speed-ups are pessimistic when the load exceeds the core count. Results are saved
to ``DIR/benchmarks.json`` (``benchmarks_quick.json`` with ``--quick``) with the machine
(cores, RAM, CPU model, Python and library versions, date).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
sys.path.insert(0, str(REPO))

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from pedcli.provenance import library_versions  # noqa: E402

ENV = dict(os.environ, PYTHONPATH=str(REPO))


def machine() -> dict[str, Any]:
    """Cores, RAM, CPU model, Python and library versions, date, load averages."""
    import psutil

    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpus": os.cpu_count(), "ram_gb": round(psutil.virtual_memory().total / 2**30, 1),
            "cpu_model": model, "platform": platform.platform(),
            "python": platform.python_version(), "libraries": library_versions(),
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "load_average_start": list(os.getloadavg())}


def run(script: str, *args: str) -> tuple[float, float]:
    """Run one benchmark script; return (wall seconds, 1-min load average at its start)."""
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(BENCH / script), *args], check=True, cwd=REPO, env=ENV)
    return time.perf_counter() - t0, load


def pedcli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pedcli", *args, "--quiet"], check=True, cwd=REPO,
                   env=ENV)


def timed_predict(tracks: Path, out: Path, workers: int, stride_s: float) -> dict[str, float]:
    """Wall time of the predict stage (default model, hybrid + cv) with ``workers``."""
    from pedcli.predict.stage import run_predict

    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    run_predict(tracks, out, stride_s=stride_s, workers=workers)
    return {"seconds": time.perf_counter() - t0, "load1": load}


def suite(args: argparse.Namespace, work: Path) -> dict[str, Any]:
    q = args.quick
    res: dict[str, Any] = {"machine": machine(), "quick": q, "participants": args.participants}
    logs, tracks = work / "logs", work / "tracks"
    pedcli("simulate", "--participants", str(args.participants), "--seed", "1", "--out",
           str(logs), "--format", "mcap", "--workers", "2")
    pedcli("ingest", str(logs), "--out", str(tracks))

    ing = ["--seconds", "60", "--sessions", "2", "--repeat", "1"] if q else ["--repeat", "2"]
    wall, load = run("bench_ingest.py", *ing, "--out", str(work / "ingest"))
    res["ingest"] = json.loads((work / "ingest" / "bench_ingest.json").read_text())
    res["ingest"].update(wall_s=wall, load1=load)

    wall, load = run("bench_features.py", "--tracks", str(tracks), "--workers", "1",
                     "--json", str(work / "features1.json"))
    res["features_w1"] = json.loads((work / "features1.json").read_text())
    res["features_w1"]["load1"] = load

    stride = "1.0" if q else "0.1"
    wall, load = run("bench_predict.py", "--tracks", str(tracks), "--stride-s", stride,
                     "--json", str(work / "predict.json"))
    res["predict"] = json.loads((work / "predict.json").read_text())
    res["predict"]["load1"] = load
    res["predict_stage_w1"] = timed_predict(tracks, work / "pred1", 1, 1.0)
    wall, load = run("bench_workers.py", "--participants", str(args.participants), "--repeat",
                     "1" if q else "3", "--long-s", "600" if q else "3000", "--json",
                     str(work / "workers.json"))
    res["workers"] = json.loads((work / "workers.json").read_text())

    tr = (["--rows", "600", "--repeats", "2", "--skip-vavi"] if q
          else ["--rows", "2500", "--repeats", "5", "--vavi-repeats", "5"])
    wall, load = run("bench_train.py", *tr, "--out", str(work / "train"), "--json",
                     str(work / "train.json"))
    train = json.loads((work / "train.json").read_text())
    res["train"] = {k: {"wall_s": v["wall_s"], "table": v.get("table", "shared VR table"),
                        "svm_f1": v["metrics"].get("svm", {}).get("f1")}
                    for k, v in train.items() if isinstance(v, dict) and "wall_s" in v}
    res["train"]["load1"] = load

    try:
        wall, load = run("bench_pipeline.py", "pipelines/default-model.yaml", "--fresh",
                         "--set", f"work={work / 'pipeline'}", "--set",
                         f"participants={2 if q else 5}", "--json", str(work / "pipeline.json"))
        res["pipeline"] = json.loads((work / "pipeline.json").read_text())
        res["pipeline"]["load1"] = load
    except subprocess.CalledProcessError as exc:  # recorded, not hidden: see the table
        res["pipeline"] = {"error": f"exit {exc.returncode}: {' '.join(exc.cmd[1:4])}"}

    if not args.skip_scaling:
        sizes = ["3", "10"] if q else ["3", "10", "30", "100"]
        wall, load = run("bench_scaling.py", "--sizes", *sizes, "--out", str(args.out),
                         "--json", str(work / "scaling.json"))
        res["scaling"] = json.loads((work / "scaling.json").read_text())
    res["machine"]["load_average_end"] = list(os.getloadavg())
    return res


def summary_rows(r: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(figure, value, ratio / goal, load) rows of the printed table."""
    ing = r["ingest"]
    rows = [
        ("ingest MCAP, library call incl. Parquet (msg/s)", f"{ing['ingest_msgs_per_s']:,.0f}",
         f"time / bare loop = {ing['ingest_to_bare_time_ratio']:.2f} (goal <= 1.0)",
         f"{ing['load1']:.1f}"),
        ("bare loop: mcap iter_messages + json.loads (msg/s)",
         f"{ing['bare_loop_msgs_per_s']:,.0f}", "reference", f"{ing['load1']:.1f}"),
        ("pedcli ingest CLI incl. start-up (msg/s)", f"{ing['cli_msgs_per_s_incl_startup']:,.0f}",
         f"time / bare loop = {ing['cli_to_bare_time_ratio']:.2f}", f"{ing['load1']:.1f}"),
        ("ingest CSV (rows/s)", f"{ing['csv_rows_per_s']:,.0f}", "", f"{ing['load1']:.1f}"),
    ]
    for k, v in ing["peak_rss_mb"].items():
        rows.append((f"ingest peak RSS, {k.replace('_', ' ')} (MB)", f"{v:.0f}",
                     "bounded" if k.startswith("10x") else "", f"{ing['load1']:.1f}"))
    f1 = r["features_w1"]
    rows.append((f"features, {f1['sessions']} sessions, --workers 1 (s)", f"{f1['seconds']:.2f}",
                 "goal < 30 s for 30 participants", f"{f1['load1']:.1f}"))
    p = r["predict"]
    rows.append((f"predict hybrid, prediction only (origins/s, {p['origins']} origins)",
                 f"{p['hybrid_origins_per_s']:,.0f}",
                 f"hybrid / cv cost = {p['hybrid_to_cv_cost_ratio']:.1f}x", f"{p['load1']:.1f}"))
    rows.append(("predict cv, prediction only (origins/s)", f"{p['cv_origins_per_s']:,.0f}",
                 "with tracking: hybrid / cv = "
                 f"{p['hybrid_to_cv_cost_ratio_with_tracking']:.2f}x", f"{p['load1']:.1f}"))
    w1 = r["predict_stage_w1"]
    rows.append(("predict stage (stride 1 s), --workers 1 (s)", f"{w1['seconds']:.2f}", "",
                 f"{w1['load1']:.1f}"))
    wk = r.get("workers", {})
    for stage in ("ingest", "ingest-long", "features", "predict"):
        if stage not in wk:
            continue
        v = wk[stage]
        pj = v["projection"]
        rows.append((f"{stage} --workers 2 vs 1 ({v['workload']})",
                     f"{v['speedup']:.2f}x measured",
                     f"{pj.get('projected_speedup_same_run', pj['projected_speedup']):.2f}x "
                     f"projected from CPU time (goal >= 1.7x); CPU w2/w1 "
                     f"{v['cpu_overhead']:.2f}",
                     f"{v['load1']['w1']:.1f}/{v['load1']['w2']:.1f}"))
    for k, v in r["train"].items():
        if isinstance(v, dict):
            f1s = "" if v["svm_f1"] is None else f"SVM F1 {v['svm_f1']:.3f}"
            rows.append((f"train {k} ({v['table']}) (s)", f"{v['wall_s']:.1f}", f1s,
                         f"{r['train']['load1']:.1f}"))
    pl = r["pipeline"]
    if "error" in pl:
        rows.append(("pipeline default-model.yaml", "FAILED", pl["error"], ""))
    else:
        rows.append(("pipeline default-model.yaml, first run (s)", f"{pl['first_run_s']:.1f}",
                     f"second run {pl['second_run_s']:.2f} s, identical: "
                     f"{pl['outputs_identical']}", f"{pl['load1']:.1f}"))
    sc = r.get("scaling")
    if sc:
        for k, f in sc["fits"].items():
            rows.append((f"scaling {k.removesuffix('_s')}: s per participant",
                         f"{f['slope_s_per_participant']:.3f}",
                         f"R² {f['r2']:.3f}, linear: {sc['linear'][k]}",
                         "/".join(f"{x['load1_ingest']:.1f}" for x in sc["rows"])))
    return rows


def show(r: dict[str, Any]) -> None:
    m = r["machine"]
    t = Table(title="pedcli benchmarks" + (" (quick)" if r["quick"] else ""), caption=(
        f"{m['cpu_model']}, {m['cpus']} cores, {m['ram_gb']} GB, Python {m['python']}, "
        f"{m['date_utc']}; study of {r['participants']} simulated participants (seed 1); "
        "wall time unless stated (predict rates: CPU time, one core); load = 1-min load "
        "average at the start of the measurement"), caption_justify="left")
    for col, just in (("figure", "left"), ("value", "right"), ("ratio / goal", "left"),
                      ("load", "right")):
        t.add_column(col, justify=just)  # type: ignore[arg-type]
    for row in summary_rows(r):
        t.add_row(*row)
    Console(width=160).print(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small workloads (a few minutes)")
    ap.add_argument("--participants", type=int, default=None,
                    help="size of the study for features/predict (default 3 quick, 10)")
    ap.add_argument("--skip-scaling", action="store_true")
    ap.add_argument("--out", type=Path, default=BENCH / "results")
    args = ap.parse_args()
    if args.participants is None:
        args.participants = 3 if args.quick else 10
    if args.quick:
        args.skip_scaling = True
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="run_all_") as tmp:
        res = suite(args, Path(tmp))
    dest = args.out / ("benchmarks_quick.json" if args.quick else "benchmarks.json")
    dest.write_text(json.dumps(res, indent=2, sort_keys=True) + "\n")
    show(res)
    print(f"saved {dest}")


if __name__ == "__main__":
    main()
