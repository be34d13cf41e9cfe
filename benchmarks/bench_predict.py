"""Benchmark of `predict`: origins per second on one core, hybrid vs constant velocity.

    python benchmarks/bench_predict.py                       # simulate 30 participants
    python benchmarks/bench_predict.py --tracks results/paper/tracks --model results/paper/model

Without ``--tracks`` it runs ``pedcli simulate --participants N --seed S`` and ``pedcli ingest``
into a temporary folder. Times are CPU seconds of this process (``time.process_time``: one
core, in-process, ``--workers 1``) for

- tracking: the Kalman filter over every sample and the origin context (shared by both models);
- prediction: the model itself from the origin states, in batches of 2048 origins (the hybrid
  includes its one batched gap-model call per batch, with the model given by ``--model`` or
  the default model shipped with pedcli);

and it prints origins/s for prediction alone and for tracking + prediction, and the cost
ratio hybrid / constant velocity of both. Writing Parquet is not included.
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
    _read_tracks,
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


def main() -> None:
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
    a = ap.parse_args()
    tmp = None
    if a.tracks is None:
        tmp = tempfile.TemporaryDirectory(prefix="bench_predict_")
        t = time.perf_counter()
        a.tracks = simulate(a.participants, a.seed, Path(tmp.name))
        print(f"simulated + ingested {a.participants} participants in "
              f"{time.perf_counter() - t:.1f} s")
    model = CountingModel(load_gap_model(resolve_model_path(a.model)))
    peds, vehicles, gaze, sessions = _read_tracks(a.tracks)
    op = OriginParams(horizon_s=a.horizon_s, dt_s=a.dt_s, stride_s=a.stride_s)
    hp = HybridParams(dt_s=a.dt_s, n_steps=op.n_steps, n_samples=a.samples)
    t = time.process_time()
    batch, _report, _ = build_origins(peds, vehicles, gaze, sessions, op, TrackingParams(), 0)
    t_track = time.process_time() - t
    n = len(batch)
    chunks = [batch.take(slice(s, s + CHUNK_ORIGINS)) for s in range(0, n, CHUNK_ORIGINS)]
    times = {}
    for name in ("cv", "hybrid"):
        t = time.process_time()
        for c in chunks:
            predict_chunk(c, (name,), model if name == "hybrid" else None, hp)
        times[name] = time.process_time() - t
    print(f"study: {sessions.shape[0]} sessions, {len(peds)} pedestrian samples, {n} origins "
          f"(stride {a.stride_s} s), horizon {a.horizon_s} s at {a.dt_s} s, K = {a.samples}")
    print(f"tracking + origin context: {t_track:.2f} s CPU "
          f"({t_track / max(len(peds), 1) * 1e6:.1f} us/sample, {n / t_track:,.0f} origins/s)")
    for name in ("cv", "hybrid"):
        print(f"{name:>6} prediction only: {times[name]:.2f} s, {n / times[name]:,.0f} origins/s;"
              f"  with tracking: {n / (times[name] + t_track):,.0f} origins/s")
    print(f"gap model: {model.calls} calls, {model.rows} rows, {model.seconds:.2f} s")
    print(f"cost ratio hybrid / cv: prediction only {times['hybrid'] / times['cv']:.1f}x; "
          f"with tracking {(times['hybrid'] + t_track) / (times['cv'] + t_track):.2f}x")
    if a.json is not None:
        a.json.write_text(json.dumps({
            "protocol": ("CPU seconds (process_time), one core, --workers 1; "
                         f"stride {a.stride_s} s, "
                         f"horizon {a.horizon_s} s at {a.dt_s} s, K = {a.samples}; "
                         "Parquet writing excluded"),
            "sessions": int(sessions.shape[0]), "pedestrian_samples": len(peds), "origins": n,
            "tracking_s": t_track, "cv_s": times["cv"], "hybrid_s": times["hybrid"],
            "cv_origins_per_s": n / times["cv"], "hybrid_origins_per_s": n / times["hybrid"],
            "hybrid_to_cv_cost_ratio": times["hybrid"] / times["cv"],
            "hybrid_to_cv_cost_ratio_with_tracking":
                (times["hybrid"] + t_track) / (times["cv"] + t_track),
            "gap_model_calls": model.calls, "gap_model_s": model.seconds,
            "load1": os.getloadavg()[0]}, indent=2, sort_keys=True) + "\n")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
