"""Progress as plain lines, for stderr that is not a terminal (a batch job's or CI's log).

:class:`PlainProgress` offers the part of :class:`rich.progress.Progress` the commands use
(``add_task``, ``update``, ``advance``). From :data:`FIRST_LINE_AFTER_S` on, it writes a line
each time a task passes another tenth of its total (every step when it has at most ten) and
when its step changes name after a quiet spell; and one when the task ends. A command that
fails early (bad input) thus prints its one error line alone::

    simulate: 1/12 (8%) after 1.2 s
    simulate: 3/12 (25%) after 4.1 s
    train: 40/101 (40%) [svm split 3] after 6.0 s
    simulate: done 12/12 (100%) in 15.2 s
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, TextIO

QUIET_SPELL_S = 5.0  # a renamed step is shown when nothing was written for this long
FIRST_LINE_AFTER_S = 2.0  # no line before: quick commands (and quick refusals) stay quiet


@dataclass
class _Task:
    name: str
    description: str
    total: float | None
    completed: float = 0.0
    started: float = 0.0
    last_line: float = 0.0
    last_tenth: int = -1


class PlainProgress:
    """Plain progress lines on ``stream`` (default: the current ``sys.stderr``)."""

    def __init__(self, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._stream = stream
        self._clock = clock
        self._tasks: list[_Task] = []

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if kind is not None:
            return  # the error is the last line
        for task in self._tasks:
            done = _count(task.completed, task.total)
            self._line(task, f"done {done} in {self._clock() - task.started:.1f} s")

    def add_task(self, description: str, total: float | None = None, **_: Any) -> int:
        now = self._clock()
        self._tasks.append(_Task(description, description, total, started=now))
        return len(self._tasks) - 1

    def advance(self, task_id: int, advance: float = 1) -> None:
        task = self._tasks[task_id]
        self.update(task_id, completed=task.completed + advance)

    def update(self, task_id: int, *, completed: float | None = None,
               total: float | None = None, description: str | None = None,
               advance: float | None = None, **_: Any) -> None:
        task = self._tasks[task_id]
        if total is not None:
            task.total = total
        if advance is not None:
            task.completed += advance
        if completed is not None:
            task.completed = completed
        renamed = description is not None and description != task.description
        if description is not None:
            task.description = description
        tenth = self._tenth(task)
        now = self._clock()
        if task.completed <= 0 or now - task.started < FIRST_LINE_AFTER_S:
            return  # nothing done yet, or quick: a bad input's one error line stays alone
        if tenth > task.last_tenth or (renamed and now - task.last_line >= QUIET_SPELL_S):
            task.last_tenth = max(tenth, task.last_tenth)
            step = f" [{task.description}]" if task.description != task.name else ""
            self._line(task, f"{_count(task.completed, task.total)}{step} after "
                             f"{now - task.started:.1f} s")

    @staticmethod
    def _tenth(task: _Task) -> int:
        """Progress in steps to report: items when the total is small, else tenths."""
        if not task.total:
            return -1
        if task.total <= 10:
            return int(task.completed)
        return int(10 * task.completed / task.total)

    def _line(self, task: _Task, text: str) -> None:
        task.last_line = self._clock()
        stream = self._stream or sys.stderr
        stream.write(f"{task.name}: {text}\n")
        stream.flush()


def _count(completed: float, total: float | None) -> str:
    done = f"{completed:g}"
    if not total:
        return done
    return f"{done}/{total:g} ({100 * completed / total:.0f}%)"
