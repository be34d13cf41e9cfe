"""Time a pipeline cold, stage by stage, then again (all up to date).

    python benchmarks/bench_pipeline.py [PIPELINE] [--jobs N] [--fresh] [--set k=v ...]
                                        [--json FILE]

PIPELINE defaults to ``pipelines/paper.yaml`` (the main job). Unless ``--set work=DIR`` is
given, the pipeline runs in a new temporary work folder (removed afterwards), so the first run
is cold; ``--fresh`` deletes the given work folder first. Wall times are the process's, pedcli's
start-up included; each stage's seconds, start and end come from the pipeline's own run
record (``<work>/pipeline_run.json``), its share is of the first run's wall time; the critical
path is the chain of dependent stages with the most seconds (the wall time no number of jobs
can go below); with stages side by side, the stage seconds add up to more than the wall time.
The 1-minute load average is recorded before and after (the machine is shared: read every
figure with it); ``first_run_cpu_s`` is the cold run's CPU time (user + system of every
process it started, from the children's rusage), which other jobs on the cores inflate less
than the wall time. The second run must leave every output
byte-identical. Writes ``benchmarks/results/bench_pipeline.json`` unless ``--json`` says
otherwise; then run ``python benchmarks/write_readme.py``.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pedcli.pipeline import load_pipeline  # noqa: E402

DEFAULT_JSON = REPO / "benchmarks" / "results" / "bench_pipeline.json"


def _digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()
            and not any(part.startswith(".") for part in p.relative_to(folder).parts)
            and p.name != "pipeline_run.json"}


def _children_cpu_s() -> float:
    """User + system CPU seconds of this process's finished children (and theirs)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _run(args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system of every process of the run) of a `pedcli run`."""
    t0, cpu0 = time.perf_counter(), _children_cpu_s()
    subprocess.run([sys.executable, "-m", "pedcli", "run", *args, "--quiet"], check=True,
                   cwd=Path.cwd(), stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0, _children_cpu_s() - cpu0


def _stages(work: Path, total_s: float) -> tuple[int, dict[str, dict]]:
    """The run's jobs, and the seconds, share of ``total_s``, start, end (s since the run
    started) and status of every stage of the last run, in file order."""
    record = json.loads((work / "pipeline_run.json").read_text())
    return record["jobs"], {
        s["stage"]: {"s": round(s["time_s"], 3), "share": round(s["time_s"] / total_s, 4),
                     "start_s": s["start_s"], "end_s": s["end_s"], "status": s["status"]}
        for s in record["stages"]}


def critical_path(upstream: dict[str, tuple[str, ...]], seconds: dict[str, float]
                  ) -> tuple[list[str], float]:
    """The chain of dependent stages with the largest sum of ``seconds`` and that sum.

    ``upstream`` maps each stage, in an order where it follows its upstream stages, to them.
    """
    best: dict[str, tuple[float, list[str]]] = {}
    for name, ups in upstream.items():
        before = max((best[u] for u in ups if u in best), default=(0.0, []),
                     key=lambda b: b[0])
        best[name] = (before[0] + seconds.get(name, 0.0), [*before[1], name])
    total, path = max(best.values(), default=(0.0, []), key=lambda b: b[0])
    return path, total


def _timed(pipeline: str, sets: list[str], jobs: int | None) -> dict:
    """Run cold then again; the figures of both runs and the stage table of the first."""
    spec = load_pipeline(pipeline, overrides=sets)
    extra = [x for s in sets for x in ("--set", s)]
    if jobs is not None:
        extra += ["--jobs", str(jobs)]
    load_before = os.getloadavg()[0]
    first, first_cpu = _run([pipeline, *extra])
    load_after = os.getloadavg()[0]
    jobs, stages = _stages(spec.work, first)
    path, path_s = critical_path({n: st.upstream for n, st in spec.stages.items()},
                                 {n: s["s"] for n, s in stages.items()})
    before = _digest(spec.work)
    second, _ = _run([pipeline, *extra])
    return {"total_s": round(first, 2), "second_run_s": round(second, 3),
            "first_run_s": round(first, 2), "first_run_cpu_s": round(first_cpu, 2),
            "jobs": jobs,
            "stage_sum_s": round(sum(s["s"] for s in stages.values()), 2),
            "critical_path": path, "critical_path_s": round(path_s, 2),
            "stages": stages, "load1_before": load_before, "load1_after": load_after,
            "outputs_identical": before == _digest(spec.work), "files": len(before)}


def _print(res: dict) -> None:
    print(f"{res['pipeline']}: cold run {res['total_s']:.1f} s (load {res['load1_before']:.2f}"
          f" before, {res['load1_after']:.2f} after), second run {res['second_run_s']:.2f} s, "
          f"outputs byte-identical after it: {res['outputs_identical']} ({res['files']} files)")
    print(f"  jobs {res['jobs']}; the stages' seconds add up to {res['stage_sum_s']:.1f} s; "
          f"CPU of the cold run (user + system, every process) {res['first_run_cpu_s']:.1f} s")
    print(f"  {'stage':<20} {'s':>7}    {'share':>5}    {'start':>7} {'end':>7}  status")
    for name, s in sorted(res["stages"].items(), key=lambda kv: -kv[1]["s"]):
        span = (f"{s['start_s']:7.1f} {s['end_s']:7.1f}" if s["start_s"] is not None
                else f"{'-':>7} {'-':>7}")
        print(f"  {name:<20} {s['s']:7.1f} s  {100 * s['share']:5.1f} %  {span}  {s['status']}")
    print(f"  critical path {res['critical_path_s']:.1f} s: {' -> '.join(res['critical_path'])}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("pipeline", nargs="?", default="pipelines/paper.yaml")
    ap.add_argument("--fresh", action="store_true", help="delete the --set work folder first")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--jobs", type=int, help="passed to pedcli run (default: the pipeline's)")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="write the figures here")
    a = ap.parse_args()
    sets = list(a.set)
    tmp = None
    if not any(s.startswith("work=") for s in sets):
        tmp = Path(tempfile.mkdtemp(prefix="bench_pipeline_"))
        sets.append(f"work={tmp / 'work'}")
    elif a.fresh:
        shutil.rmtree(load_pipeline(a.pipeline, overrides=sets).work, ignore_errors=True)
    try:
        res = {"pipeline": a.pipeline, "overrides": a.set,
               "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
               "machine": f"{os.cpu_count()} cores", **_timed(a.pipeline, sets, a.jobs),
               "protocol": "one cold `pedcli run` in a fresh work folder (wall time, process "
                           "start-up included; jobs as the pipeline or --jobs says), then a "
                           "second run that must do nothing; stage seconds, starts and ends "
                           "from the run's pipeline_run.json"}
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    _print(res)
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(res, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
