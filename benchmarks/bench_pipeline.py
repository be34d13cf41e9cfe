"""Time a pipeline twice: the first run (whatever is stale) and the second (all up to date).

    python benchmarks/bench_pipeline.py pipelines/smoke.yaml [--fresh] [--set k=v ...]

``--fresh`` deletes the pipeline's work folder first. Prints both wall times (the process,
pedcli's start-up included) and checks that the second run left every output byte-identical.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pedcli.pipeline import load_pipeline  # noqa: E402


def _digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()
            and not any(part.startswith(".") for part in p.relative_to(folder).parts)
            and p.name != "pipeline_run.json"}


def _run(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pedcli", "run", *args, "--quiet"], check=True,
                   cwd=Path.cwd())
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("pipeline")
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    a = ap.parse_args()
    spec = load_pipeline(a.pipeline, overrides=a.set)
    if a.fresh and spec.work.exists():
        shutil.rmtree(spec.work)
    extra = [x for s in a.set for x in ("--set", s)]
    first = _run([a.pipeline, *extra])
    before = _digest(spec.work)
    second = _run([a.pipeline, *extra])
    same = before == _digest(spec.work)
    print(f"{a.pipeline}: first run {first:.1f} s, second run {second:.2f} s, "
          f"outputs byte-identical after the second run: {same} ({len(before)} files)")
    if a.json is not None:
        a.json.write_text(json.dumps({"pipeline": a.pipeline, "overrides": a.set,
                                      "first_run_s": first, "second_run_s": second,
                                      "outputs_identical": same, "files": len(before)},
                                     indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
