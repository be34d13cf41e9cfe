"""Features benchmark: the `features` stage on a simulated 30-participant study (goal < 30 s).

    python benchmarks/bench_features.py [--tracks DIR] [--participants 30] [--seed 1]
                                        [--workers 1] [--repeat 1] [--json PATH]

Without ``--tracks`` it simulates the study (``pedcli simulate``, MCAP) and ingests it
(``pedcli ingest``) into a temporary folder first; those steps are not timed. Then it times
:func:`pedcli.features.stage.run_features` (reading the four ingest tables, labelling, gaps,
crossings, writing every output), best of ``--repeat`` runs, and prints the time, the counts
and, when the tracks hold simulator truth, the agreement with it (``--json`` also writes them
to a file).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from pedcli.features.stage import run_features  # noqa: E402


def _pedcli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pedcli", *args], cwd=REPO, check=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tracks", type=Path, default=None)
    ap.add_argument("--participants", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()
    console = Console()
    with tempfile.TemporaryDirectory(prefix="bench_features_") as tmp:
        tracks = args.tracks
        if tracks is None:
            logs, tracks = Path(tmp) / "logs", Path(tmp) / "tracks"
            console.print(f"simulating {args.participants} participants (seed {args.seed}) ...")
            _pedcli("simulate", "--participants", str(args.participants), "--seed",
                    str(args.seed), "--out", str(logs), "--format", "mcap")
            _pedcli("ingest", str(logs), "--out", str(tracks), "--quiet")
        times = []
        result = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = run_features(tracks, Path(tmp) / "features", workers=args.workers)
            times.append(time.perf_counter() - t0)
        assert result is not None
    rep = result.report
    tot = rep["totals"]
    best = min(times)
    tc = rep.get("truth_check") or {}
    out = {
        "seconds": best,
        "runs_s": times,
        "workers": args.workers,
        "goal_s": 30.0,
        "sessions": len(rep["sessions"]),
        "pedestrian_samples": tot.get("pedestrian_samples", 0),
        "gaps_evaluated": tot.get("gaps_evaluated", 0),
        "gaps_accepted": tot.get("gaps_accepted", 0),
        "crossings": tot.get("crossings", 0),
        "truth_label_agreement": (tc.get("labels") or {}).get("agreement"),
        "truth_gaps": tc.get("gaps"),
        "machine": {"python": platform.python_version(), "cpus": __import__("os").cpu_count()},
    }
    table = Table(title="features stage on a simulated study",
                  caption="wall time of run_features (read, label, gaps, crossings, write), "
                  f"best of {args.repeat}; goal < 30 s for 30 participants")
    for col in ("sessions", "samples", "gaps", "accepted", "crossings", "seconds",
                "samples/s", "label agreement"):
        table.add_column(col, justify="right")
    agree = out["truth_label_agreement"]
    table.add_row(str(out["sessions"]), str(out["pedestrian_samples"]),
                  str(out["gaps_evaluated"]), str(out["gaps_accepted"]), str(out["crossings"]),
                  f"{best:.2f}", f"{out['pedestrian_samples'] / best:,.0f}",
                  "–" if agree is None else f"{agree:.2%}")
    console.print(table)
    if out["truth_gaps"]:
        g = out["truth_gaps"]
        console.print(f"truth gaps: {g['truth']}, extracted {g['extracted']}, matched within "
                      f"{g['tolerance_s']} s: {g['matched']}, accepted agrees: "
                      f"{g['accepted_agree']}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
