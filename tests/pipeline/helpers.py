"""Helpers for pipeline tests: a stand-in pedcli program, a six-stage pipeline, snapshots."""

from __future__ import annotations

import sys
from pathlib import Path

FAKE = Path(__file__).with_name("fake_pedcli.py")
PROGRAM = (sys.executable, str(FAKE))

# ingest -> features -> train -> predict -> evaluate, and compare after features
CHAIN = """\
work: w
vars:
  seed: 7
stages:
  ingest:
    command: make logs --out ${out} --tag ingest
    out: ${work}/tracks
    deps: [logs]
    outputs: [result.txt, params.json]
  features:
    command: make ${work}/tracks --out ${out} --tag features
    out: ${work}/features
    deps: ["${work}/tracks"]
    outputs: [result.txt, params.json]
  train:
    command: make ${work}/features/result.txt --out ${out} --tag train
    out: ${work}/model
    deps: ["${work}/features/result.txt"]
    params:
      param: "${seed}"
    outputs: [result.txt, params.json]
  predict:
    command: make ${work}/model --out ${out} --tag predict
    out: ${work}/predictions
    deps: ["${work}/model", "${work}/tracks"]
    outputs: [result.txt]
  evaluate:
    command: make ${work}/predictions --out ${out} --tag evaluate
    out: ${work}/evaluation
    deps: ["${work}/predictions"]
    outputs: [result.txt]
  compare:
    command: make ${work}/features --out ${out} --tag compare
    out: ${work}/comparison
    deps: ["${work}/features"]
    outputs: [result.txt]
"""



def calls(project: Path) -> list[str]:
    """Tags of the stages started since the log was last cleared (and clear it)."""
    log = project / "calls.log"
    if not log.exists():
        return []
    tags = [ln.split()[1] for ln in log.read_text().splitlines() if ln.startswith("start ")]
    log.unlink()
    return tags


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every visible file below ``folder`` with its bytes (hidden state and staging skipped)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if p.is_file() and not any(part.startswith(".") for part in rel.parts) \
                and p.name != "pipeline_run.json":
            out[str(rel)] = p.read_bytes()
    return out
