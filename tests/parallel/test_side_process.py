"""SideProcess: a stage's serial steps in one more process, its imports done there first."""

from __future__ import annotations

import os
import sys
import time

import pytest

from pedcli.parallel import SideProcess, TaskPool


def _has_module(name: str) -> bool:
    return name in sys.modules


def test_steps_run_in_the_side_process_after_its_imports() -> None:
    with SideProcess(["colorsys"]) as side:
        assert side.submit(os.getpid).result() != os.getpid()
        assert side.submit(_has_module, "colorsys").result()
        with pytest.raises(ValueError):
            side.submit(int, "not a number").result()
        with TaskPool(workers=2, side=side) as pool:
            assert pool.submit_side(os.getpid).result() != os.getpid()
    with TaskPool() as pool:  # without a side process: here, now
        assert pool.submit_side(os.getpid).result() == os.getpid()


def test_a_failing_stage_stops_the_side_process() -> None:
    with pytest.raises(RuntimeError), SideProcess() as side:
        pid = side.submit(os.getpid).result()
        side.submit(time.sleep, 60)
        raise RuntimeError("the stage failed")
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)

