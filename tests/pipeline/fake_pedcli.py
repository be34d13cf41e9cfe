"""A stand-in for ``python -m pedcli`` in engine tests: tiny, fast stage commands.

``fake_pedcli.py make [INPUT...] --out DIR [--tag T] [--param P]...`` writes DIR/result.txt
(the tag, the params and the content of every input) and DIR/params.json, atomically
(pedcli.io.atomic.atomic_outputs), so an interrupted stage leaves the previous outputs.
Every call is appended to $FAKE_PEDCLI_LOG (``start NAME pid`` / ``done NAME``).
$FAKE_PEDCLI_SLEEP_<TAG>=S sleeps S seconds while writing; $FAKE_PEDCLI_FAIL=<TAG> fails
that stage with pedcli's one-line error and exit code 2; $FAKE_PEDCLI_CHATTER=N prints N
lines ``TAG i`` to stderr and to stdout, a few ms apart (to see whether outputs interleave).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from pedcli.io.atomic import atomic_outputs


def _log(text: str) -> None:
    log = os.environ.get("FAKE_PEDCLI_LOG")
    if log:
        with open(log, "a", encoding="utf-8") as fh:
            fh.write(text + "\n")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("command")
    ap.add_argument("inputs", nargs="*")
    ap.add_argument("--out", required=True)
    ap.add_argument("--tag", default="x")
    ap.add_argument("--param", action="append", default=[])
    ap.add_argument("--flag", action="store_true")
    args = ap.parse_args()
    if args.command != "make":
        print(f"pedcli: error: no such command {args.command!r}", file=sys.stderr)
        return 2
    _log(f"start {args.tag} {os.getpid()}")
    if os.environ.get("FAKE_PEDCLI_FAIL") == args.tag:
        print("some warning first", file=sys.stderr)
        print(f"pedcli: error: {args.inputs[0] if args.inputs else '-'}: broken input",
              file=sys.stderr)
        return 2
    for i in range(int(os.environ.get("FAKE_PEDCLI_CHATTER", "0"))):
        print(f"{args.tag} {i}", file=sys.stderr, flush=True)
        print(f"{args.tag} {i}", flush=True)
        time.sleep(0.005)
    parts = [f"tag={args.tag}", f"params={args.param}", f"flag={args.flag}"]
    for inp in args.inputs:
        p = Path(inp)
        files = sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]
        for f in files:
            parts.append(f"{f.name}:{f.read_text(encoding='utf-8')}")
    with atomic_outputs(args.out) as stage:
        (stage / "result.txt").write_text("\n".join(parts) + "\n", encoding="utf-8")
        sleep = float(os.environ.get(f"FAKE_PEDCLI_SLEEP_{args.tag.upper()}", "0"))
        if sleep:
            _log(f"sleeping {args.tag}")
            time.sleep(sleep)
        (stage / "params.json").write_text(json.dumps({"tag": args.tag, "param": args.param}),
                                           encoding="utf-8")
    print(f"made {args.out}")
    _log(f"done {args.tag}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        _log("interrupted")
        print("pedcli: interrupted", file=sys.stderr)
        sys.exit(130)
