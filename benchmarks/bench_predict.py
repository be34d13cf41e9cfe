"""Benchmark of `predict`: origins per second on one core, hybrid vs constant velocity.

    python benchmarks/bench_predict.py                       # simulate 30 participants
    python benchmarks/bench_predict.py --tracks results/paper/tracks --model results/paper/model

Without ``--tracks`` it runs ``pedcli simulate --participants N --seed S`` and ``pedcli ingest``
into a temporary folder. Times are CPU seconds of this process (``time.process_time``: one
core, in-process, ``--workers 1``) of what ``pedcli predict --models cv`` and
``--models hybrid`` each compute:

- origins: the Kalman filter over every sample (vectorised across pedestrians), the state
  labels, truth positions - and, for the hybrid only, its origin context (the current gap's
  Table II features, the vehicles at the origin);
- prediction: the model itself from the origin states, in batches of 2048 origins (the hybrid
  includes its one batched gap-model call per batch, with the model given by ``--model`` or
  the default model shipped with pedcli).

It prints origins/s of each model (origins + prediction, the issue's figure), of the
prediction step alone, and the cost ratios hybrid / constant velocity. Writing Parquet is
timed separately (``--write``: the whole stage, ``run_predict``, per model, wall clock),
because the hybrid writes K + 1 futures per origin and constant velocity one.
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pedcli.predict.hybrid import HybridParams
from pedcli.predict.origins import OriginParams
from pedcli.predict.stage import (
    CHUNK_ORIGINS,
    build_origins,
    load_gap_model,
    predict_chunk,
    resolve_model_path,
)
from pedcli.predict.tracking import TrackingParams


def simulate(participants: int, seed: int, work: Path) -> Path:
    py = [sys.executable, "-m", "pedcli"]
    subprocess.run([*py, "simulate", "--participants", str(participants), "--seed", str(seed),
                    "--out", str(work / "logs"), "--quiet"], check=True)
    subprocess.run([*py, "ingest", str(work / "logs"), "--out", str(work / "tracks"),
                    "--quiet"], check=True)
    return work / "tracks"


class CountingModel:
    """Wraps a gap model to time and count its calls."""

    def __init__(self, model: object) -> None:
        self.model = model
        self.seconds = 0.0
        self.calls = 0
        self.rows = 0

    def __getattr__(self, name: str) -> object:
        return getattr(self.model, name)

    def predict_accept_proba(self, X: np.ndarray) -> np.ndarray:
        t = time.process_time()
        out = self.model.predict_accept_proba(X)  # type: ignore[attr-defined]
        self.seconds += time.process_time() - t
        self.calls += 1
        self.rows += len(X)
        return out  # type: ignore[no-any-return]


def _args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tracks", type=Path)
    ap.add_argument("--model", type=Path)
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--stride-s", type=float, default=0.1)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--horizon-s", type=float, default=10.0)
    ap.add_argument("--dt-s", type=float, default=0.1)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--write", action="store_true",
                    help="also time run_predict end to end with Parquet writing")
    return ap.parse_args()


def _time_write(a: argparse.Namespace, model: CountingModel) -> dict[str, dict[str, float]]:
    """Wall time of run_predict end to end (Parquet writing included), per model."""
    write: dict[str, dict[str, float]] = {}
    from pedcli.predict.stage import run_predict

    for name in ("cv", "hybrid"):
        with tempfile.TemporaryDirectory(prefix="bench_predict_out_") as out:
            t = time.perf_counter()
            s_ = run_predict(a.tracks, Path(out) / "p", models=(name,),
                             gap_model=model.model if name == "hybrid" else None,
                             horizon_s=a.horizon_s, dt_s=a.dt_s, stride_s=a.stride_s,
                             samples=a.samples)
            write[name] = {"seconds": time.perf_counter() - t, "rows": s_.n_rows}
        print(f"{name:>6}: run_predict with Parquet writing {write[name]['seconds']:.1f} s "
              f"wall, {write[name]['rows']:,} rows")
    return write


def main() -> None:
    a = _args()
    tmp = None
    if a.tracks is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_predict_")
        t = time.perf_counter()
        a.tracks = simulate(a.participants, a.seed, Path(tmp.name))
        print(f"simulated + ingested {a.participants} participants in "
              f"{time.perf_counter() - t:.1f} s")
    # one core: one BLAS thread, as in `pedcli predict` (idle BLAS threads spinning on the
    # other core would add CPU time that does no work)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")
    model = CountingModel(load_gap_model(resolve_model_path(a.model)))
    import pyarrow.parquet as pq

    n_sessions = pq.ParquetFile(Path(a.tracks) / "sessions.parquet").metadata.num_rows
    n_samples = pq.ParquetFile(Path(a.tracks) / "pedestrians.parquet").metadata.num_rows
    op = OriginParams(horizon_s=a.horizon_s, dt_s=a.dt_s, stride_s=a.stride_s)
    hp = HybridParams(dt_s=a.dt_s, n_steps=op.n_steps, n_samples=a.samples)
    t_orig, batches = {}, {}
    for name in ("cv", "hybrid"):
        t = time.process_time()
        batches[name], _report, _ = build_origins(a.tracks, op, TrackingParams(), 0,
                                                  context=name == "hybrid")
        t_orig[name] = time.process_time() - t
    n = len(batches["hybrid"])
    assert len(batches["cv"]) == n
    times = {}
    for name in ("cv", "hybrid"):
        b = batches[name]
        chunks = [b.take(slice(s, s + CHUNK_ORIGINS)) for s in range(0, n, CHUNK_ORIGINS)]
        t = time.process_time()
        for c in chunks:
            predict_chunk(c, (name,), model if name == "hybrid" else None, hp)
        times[name] = time.process_time() - t
    total = {m: t_orig[m] + times[m] for m in times}
    print(f"study: {n_sessions} sessions, {n_samples} pedestrian samples, {n} origins "
          f"(stride {a.stride_s} s), horizon {a.horizon_s} s at {a.dt_s} s, K = {a.samples}; "
          f"load average {os.getloadavg()[0]:.2f}")
    for name in ("cv", "hybrid"):
        print(f"{name:>6}: origins {t_orig[name]:.2f} s CPU "
              f"({t_orig[name] / max(n_samples, 1) * 1e6:.1f} us/sample) + prediction "
              f"{times[name]:.2f} s = {total[name]:.2f} s -> {n / total[name]:,.0f} origins/s "
              f"(prediction alone {n / times[name]:,.0f} origins/s)")
    print(f"gap model: {model.calls} calls, {model.rows} rows, {model.seconds:.2f} s")
    ratio = total["hybrid"] / total["cv"]
    print(f"hybrid: {n / total['hybrid']:,.0f} origins/s (goal >= 5,000); cost ratio hybrid / cv "
          f"{ratio:.2f}x (goal <= 3x); prediction step alone "
          f"{times['hybrid'] / times['cv']:.1f}x")
    write = _time_write(a, model) if a.write else {}
    if a.json is not None:
        a.json.write_text(json.dumps({
            "protocol": ("CPU seconds (process_time), one core, --workers 1; "
                         f"stride {a.stride_s} s, "
                         f"horizon {a.horizon_s} s at {a.dt_s} s, K = {a.samples}; "
                         "each model's origins (reading the tables, tracking, labels, "
                         "truth; hybrid context for the hybrid) + prediction; Parquet "
                         "writing excluded"),
            "sessions": n_sessions, "pedestrian_samples": n_samples, "origins": n,
            "origins_s": t_orig, "prediction_s": times, "total_s": total,
            "cv_origins_per_s": n / total["cv"], "hybrid_origins_per_s": n / total["hybrid"],
            "hybrid_to_cv_cost_ratio": ratio,
            "hybrid_to_cv_prediction_only_ratio": times["hybrid"] / times["cv"],
            "gap_model_calls": model.calls, "gap_model_rows": model.rows,
            "gap_model_s": model.seconds, "with_parquet_writing": write,
            "load1": os.getloadavg()[0]}, indent=2, sort_keys=True) + "\n")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
