"""Benchmark: simulate the whole 30-participant study (90 MCAP sessions) and print the time.

    PYTHONPATH=. python benchmarks/bench_simulate.py [--participants 30] [--workers 2]
        [--format mcap|csv]

Goal (issue 3): the 30-participant study in under 2 minutes on this machine.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from pedcli.simulate.study import simulate_study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--format", default="mcap")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        t0 = time.perf_counter()
        rec = simulate_study(args.participants, args.seed, out, fmt=args.format,
                             workers=args.workers)
        elapsed = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    tot = rec["totals"]
    print(f"simulate: {args.participants} participants, {tot['sessions']} sessions "
          f"({args.format}), workers={args.workers}, cpus={os.cpu_count()}")
    print(f"  time {elapsed:.1f} s  ({tot['sessions'] / elapsed:.2f} sessions/s), "
          f"{size / 1e6:.1f} MB written, goal < 120 s: {'OK' if elapsed < 120 else 'SLOW'}")
    print(f"  crossings {tot['crossings']}, gaps {tot['gaps']}, accepted {tot['accepted']} "
          f"({tot['accepted_share']:.3f}), vehicles {tot['vehicles']}")


if __name__ == "__main__":
    main()
