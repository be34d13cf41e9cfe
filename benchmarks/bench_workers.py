"""``--workers 2`` against ``--workers 1``: ingest, features and predict on a multi-session study.

    python benchmarks/bench_workers.py [--participants 10] [--repeat 3] [--long-s 3000]
                                       [--stages ingest ingest-long features predict]
                                       [--json benchmarks/results/bench_workers.json]

Simulates a study (``pedcli simulate --participants N``, MCAP, not timed), ingests it once for
the later stages, and writes one long synthetic MCAP session (``--long-s`` seconds; read by
``--workers 2`` as two chunk ranges of its chunk index). Each stage then runs as the
``pedcli`` command in a fresh process (start-up included, ``--quiet``) with ``--workers 1``
and ``--workers 2``, alternating, ``--repeat`` times each. Recorded per run: wall time, the
CPU time of the command and its worker processes (``getrusage(RUSAGE_CHILDREN)``), and the
1-minute load average at its start. The speed-up is the best w1 wall time over the best w2
wall time; ``cpu_overhead`` is w2 CPU over w1 CPU (what parallelism costs in extra work).

The machine's load distorts speed-ups: with other processes busy on a 2-core machine, two
workers cannot get two cores. So each stage is also *projected* from CPU time, which load
disturbs much less: the stage runs in a fresh process with the task plan of ``--workers 2``
but every task run in-process and timed (``time.process_time``); the projected 2-worker
time is the serial CPU time (everything outside the tasks: planning, merging, writing,
imports after the clock starts) plus, for each parallel phase, the makespan of its tasks on
2 workers (longest first), and the projected speed-up is the in-process ``--workers 1`` CPU
time over it (``projected_speedup``; ``projected_command_speedup`` adds the command's
start-up, its w1 CPU time minus the library call's, as serial time). It leaves out
worker-process start-up and pickling (the measured ``cpu_overhead``
shows those), so it is an upper bound that a quiet machine should approach. The script
prints the load next to every figure and warns when the 1-minute load at the start exceeds
0.5; rerun it on a quiet machine for the figure of record. Outputs of w1 and w2 are
also compared byte for byte.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
ENV = dict(os.environ, PYTHONPATH=str(REPO))


def pedcli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pedcli", *args, "--quiet"], check=True, cwd=REPO,
                   env=ENV)


def timed(cmd: list[str]) -> dict[str, float]:
    """Wall and CPU seconds (the process and its children) of one command; load at start."""
    load = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=REPO, env=ENV)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "load1": load}


def same_outputs(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir() if p.is_file())
    return names == sorted(p.name for p in b.iterdir() if p.is_file()) and all(
        (a / n).read_bytes() == (b / n).read_bytes() for n in names)


def stage_commands(stage: str, work: Path) -> tuple[list[str], str]:
    """The command line (without --workers/--out) and a description of the workload."""
    py = [sys.executable, "-m", "pedcli"]
    if stage == "ingest":
        return [*py, "ingest", str(work / "logs")], "ingest of the study's MCAP sessions"
    if stage == "ingest-long":
        return [*py, "ingest", str(work / "long" / "long.mcap")], \
            "ingest of one long MCAP session (chunk ranges)"
    if stage == "features":
        return [*py, "features", str(work / "tracks")], "features of the ingested study"
    if stage == "predict":
        return [*py, "predict", str(work / "tracks"), "--stride-s", "1.0"], \
            "predict (hybrid + cv, default model, stride 1 s) of the ingested study"
    raise SystemExit(f"unknown stage {stage}")


def measure(stage: str, work: Path, repeat: int) -> dict[str, Any]:
    base, what = stage_commands(stage, work)
    runs: dict[int, list[dict[str, float]]] = {1: [], 2: []}
    for k in range(repeat):
        for w in ((1, 2) if k % 2 == 0 else (2, 1)):  # alternate: drifting load hits both
            out = work / "out" / f"{stage}-w{w}"
            shutil.rmtree(out, ignore_errors=True)
            runs[w].append(timed([*base, "--workers", str(w), "--out", str(out), "--quiet"]))
    best = {w: min(runs[w], key=lambda r: r["wall_s"]) for w in runs}
    cpu = {w: min(r["cpu_s"] for r in runs[w]) for w in runs}
    return {
        "workload": what,
        "runs": {f"w{w}": v for w, v in runs.items()},
        "best_wall_s": {f"w{w}": best[w]["wall_s"] for w in best},
        "speedup": best[1]["wall_s"] / best[2]["wall_s"],
        "cpu_s": {f"w{w}": cpu[w] for w in cpu},
        "cpu_overhead": cpu[2] / cpu[1],
        "load1": {f"w{w}": best[w]["load1"] for w in best},
        "identical_outputs": same_outputs(work / "out" / f"{stage}-w1",
                                          work / "out" / f"{stage}-w2"),
    }


_PROJECT = """
import json, os, sys, time
sys.path.insert(0, sys.argv[1])
stage, work, workers = sys.argv[2], sys.argv[3], int(sys.argv[4])
phases = []

def in_process(func, items, workers=1, dask_address=None, on_done=None, costs=None):
    times, out = [], []
    for i, item in enumerate(items):
        c = time.process_time()
        out.append(func(item))
        times.append(time.process_time() - c)
        if on_done:
            on_done(i)
    phases.append(times)
    return out

if stage.startswith("ingest"):
    import pedcli.ingest.core as mod
    src = os.path.join(work, "long", "long.mcap") if stage == "ingest-long" else os.path.join(
        work, "logs")
    call = lambda: mod.ingest([src], os.path.join(work, "proj"), workers=workers)
elif stage == "features":
    import pedcli.features.stage as mod
    call = lambda: mod.run_features(os.path.join(work, "tracks"), os.path.join(work, "proj"),
                                    workers=workers)
else:
    import pedcli.predict.stage as mod
    call = lambda: mod.run_predict(os.path.join(work, "tracks"), os.path.join(work, "proj"),
                                   stride_s=1.0, workers=workers)
mod.map_tasks = in_process
by_func = {}
if hasattr(mod, "TaskPool"):  # a stage-wide pool: tasks grouped into phases by function
    from pedcli.parallel import TaskPool, _Ready

    class TimedPool(TaskPool):
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        @property
        def parallel(self):
            return self.workers > 1

        def submit(self, func, item):
            c = time.process_time()
            value = func(item)
            by_func.setdefault(func.__name__, []).append(time.process_time() - c)
            return _Ready(value)

    mod.TaskPool = TimedPool
c = time.process_time()
call()
print(json.dumps({"cpu_s": time.process_time() - c, "phases": phases + list(by_func.values())}))
"""


def makespan(times: list[float], workers: int) -> float:
    """Finish time of ``times`` on ``workers`` machines, longest task first."""
    loads = [0.0] * workers
    for t in sorted(times, reverse=True):
        loads[loads.index(min(loads))] += t
    return max(loads)


def project(stage: str, work: Path) -> dict[str, Any]:
    """CPU-time projection of the 2-worker speed-up (see the module docstring)."""
    def run(workers: int) -> dict[str, Any]:
        shutil.rmtree(work / "proj", ignore_errors=True)
        res = subprocess.run([sys.executable, "-c", _PROJECT, str(REPO), stage, str(work),
                              str(workers)], check=True, capture_output=True, text=True,
                             cwd=REPO, env=ENV)
        out: dict[str, Any] = json.loads(res.stdout.strip().splitlines()[-1])
        return out

    one = min((run(1) for _ in range(2)), key=lambda r: r["cpu_s"])
    two = min((run(2) for _ in range(2)), key=lambda r: r["cpu_s"])
    tasks = sum(sum(p) for p in two["phases"])
    serial = two["cpu_s"] - tasks
    t2 = serial + sum(makespan(p, 2) for p in two["phases"])
    return {"cpu_w1_s": one["cpu_s"], "cpu_w2_plan_s": two["cpu_s"], "serial_cpu_s": serial,
            "task_cpu_s": tasks, "tasks": [len(p) for p in two["phases"]],
            "projected_w2_s": t2, "projected_speedup": one["cpu_s"] / t2,
            "serial_fraction": serial / two["cpu_s"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--participants", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--long-s", type=float, default=3000.0,
                    help="length of the long synthetic session (s; 420 messages per s)")
    ap.add_argument("--stages", nargs="+",
                    default=["ingest", "ingest-long", "features", "predict"])
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" /
                    "bench_workers.json")
    args = ap.parse_args()
    from bench_ingest import make_session

    from pedcli.io.log_writer import write_mcap_session

    res: dict[str, Any] = {"participants": args.participants, "repeat": args.repeat,
                           "cpus": os.cpu_count(), "load_average_start": list(os.getloadavg()),
                           "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                           "protocol": "pedcli command in a fresh process, start-up included; "
                           "best of --repeat alternating runs; speed-up = best wall w1 / best "
                           "wall w2; CPU = command + worker processes (getrusage children); "
                           "projection: serial CPU + makespan of the tasks' CPU on 2 workers "
                           "(in-process runs, no process start-up or pickling)"}
    if res["load_average_start"][0] > 0.5:
        print(f"warning: 1-min load average {res['load_average_start'][0]:.2f} at start: "
              "speed-ups are pessimistic on a busy machine", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_workers_") as tmp:
        work = Path(tmp)
        pedcli("simulate", "--participants", str(args.participants), "--seed", "1", "--out",
               str(work / "logs"), "--format", "mcap", "--workers", "2")
        if any(s in args.stages for s in ("features", "predict")):
            pedcli("ingest", str(work / "logs"), "--out", str(work / "tracks"), "--workers", "2")
        if "ingest-long" in args.stages:
            (work / "long").mkdir()
            write_mcap_session(make_session("p99-long", args.long_s, seed=99),
                               work / "long" / "long.mcap")
        res["sessions"] = len(list((work / "logs").rglob("*.mcap")))
        for stage in args.stages:
            r = res[stage] = measure(stage, work, args.repeat)
            r["projection"] = pj = project(stage, work)
            # the command also starts Python and imports the stage (serial): its CPU time is
            # the command's w1 CPU minus the library call's
            start = max(r["cpu_s"]["w1"] - pj["cpu_w1_s"], 0.0)
            pj["startup_cpu_s"] = start
            pj["projected_command_speedup"] = r["cpu_s"]["w1"] / (start + pj["projected_w2_s"])
            # the same run's CPU over its makespan: free of run-to-run CPU noise, but blind to
            # extra work the 2-worker plan does compared with the 1-worker one
            pj["projected_speedup_same_run"] = pj["cpu_w2_plan_s"] / pj["projected_w2_s"]
            print(f"{stage:12s} w1 {r['best_wall_s']['w1']:6.2f} s (load "
                  f"{r['load1']['w1']:.1f})  w2 {r['best_wall_s']['w2']:6.2f} s (load "
                  f"{r['load1']['w2']:.1f})  speed-up {r['speedup']:.2f}x  CPU w2/w1 "
                  f"{r['cpu_overhead']:.2f}  identical {r['identical_outputs']} | projected "
                  f"from CPU: {pj['projected_speedup_same_run']:.2f}x (against the w1 run "
                  f"{pj['projected_speedup']:.2f}x; serial {pj['serial_fraction']:.0%} of "
                  f"{pj['cpu_w2_plan_s']:.2f} s, tasks {pj['tasks']}; command with "
                  f"{start:.2f} s start-up {pj['projected_command_speedup']:.2f}x)",
                  flush=True)
    res["load_average_end"] = list(os.getloadavg())
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(res, indent=2) + "\n")
    print(f"saved {args.json}")


if __name__ == "__main__":
    main()
