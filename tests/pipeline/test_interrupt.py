"""Interrupting a pipeline run (real subprocesses, real signals) and resuming it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from pedcli.pipeline import Pipeline, engine
from pedcli.pipeline.status import RAN, UP_TO_DATE
from tests.pipeline.helpers import PROGRAM, snapshot

REPO = Path(__file__).resolve().parents[2]
DRIVER = """
import os, sys
from pedcli.pipeline import engine, load_pipeline
from tests.pipeline.helpers import PROGRAM
try:
    engine.run(load_pipeline("chain.yaml", overrides=sys.argv[1:]), program=PROGRAM, quiet=True,
               jobs=int(os.environ.get("DRIVER_JOBS", "1")))
except KeyboardInterrupt:
    print("pedcli: interrupted", file=sys.stderr)
    sys.exit(130)
"""


def _default_sigint() -> None:
    """Ctrl-C's default in the child, even when this test runs in a background job (where
    the shell ignores SIGINT and Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(project: Path, *overrides: str, **env_extra: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "FAKE_PEDCLI_SLEEP_TRAIN": "60", **env_extra}
    return subprocess.Popen([sys.executable, "-c", DRIVER, *overrides], cwd=project, env=env,
                            preexec_fn=_default_sigint,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(log: Path, text: str, proc: subprocess.Popen[str], timeout_s: float = 30) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if log.exists() and text in log.read_text():
            return
        if proc.poll() is not None:
            raise AssertionError(f"driver ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"{text!r} never appeared in {log}")


def _statuses(p: Pipeline) -> dict[str, str]:
    return {r.stage: r.status for r in engine.run(p, program=PROGRAM, quiet=True)}


def _no_partial_folders(work: Path) -> bool:
    return not [p for p in work.rglob("*") if p.name.endswith(".partial")]


def test_sigint_during_a_stage_keeps_finished_stages_and_resumes(
        project: Path, load: Callable[..., Pipeline]) -> None:
    log = project / "calls.log"
    proc = _start(project)
    _wait_for(log, "sleeping train", proc)
    finished = snapshot(project / "w")
    assert set(finished) == {"tracks/result.txt", "tracks/params.json",
                             "features/result.txt", "features/params.json"}
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in log.read_text()  # the stage itself was stopped, not orphaned
    assert snapshot(project / "w") == finished  # no half-written model
    assert _no_partial_folders(project / "w")
    log.unlink()
    status = _statuses(load())
    assert status == {"ingest": UP_TO_DATE, "features": UP_TO_DATE, "train": RAN,
                      "predict": RAN, "evaluate": RAN, "compare": RAN}
    started = [ln.split()[1] for ln in log.read_text().splitlines() if ln.startswith("start")]
    assert started == ["train", "predict", "evaluate", "compare"]
    assert {k: v for k, v in snapshot(project / "w").items() if k in finished} == finished


def test_sigint_with_two_stages_running_stops_both_and_resumes(
        project: Path, load: Callable[..., Pipeline]) -> None:
    log = project / "calls.log"
    proc = _start(project, DRIVER_JOBS="2", FAKE_PEDCLI_SLEEP_COMPARE="60")
    _wait_for(log, "sleeping train", proc)
    _wait_for(log, "sleeping compare", proc)
    finished = snapshot(project / "w")
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert time.monotonic() - t0 < 10  # both stopped at once, not one grace period each
    assert log.read_text().count("interrupted") == 2  # each stage got its SIGINT
    assert snapshot(project / "w") == finished
    assert _no_partial_folders(project / "w")
    log.unlink()
    status = {r.stage: r.status for r in engine.run(load(), program=PROGRAM, quiet=True,
                                                    jobs=2)}
    assert status == {"ingest": UP_TO_DATE, "features": UP_TO_DATE, "train": RAN,
                      "predict": RAN, "evaluate": RAN, "compare": RAN}


def test_sigint_while_rerunning_keeps_the_previous_outputs(
        project: Path, load: Callable[..., Pipeline]) -> None:
    _statuses(load())
    before = snapshot(project / "w")
    log = project / "calls.log"
    log.unlink()
    proc = _start(project, "train.param=42")
    _wait_for(log, "sleeping train", proc)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert snapshot(project / "w") == before  # the old model is intact
    status = _statuses(load("train.param=42"))
    assert status["train"] == RAN and status["features"] == UP_TO_DATE


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigkill_of_the_runner_still_resumes(project: Path,
                                             load: Callable[..., Pipeline]) -> None:
    log = project / "calls.log"
    proc = _start(project)
    _wait_for(log, "sleeping train", proc)
    stage_pid = int(next(ln.split()[2] for ln in log.read_text().splitlines()
                         if ln.startswith("start train")))
    proc.kill()
    proc.communicate(timeout=120)
    os.kill(stage_pid, signal.SIGKILL)  # the orphaned stage; its partial folder stays hidden
    status = _statuses(load())
    assert status["ingest"] == UP_TO_DATE and status["features"] == UP_TO_DATE
    assert status["train"] == RAN
