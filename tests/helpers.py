"""Helpers shared by the test packages: the one way tests drive the CLI.

``run_cli(capsys, *args)`` runs ``pedcli ARGS`` in this process through the console entry
point (:func:`pedcli.cli.main`, so with pedcli's error policy: one line on stderr, exit code
2) and returns the exit code and what it printed. Tests that need a real process (signals,
standard input, the installed entry point) use :func:`run_process`.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class CliResult:
    """Exit code and the text printed on stdout / stderr."""

    code: int
    out: str
    err: str


def run_cli(capsys: pytest.CaptureFixture[str], *args: str | Path) -> CliResult:
    """``pedcli ARGS`` in-process; earlier captured output is discarded first."""
    from pedcli.cli import main

    capsys.readouterr()
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    captured = capsys.readouterr()
    return CliResult(code, captured.out, captured.err)


def run_process(*args: str | Path, cwd: Path = REPO, stdin: bytes | None = None,
                timeout_s: float = 600) -> subprocess.CompletedProcess[bytes]:
    """``python -m pedcli ARGS`` as a child process (bytes out; ``.returncode``)."""
    return subprocess.run([sys.executable, "-m", "pedcli", *map(str, args)], cwd=cwd,
                          input=stdin, capture_output=True, timeout=timeout_s)


def write_json_mcap(path: Path, messages: Iterable[tuple[str, int, object]],
                    chunk_size: int = 1 << 20) -> Path:
    """An MCAP file of schema-less JSON channels, as a lab's own recorder writes it: one
    channel per topic (in the order topics first appear) and ``messages`` ``(topic,
    log_time_ns, payload)`` in the order given, each payload JSON-encoded unless it is
    bytes, its publish time its log time."""
    import json

    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size)
        w.start()
        sid = w.register_schema("", "", b"")
        channels: dict[str, int] = {}
        for topic, t, payload in messages:
            if topic not in channels:
                channels[topic] = w.register_channel(topic, "json", sid)
            data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
            w.add_message(channels[topic], t, data, t)
        w.finish()
    return path
