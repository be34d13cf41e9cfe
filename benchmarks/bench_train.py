"""Train benchmark: run time of ``pedcli train`` and the measured Tables III / IV.

    python benchmarks/bench_train.py [--rows 2500] [--participants 30] [--repeats 5]
                                     [--vavi-repeats 10] [--skip-vavi] [--out DIR]
                                     [--workers N] [--workers-participants 10]
                                     [--workers-runs 3] [--skip-sized]

1. **Size of the paper pipeline**: a gaps table of ``--rows`` gaps of ``--participants``
   participants (resampled with jitter from the shared VR table when it is present, else a
   synthetic table with a time-to-arrival signal), trained like ``pipelines/paper.yaml``:
   the random 80/20 split with ``--repeats`` seeds, and the participant split (5 folds), all
   four models, drop-column + permutation ranking included. Wall time of each run.
2. **The shared VR table** (``$PEDCLI_SHARED_DATA`` or ``../shared/data``,
   ``vavi/vavi_gaps_p01-p10.csv``, 939 gaps of 10 participants): random 80/20 over
   ``--vavi-repeats`` seeds and participant 5-fold, all models, with the ranking.

3. ``--workers N``: a simulated study of ``--workers-participants`` (10) participants
   (simulate, ingest, features), then ``pedcli train GAPS`` (default protocol: random 80/20,
   seed 0, all models, the ranking) with ``--workers 1`` and ``--workers N``, each in a fresh
   process, alternated ``--workers-runs`` times: wall times (median and best), their ratio
   (``workers<N>_speedup``, of the medians), the load average before each run, and whether
   the ``classifier_metrics.json`` models (and the whole file, and ``gap_model.skops``) are
   identical. With N = 2 also what bounds the speed-up (``serial_floor``): train's start-up
   in a fresh process, alone and two at once, and one SVM tuning alone and two at once; from
   them the most any scheduling of the tasks could give on this machine.

Results print as rich tables and are saved to ``benchmarks/results/bench_train.json``;
the stage outputs stay in ``--out`` (default: a temporary folder).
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

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pedcli.cli.common import render_table  # noqa: E402
from pedcli.gapmodel.dataset import FEATURE_DOMAINS  # noqa: E402
from pedcli.gapmodel.stage import TrainConfig, train  # noqa: E402
from pedcli.io.jsonio import dumps  # noqa: E402
from pedcli.tables import GAP_FEATURES  # noqa: E402

SHARED = Path(os.environ.get("PEDCLI_SHARED_DATA", REPO.parent / "shared" / "data"))
VAVI = SHARED / "vavi" / "vavi_gaps_p01-p10.csv"


def sized_table(rows: int, participants: int, seed: int = 0) -> pd.DataFrame:
    """A gaps table of the paper pipeline's size."""
    rng = np.random.default_rng(seed)
    if VAVI.is_file():
        src = pd.read_csv(VAVI)
        out = src.sample(rows, replace=True, random_state=seed).reset_index(drop=True)
        for c in GAP_FEATURES:
            lo, hi = FEATURE_DOMAINS.get(c, (-np.inf, np.inf))  # jitter stays in the definition
            out[c] = (out[c] + rng.normal(0.0, 0.05 * src[c].std(), rows)).clip(lo, hi)
    else:
        av_speed = rng.uniform(5.0, 15.6, rows)
        av_distance = rng.uniform(5.0, 70.0, rows)
        cw = rng.exponential(1.5, rows)
        score = 2.2 * (av_distance / av_speed - 4.0) - (cw - 1.5) + rng.normal(0, 1.0, rows)
        out = pd.DataFrame({
            "av_distance_m": av_distance, "av_speed_mps": av_speed,
            "wait_time_s": rng.exponential(5.0, rows), "gaze_ratio": rng.uniform(0, 1, rows),
            "curb_distance_m": rng.uniform(0.2, 2.0, rows), "cw_distance_m": cw,
            "ped_speed_mps": rng.uniform(0.0, 1.5, rows),
            "accepted": score > np.quantile(score, 0.7),
        })
        out["condition"] = "normal"
        out["gap_start_s"] = np.arange(rows) * 3.0
    pid = np.array([f"s{i:02d}" for i in rng.integers(0, participants, rows)])
    out["participant_id"] = pid
    out["pedestrian_id"] = pid
    out["session_id"] = [f"{p}-{c}" for p, c in zip(pid, out["condition"], strict=True)]
    return out


def timed_train(gaps: Path, out: Path, **kw: Any) -> dict[str, Any]:
    t0 = time.perf_counter()
    res = train(TrainConfig(gaps, out, **kw))
    wall = time.perf_counter() - t0
    return {
        "wall_s": wall, "params": kw, "protocol": res.protocol["description"],
        "metrics": res.metrics, "svm_params_final": res.svm_params,
        "ranking": [{k: r[k] for k in ("rank", "feature", "f1", "f1_drop", "f1_drop_sd",
                                       "perm_f1_drop", "paper_rank")} for r in res.ranking],
    }


def show(name: str, run: dict[str, Any]) -> None:
    rows = []
    for model, m in run["metrics"].items():
        rows.append([model] + [f"{m[k]:.3f} ± {m.get(k + '_sd', float('nan')):.3f}"
                               for k in ("accuracy", "precision", "recall", "f1", "roc_auc")])
    render_table(f"{name}: Table III ({run['wall_s']:.0f} s)",
                 ["model", "accuracy", "precision", "recall", "F1", "ROC AUC"], rows,
                 caption=run["protocol"])
    if run["ranking"]:
        render_table(f"{name}: Table IV", ["rank", "feature", "F1 w/o", "F1 drop",
                                           "perm. drop", "paper rank"],
                     [[r["rank"], r["feature"], r["f1"], r["f1_drop"], r["perm_f1_drop"],
                       r["paper_rank"]] for r in run["ranking"]])


def _cli(args: list[str]) -> float:
    """Run ``pedcli ARGS`` in a fresh process (start-up counted); wall seconds."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pedcli", *args, "--quiet"], check=True,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    return time.perf_counter() - t0


def simulated_gaps(out: Path, participants: int, seed: int) -> Path:
    """simulate -> ingest -> features of a study of ``participants``; its gaps.parquet."""
    _cli(["simulate", "-n", str(participants), "--seed", str(seed), "--out", str(out / "logs")])
    _cli(["ingest", str(out / "logs"), "--out", str(out / "tracks")])
    _cli(["features", str(out / "tracks"), "--out", str(out / "features")])
    return out / "features" / "gaps.parquet"


# A fresh interpreter doing train's start-up: the CLI and the stage's imports (before them no
# task exists, so no worker count shortens them).
STARTUP_CODE = "import pedcli.cli.train, pedcli.gapmodel.stage"
# A fresh interpreter tuning the SVM on the whole table (48 grid points x inner folds, as one
# tuning task of train), started on "go" from stdin, printing its wall and CPU seconds.
TUNE_CODE = """
import json, sys, time
import numpy as np
from threadpoolctl import threadpool_limits
from pedcli.gapmodel.dataset import load_gaps
from pedcli.gapmodel.svm import candidates
from pedcli.gapmodel.tasks import TuneTask, make_part, run_tune
threadpool_limits(1)
data = load_gaps(sys.argv[1], None)
part, _ = make_part(data.features, data.y, None, 0, np.arange(len(data.y)), None)
print("ready", flush=True)
sys.stdin.readline()
t, c = time.perf_counter(), time.process_time()
run_tune(TuneTask(part, tuple(candidates(None))))
print(json.dumps([time.perf_counter() - t, time.process_time() - c]), flush=True)
"""


def _at_once(code: str, n: int, *args: str) -> list[float]:
    """Wall seconds of ``n`` fresh interpreters running ``code`` at the same time: with a
    "ready" handshake (``TUNE_CODE``) each times its own work; otherwise the whole process."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    if "ready" not in code:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", code, *args], env=env)
                 for _ in range(n)]
        ends = []
        for p in procs:
            p.wait()
            ends.append(time.perf_counter() - t0)
        return ends
    children = [subprocess.Popen([sys.executable, "-c", code, *args], env=env, text=True,
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=subprocess.DEVNULL) for _ in range(n)]
    for c in children:
        assert c.stdout is not None and c.stdout.readline().strip() == "ready"
    for c in children:
        assert c.stdin is not None
        c.stdin.write("go\n")
        c.stdin.flush()
    return [float(json.loads(c.communicate()[0])[0]) for c in children]


def serial_floor(gaps: Path, one_worker_s: float, runs: int) -> dict[str, Any]:
    """What bounds ``train --workers 2`` on this machine, measured in fresh processes
    (medians of ``runs``): train's start-up (``STARTUP_CODE``), alone and two at once; one
    SVM tuning (``TUNE_CODE``) alone and two at once (two cores that do not run two tasks
    in the time of one slow each other's tasks by ``tune_slowdown``). With the start-up S
    serial and the rest of a one-worker run (``one_worker_s`` - S) at best halved but slowed
    by ``tune_slowdown``, two workers take at least ``bound_s``: ``speedup_bound`` is the
    most any scheduling can give, and ``startup_s_for_1.7x`` the start-up 1.7x would need."""
    startup = [_at_once(STARTUP_CODE, 1)[0] for _ in range(runs)]
    startup2 = [max(_at_once(STARTUP_CODE, 2)) for _ in range(runs)]
    tune = [_at_once(TUNE_CODE, 1, str(gaps))[0] for _ in range(runs)]
    tune2 = [max(_at_once(TUNE_CODE, 2, str(gaps))) for _ in range(runs)]
    S = float(np.median(startup))
    slow = float(np.median(tune2) / np.median(tune))
    bound = S + (one_worker_s - S) / 2 * slow
    need = (one_worker_s / 1.7 - one_worker_s * slow / 2) / (1 - slow / 2) if slow < 2 else None
    return {"startup_s": S, "startup_two_at_once_s": float(np.median(startup2)),
            "tune_alone_s": float(np.median(tune)),
            "tune_two_at_once_s": float(np.median(tune2)), "tune_slowdown": slow,
            "one_worker_s": one_worker_s, "bound_s": bound,
            "speedup_bound": one_worker_s / bound, "startup_s_for_1.7x": need,
            "load_1min_after": os.getloadavg()[0]}


def workers_check(out: Path, workers: int, participants: int, runs: int) -> dict[str, Any]:
    """``pedcli train GAPS`` (default protocol, ranking included) on a simulated study with
    ``--workers 1`` and ``--workers N``, alternated ``runs`` times: wall times (process start
    and pool start-up included), their ratio, the load average before each run, and whether
    ``classifier_metrics.json`` (its ``models``, and the whole file) and ``gap_model.skops``
    are identical."""
    gaps = simulated_gaps(out / "study", participants, seed=0)
    times: dict[str, list[float]] = {"1": [], str(workers): []}
    loads: list[float] = []
    for _ in range(runs):
        for w in (1, workers):
            loads.append(os.getloadavg()[0])
            times[str(w)].append(_cli(["train", str(gaps), "--out", str(out / f"workers{w}"),
                                       "--workers", str(w)]))
    one, many = out / "workers1", out / f"workers{workers}"
    models = [json.loads((d / "classifier_metrics.json").read_text())["models"]
              for d in (one, many)]
    same = {f: (one / f).read_bytes() == (many / f).read_bytes()
            for f in ("classifier_metrics.json", "gap_model.skops")}
    same["classifier_metrics.json models"] = models[0] == models[1]
    med = {k: float(np.median(v)) for k, v in times.items()}
    speedup = med["1"] / med[str(workers)]
    print(f"train --workers {workers} on a simulated {participants}-participant study: "
          f"{speedup:.2f}x faster than 1 (median of {runs}: {med['1']:.1f} s -> "
          f"{med[str(workers)]:.1f} s; best {min(times['1']):.1f} -> "
          f"{min(times[str(workers)]):.1f} s; load before each run "
          f"{', '.join(f'{x:.1f}' for x in loads)}); identical: {same}")
    return {"protocol": f"pedcli train GAPS --workers 1 / {workers} (random 80/20, seed 0, "
                        "all models, ranking); a fresh process per run, alternated",
            "study": f"simulate -n {participants} --seed 0, ingest, features "
                     f"({len(pd.read_parquet(gaps))} gaps)",
            "wall_s": times, "median_s": med, "speedup_median": speedup,
            "speedup_best": min(times["1"]) / min(times[str(workers)]),
            "load_1min_before_runs": loads, "identical": same,
            "serial_floor": serial_floor(gaps, med["1"], runs) if workers == 2 else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=2500)
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--vavi-repeats", type=int, default=10)
    ap.add_argument("--skip-vavi", action="store_true")
    ap.add_argument("--skip-sized", action="store_true")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=0,
                    help="also time train on a simulated study with 1 and N workers")
    ap.add_argument("--workers-participants", type=int, default=10)
    ap.add_argument("--workers-runs", type=int, default=3,
                    help="alternated runs per worker count (the median is reported)")
    ap.add_argument("--json", type=Path, default=None,
                    help="results file (default benchmarks/results/bench_train.json)")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_train."))
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {"machine": {"python": platform.python_version(),
                                           "cpus": os.cpu_count(),
                                           "load_1min": os.getloadavg()[0]}}
    if not args.skip_sized:
        table = out / "sized_gaps.csv"
        sized_table(args.rows, args.participants).to_csv(table, index=False)
        source = "resampled VR table" if VAVI.is_file() else "synthetic"
        for split, kw in (("random", {"repeats": args.repeats}), ("participant", {})):
            key = f"sized_{split}"
            results[key] = timed_train(table, out / key, split=split, seed=2020, **kw)
            results[key]["table"] = f"{args.rows} gaps, {args.participants} participants, {source}"
            show(f"{args.rows} gaps ({source}), {split}", results[key])
    if not args.skip_vavi:
        if not VAVI.is_file():
            print(f"skipping the VR table: {VAVI} not found")
        else:
            for split, kw in (("random", {"repeats": args.vavi_repeats}), ("participant", {})):
                key = f"vavi_{split}"
                results[key] = timed_train(VAVI, out / key, split=split, seed=0, **kw)
                show(f"VR table p01-p10, {split}", results[key])
    if args.workers > 1:
        results["workers"] = workers_check(out, args.workers, args.workers_participants,
                                           args.workers_runs)
        results[f"workers{args.workers}_speedup"] = results["workers"]["speedup_median"]
        results["load_average_observed"] = results["workers"]["load_1min_before_runs"]
    dest = args.json or REPO / "benchmarks" / "results" / "bench_train.json"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(dumps(results))
    print(f"saved {dest}; stage outputs in {out}")


if __name__ == "__main__":
    main()
