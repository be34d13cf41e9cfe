"""One stage's command as a subprocess: started, waited for, stopped like Ctrl-C would.

Each stage runs ``python -m pedcli <command>`` in its own process group, so a Ctrl-C at the
terminal reaches it only through ``pedcli run`` (exactly one SIGINT). Its stderr is read
line by line: streamed as it comes (``stream=True``, one stage at a time) or kept and handed
back whole when it finishes (stages running side by side), so two stages' output never
interleave; stdout is streamed or kept the same way. A stage's own error line
(``pedcli: error: ...``) is neither streamed nor kept: the run's error repeats it
(``stage 'x' failed: ...``), so a failed stage ends ``pedcli run`` with one line, not two.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from pedcli.pipeline.spec import Stage
from pedcli.pipeline.status import describe_outputs

INTERRUPT_GRACE_S = 15.0
_TAIL_LINES = 50
_ERROR_PREFIXES = ("pedcli: error: ", "pedcli: internal error: ")


@dataclass
class StageRun:
    """What one run of a stage's command did.

    ``start``/``end`` are ``time.perf_counter()`` values (s); ``error`` is the stage's
    one-line error ("" on success); ``stdout``/``stderr`` the kept output (empty when streamed
    or quiet).
    """

    name: str
    start: float = 0.0
    end: float = 0.0
    returncode: int | None = None
    error: str = ""
    interrupted: bool = False
    stdout: str = ""
    stderr: str = ""
    tail: deque[str] = field(default_factory=lambda: deque(maxlen=_TAIL_LINES))


class StageProcess:
    """A stage's command, started in its own process group.

    ``stream``: echo the stage's output as it comes; otherwise keep it (unless ``quiet``)
    for the caller to print whole. ``quiet`` drops stdout and echoes no stderr (the last
    lines are still kept for the error message).
    """

    def __init__(self, stage: Stage, program: Sequence[str], root: Path, quiet: bool,
                 stream: bool) -> None:
        self.stage = stage
        self.root = root
        self.quiet = quiet
        self.stream = stream
        self.run = StageRun(stage.name)
        if stage.out is not None:
            stage.out.parent.mkdir(parents=True, exist_ok=True)
        self._stdout: IO[bytes] | None = None
        if not quiet and not stream:
            self._stdout = tempfile.TemporaryFile()  # noqa: SIM115 (closed in wait())
        stdout: int | IO[bytes] | None = subprocess.DEVNULL if quiet else self._stdout
        self.run.start = time.perf_counter()
        self.proc = subprocess.Popen(
            [*program, *stage.argv], cwd=root, stdin=subprocess.DEVNULL, stdout=stdout,
            stderr=subprocess.PIPE, text=True, errors="replace", process_group=0)

    def wait(self) -> StageRun:
        """Read the stage's stderr to the end, wait for it and check its declared outputs."""
        run, proc = self.run, self.proc
        kept: list[str] = []
        assert proc.stderr is not None
        for line in proc.stderr:
            run.tail.append(line.rstrip("\n"))
            if self.quiet or line.startswith(_ERROR_PREFIXES):  # in run.error instead
                continue
            if self.stream:
                sys.stderr.write(line)
                sys.stderr.flush()
            else:
                kept.append(line)
        run.returncode = proc.wait()
        run.end = time.perf_counter()
        run.stderr = "".join(kept)
        if self._stdout is not None:
            self._stdout.seek(0)
            run.stdout = self._stdout.read().decode("utf-8", errors="replace")
            self._stdout.close()
        if run.returncode != 0:
            run.error = error_line(list(run.tail), run.returncode)
            return run
        missing = [p for p in self.stage.outputs if not p.exists()]
        if missing:
            rel = describe_outputs(missing, self.root)
            run.error = f"finished but did not write the declared output(s) {', '.join(rel)}"
        return run

    def interrupt(self) -> None:
        """Send the stage one SIGINT (what Ctrl-C would have sent it) if it still runs."""
        self.run.interrupted = True
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):  # it ended just now
                self.proc.send_signal(signal.SIGINT)


def stop_all(procs: Sequence[StageProcess], grace_s: float = INTERRUPT_GRACE_S) -> None:
    """Interrupt every running stage at once, then kill those still running after ``grace_s``."""
    for p in procs:
        p.interrupt()
    deadline = time.monotonic() + grace_s
    for p in procs:
        try:
            p.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.proc.kill()
            p.proc.wait()


def error_line(tail: list[str], rc: int) -> str:
    """The stage's one-line error (``pedcli: error: ...``), or its last line of stderr."""
    for line in reversed(tail):
        if line.startswith("pedcli: "):
            return f"exit {rc}: {line.removeprefix('pedcli: ').strip()}"
    last = next((ln for ln in reversed(tail) if ln.strip()), "")
    return f"exit {rc}" + (f": {last.strip()}" if last else " (no message)")
