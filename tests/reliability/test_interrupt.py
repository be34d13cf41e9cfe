"""A real stage process (``python -m pedcli simulate``) interrupted while it writes: SIGINT and
SIGKILL leave the previous --out folder byte-for-byte intact, and a rerun completes it.
(The pipeline runner's interruption and resume: tests/pipeline/test_interrupt.py.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _listing(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _start(out: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "pedcli", "simulate", "-n", "2", "--seed",
                             "1", "--out", str(out), "--quiet"], env=env, cwd=out.parent,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_default_sigint)


def _default_sigint() -> None:
    """Background jobs inherit an ignored SIGINT; a terminal user's Ctrl-C is not ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_staging(proc: subprocess.Popen[bytes], out: Path) -> None:
    """Until the stage has begun writing into its staging folder (.OUT.*.partial)."""
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and proc.poll() is None:
        staged = [p for d in out.parent.glob(f".{out.name}.*.partial") for p in d.iterdir()]
        if staged:
            return
        time.sleep(0.02)
    pytest.fail("the stage never started writing")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_killed_stage_keeps_previous_outputs_and_rerun_completes(
        tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "sessions"
    out.mkdir()
    (out / "simulation.json").write_text('{"previous": true}\n')
    before = _listing(out)
    proc = _start(out)
    _wait_for_staging(proc, out)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert _listing(out) == before
    if sig == signal.SIGINT:
        assert proc.returncode == 130, err
        assert b"Traceback" not in err
        assert list(tmp_path.glob(".sessions.*.partial")) == []  # staging cleaned up
    else:
        assert proc.returncode == -signal.SIGKILL
    # resume: a rerun writes the complete output (a SIGKILL's staging folder is left aside)
    rerun = _start(out)
    _, err = rerun.communicate(timeout=180)
    assert rerun.returncode == 0, err
    after = _listing(out)
    assert after["simulation.json"] != before["simulation.json"]
    assert len([n for n in after if n.endswith(".mcap")]) == 6


def test_ctrl_c_inside_a_command_exits_130_not_0(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """typer turns KeyboardInterrupt into a *returned* 130 under standalone_mode=False;
    pedcli.cli.main must still exit 130 (a pipeline must not take it for success)."""
    import pedcli.simulate.study as study
    from tests.reliability.conftest import call

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "simulate_study", interrupted)
    result = call(["simulate", "-n", "1", "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert result.code == 130
    assert result.err.strip() == "pedcli: interrupted"
