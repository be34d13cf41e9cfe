"""Record the outputs of every stage as SHA-256 hashes, to show a refactor changes no byte.

Runs simulate (2 participants, seed 5) and then, on sample_logs/ and on that simulated study:
ingest -> features -> predict -> evaluate -> train (--no-ranking, 2 repeats) -> compare ->
report, and features / predict once more with --workers 2 (same bytes expected). Every output
file except the PNG figures is hashed (report.html embeds them: compare on one machine).

    python benchmarks/check_identical.py --root OLD_CHECKOUT --write hashes.json  # before
    python benchmarks/check_identical.py --against hashes.json                    # after

``--root`` runs the pedcli of another checkout (e.g. ``git worktree add --detach`` of the
parent commit; default: this one) with this interpreter. Exit code 1 when a hash differs (or
a file appears or disappears), else 0. It uses a temporary folder and removes it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = Path(".")  # commands run here with relative paths: outputs never name the temp folder


def _pedcli(*args: str | Path) -> None:
    """Run one pedcli command (of the checkout ROOT) in a child process; raise on failure."""
    cmd = [sys.executable, "-c", "from pedcli.cli import main; main()", *map(str, args)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=WORK)
    if proc.returncode:
        raise SystemExit(f"pedcli {' '.join(map(str, args))} failed:\n{proc.stderr}")


def _study(logs: Path, work: Path) -> None:
    """Every stage on one log folder, outputs under work/."""
    _pedcli("ingest", logs, "--out", work / "tracks", "--quiet")
    _pedcli("features", work / "tracks", "--out", work / "features", "--quiet")
    _pedcli("features", work / "tracks", "--out", work / "features_w2", "--workers", "2",
            "--quiet")
    _pedcli("train", work / "features" / "gaps.parquet", "--out", work / "model",
            "--no-ranking", "--repeats", "2", "--seed", "3", "--quiet")
    _pedcli("predict", work / "tracks", "--out", work / "predictions", "--seed", "3",
            "--quiet")
    _pedcli("predict", work / "tracks", "--out", work / "predictions_w2", "--seed", "3",
            "--workers", "2", "--quiet")
    _pedcli("evaluate", work / "predictions", "--out", work / "evaluation", "--quiet")
    _pedcli("compare", work / "features", "--out", work / "comparison", "--seed", "3",
            "--bootstrap", "50", "--quiet")
    _pedcli("report", work / "tracks", work / "features", work / "model", work / "evaluation",
            work / "comparison", "--out", work / "report", "--quiet")


def _hashes(root: Path) -> dict[str, str]:
    """SHA-256 of every non-figure file under root, keyed by its path relative to root."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.suffix != ".png":
            out[path.relative_to(root).as_posix()] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def run() -> dict[str, str]:
    """Hashes of every output of both studies (sample_logs, simulated)."""
    global WORK
    with tempfile.TemporaryDirectory(prefix="pedcli-identical-") as tmp:
        WORK = Path(tmp)
        shutil.copytree(ROOT / "sample_logs", WORK / "sample_logs")
        _pedcli("simulate", "-n", "2", "--seed", "5", "--out", "sim_logs", "--quiet")
        _study(Path("sample_logs"), Path("sample"))
        _study(Path("sim_logs"), Path("sim"))
        return _hashes(WORK)


def _diff(old: dict[str, str], new: dict[str, str]) -> list[str]:
    lines = [f"changed {k}" for k in sorted(old.keys() & new.keys()) if old[k] != new[k]]
    lines += [f"gone    {k}" for k in sorted(old.keys() - new.keys())]
    lines += [f"new     {k}" for k in sorted(new.keys() - old.keys())]
    return lines


def _workers_diff(hashes: dict[str, str]) -> list[str]:
    """--workers 2 against --workers 1 within the same run."""
    lines = []
    for key, value in hashes.items():
        for one, two in (("/features/", "/features_w2/"), ("/predictions/", "/predictions_w2/")):
            if one in key and hashes.get(key.replace(one, two)) not in (None, value):
                lines.append(f"workers 2 differs: {key.replace(one, two)}")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="write the hashes to this JSON file")
    ap.add_argument("--against", type=Path, help="compare with hashes in this JSON file")
    ap.add_argument("--root", type=Path, help="the checkout whose pedcli runs (default: this)")
    args = ap.parse_args()
    if args.root:
        global ROOT
        ROOT = args.root.resolve()
    hashes = run()
    problems = _workers_diff(hashes)
    if args.write:
        args.write.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    if args.against:
        problems += _diff(json.loads(args.against.read_text()), hashes)
    print("\n".join(problems) if problems else f"{len(hashes)} files, no difference")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
