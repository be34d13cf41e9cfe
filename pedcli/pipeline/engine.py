"""Run a pipeline: stages rerun only when their inputs, parameters, command or the pedcli
version changed; independent stages may run side by side.

doit decides what is up to date. Each stage is one doit task:

- ``file_dep``: the stage's dependency files; :class:`MD5Checker` decides whether their
  *content* changed (it hashes a file only when its size, modification time, inode change
  time or inode moved: a file rewritten with its size and modification time kept, by
  ``cp -p``, ``rsync -t`` or ``touch -r``, still has a new change time, which no program can
  set);
- ``targets``: the stage's declared outputs (a missing output reruns the stage);
- ``uptodate``: ``doit.tools.config_changed`` over the command line (parameters included)
  and the pedcli version.

graphlib orders the stages (``get_ready()``/``done()``): a stage is checked, and started if
out of date, once every stage it reads from has finished, so the check sees the inputs the
run produced. Up to ``jobs`` stages run at once. doit's state file
(``<work>/.pedcli-state.json``, its JSON dependency file) is written atomically after every
successful stage, so an interrupted run keeps what finished and the next run resumes.

A stage runs ``python -m pedcli <command>`` as a subprocess
(:mod:`pedcli.pipeline.stage_process`); its own outputs are written atomically by the stage,
so an interrupted or failed stage leaves the previous outputs intact.
"""

from __future__ import annotations

import graphlib
import hashlib
import json
import os
import queue
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from doit.dependency import Dependency, JsonDB, get_file_md5
from doit.dependency import MD5Checker as _DoitMD5Checker
from doit.loader import generate_tasks
from doit.task import Task
from doit.tools import config_changed

from pedcli import __version__
from pedcli.errors import PedcliWarning, PipelineError
from pedcli.io.atomic import write_text_atomic
from pedcli.pipeline.spec import Pipeline, Stage
from pedcli.pipeline.stage_process import StageProcess, StageRun, stop_all
from pedcli.pipeline.status import (
    FAILED,
    INTERRUPTED,
    NOT_RUN,
    RAN,
    UP_TO_DATE,
    WOULD_RUN,
    StageStatus,
    describe_outputs,
    summarize_outputs,
)

DEFAULT_PROGRAM: tuple[str, ...] = (sys.executable, "-m", "pedcli")


class StageFailedError(PipelineError):
    """A stage's command failed; ``rows`` holds the status of every stage of the run."""

    def __init__(self, message: str, path: str | Path | None, rows: list[StageStatus]) -> None:
        super().__init__(message, path)
        self.rows = rows


class StateDB(JsonDB):  # type: ignore[misc]
    """doit's JSON dependency file, written atomically, and after every successful stage.

    doit saves a task's state key by key; ``deps:`` is the last key it saves for a
    successful task, so writing then makes the state survive a run that is killed later.
    """

    def set(self, task_id: str, dependency: str, value: Any) -> None:
        super().set(task_id, dependency, value)
        if dependency == "deps:":
            self.dump()

    def dump(self) -> None:
        write_text_atomic(self.name, self.codec.encode(self._db))


def _same_stat(st: os.stat_result, state: Sequence[Any]) -> bool:
    """``st`` has the size, modification time, change time and inode ``state`` recorded
    (``[mtime, size, md5, ctime_ns, inode]``)."""
    return (len(state) >= 5 and st.st_mtime == state[0] and st.st_size == state[1]
            and st.st_ctime_ns == state[3] and st.st_ino == state[4])


class MD5Checker(_DoitMD5Checker):  # type: ignore[misc]
    """doit's MD5 checker, with the inode change time and the inode in the fast path.

    doit's own checker takes a file whose modification time did not move as unchanged, so a
    dependency rewritten with its size and modification time kept (``cp -p``, ``rsync -t``,
    ``touch -r``, a tool restoring times) left its stage "up to date". The change time
    (``st_ctime_ns``) moves with every write and every ``utime`` call and cannot be set by a
    program; so a file is hashed again when any of size, modification time, change time or
    inode moved (a ``chmod`` or a new hard link too: then it is hashed and found the same).
    The state is ``[mtime, size, md5, ctime_ns, inode]``; a state of an earlier pedcli
    (``[mtime, size, md5]``) is judged as doit judged it until the stage runs again (hashing
    it on every run would cost every check of a large work folder). The class keeps doit's
    name, so that doit does not rerun every stage for a changed checker.
    """

    def check_modified(self, file_path: str, file_stat: os.stat_result,
                       state: Sequence[Any]) -> bool:
        if len(state) < 5:
            return bool(super().check_modified(file_path, file_stat, state[:3]))
        if _same_stat(file_stat, state):
            return False
        if file_stat.st_size != state[1]:
            return True
        return bool(state[2] != get_file_md5(file_path))

    def get_state(self, dep: str, current_state: Sequence[Any] | None) -> list[Any] | None:
        st = os.stat(dep)
        if current_state and _same_stat(st, current_state):
            return None
        return [st.st_mtime, st.st_size, get_file_md5(dep), st.st_ctime_ns, st.st_ino]


def _check_state_file(pipeline: Pipeline) -> None:
    """Refuse a corrupt state file with a one-line error instead of doit's traceback."""
    state = pipeline.state_file
    if not state.exists():
        return
    try:
        json.loads(state.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise PipelineError(f"the pipeline state file is unreadable ({exc}); delete it to "
                            "rerun every stage", state) from exc


def _warn_of_stages_gone(pipeline: Pipeline) -> None:
    """One warning per stage the state file records but the pipeline no longer has whose
    outputs are still in ``work``: they are left from an earlier run (a report over the
    work folder would show them beside this run's), not written by this pipeline."""
    try:
        state = json.loads(pipeline.state_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return  # absent (or refused by _check_state_file)
    if not isinstance(state, dict):
        return
    for name, record in state.items():
        if name in pipeline.stages or not isinstance(record, dict):
            continue
        values = record.get("_values_:")
        outputs = values.get(OutputsUnchanged.KEY) if isinstance(values, dict) else None
        left = sorted(Path(o) for o in outputs if Path(o).is_file()) if isinstance(
            outputs, dict) else []
        if left:
            shown = describe_outputs(left, pipeline.root)
            warnings.warn(PedcliWarning(
                f"{pipeline.path}: stage '{name}' of an earlier run is no longer in this "
                f"pipeline; its outputs {summarize_outputs(shown)} are left from that run, not "
                "written by this one: remove them if they are not wanted"),
                stacklevel=2)


class OutputsUnchanged:
    """doit ``uptodate``: the stage's outputs are still the files its last run wrote.

    doit reruns a stage whose output is missing, not one whose output was edited, cut or
    replaced since (a make-style check): the stage showed as up to date and the stages
    after it read the edited file. The size, modification time, change time, inode and MD5
    of every output are saved with the stage's success; an output whose size, times or inode
    moved is hashed again and the stage reruns when its content changed (the change time
    as in :class:`MD5Checker`; a record without it, of an earlier pedcli, is judged by size
    and modification time). A state file without the record is not judged by it (None)."""

    KEY = "_pedcli_outputs"

    def __init__(self, outputs: Sequence[Path]) -> None:
        self.outputs = [str(p) for p in outputs]
        self.changed: list[str] = []

    def configure_task(self, task: Task) -> None:
        task.value_savers.append(lambda: {self.KEY: {p: _fingerprint(p) for p in self.outputs}})

    def __call__(self, task: Task, values: dict[str, Any]) -> bool | None:
        last = values.get(self.KEY)
        if not isinstance(last, dict):
            return None
        self.changed = [p for p in self.outputs if not _same_file(p, last.get(p))]
        return not self.changed

    def __repr__(self) -> str:
        return f"OutputsUnchanged({len(self.outputs)} files)"


def _fingerprint(path: str) -> dict[str, Any] | None:
    try:
        st = os.stat(path)
        return {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "ctime_ns": st.st_ctime_ns,
                "inode": st.st_ino, "md5": _md5(path)}
    except OSError:
        return None


def _md5(path: str) -> str:
    digest = hashlib.md5(usedforsecurity=False)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _same_file(path: str, last: Any) -> bool:
    """``path`` holds what ``last`` (a fingerprint) recorded; a missing output is left to
    doit's own check (it reruns the stage)."""
    try:
        st = os.stat(path)
    except OSError:
        return True
    if not isinstance(last, dict):
        return False
    if st.st_size == last.get("size") and st.st_mtime_ns == last.get("mtime_ns") and (
            "ctime_ns" not in last  # an earlier pedcli's record
            or (st.st_ctime_ns == last["ctime_ns"] and st.st_ino == last.get("inode"))):
        return True
    try:
        return st.st_size == last.get("size") and _md5(path) == last.get("md5")
    except OSError:
        return False


def _config(stage: Stage) -> dict[str, Any]:
    """What, besides its input files, makes a stage's outputs what they are."""
    return {"argv": list(stage.argv), "pedcli": __version__}


def _tasks(task_dicts: list[dict[str, Any]]) -> list[Task]:
    tasks: list[Task] = []
    for d in task_dicts:
        d = dict(d)
        name = d.pop("basename")
        tasks += list(generate_tasks(name, d))
    return tasks


def _task_dicts(pipeline: Pipeline) -> list[dict[str, Any]]:
    """The stages as doit task dicts (no actions: doit only checks, the scheduler runs)."""
    return [{
        "basename": s.name,
        "actions": [],
        "file_dep": [str(p) for p in s.file_deps],
        "targets": [str(p) for p in s.outputs],
        "uptodate": [config_changed(_config(s)), OutputsUnchanged(s.outputs)],
        "verbosity": 2,
        "doc": s.description,
    } for s in pipeline.stages.values()]


def _selection(pipeline: Pipeline, only: str | None) -> list[str]:
    if only is None:
        return list(pipeline.stages)
    if only not in pipeline.stages:
        raise PipelineError(f"--only {only}: no such stage (stages: "
                            f"{', '.join(pipeline.stages)})", pipeline.path)
    return [only]


# --------------------------------------------------------------------------- plan


_REASONS = {
    "uptodate_false": "its command, parameters or the pedcli version changed",
    "has_no_dependencies": "it has no dependencies",
    "checker_changed": "the way inputs are checked changed",
}


def plan(pipeline: Pipeline, force: bool = False, only: str | None = None) -> list[StageStatus]:
    """What ``run`` would do, stage by stage, and why (nothing is executed or written).

    Uses doit's own dependency check against the state file. A stage after one that would
    run is reported as running too (its inputs are about to change).
    """
    _check_state_file(pipeline)
    selected = _selection(pipeline, only)
    tasks = {t.name: t for t in _tasks(_task_dicts(pipeline))}
    dep = Dependency(StateDB, str(pipeline.state_file), checker_cls=MD5Checker)
    rows: list[StageStatus] = []
    will_run: set[str] = set()
    for name in selected:
        stage = pipeline.stages[name]
        outs = describe_outputs(stage.outputs, pipeline.root)
        row = StageStatus(stage=name, status=WOULD_RUN, outputs=outs, command=stage.command)
        if force:
            row.reason = "--force"
        elif not dep._in(name):
            row.reason = "never ran (no record in the state file)"
        else:
            row.reason = _why(pipeline, stage, dep, tasks, will_run)
        if row.reason:
            will_run.add(name)
        else:
            row.status = UP_TO_DATE
        rows.append(row)
    return rows


def _why(pipeline: Pipeline, stage: Stage, dep: Dependency, tasks: dict[str, Task],
         will_run: set[str]) -> str:
    ups = [u for u in stage.upstream if u in will_run]
    if ups:
        return f"after {', '.join(ups)} (its inputs will change)"
    status = dep.get_status(tasks[stage.name], tasks, get_log=True)
    if status.status == "up-to-date":
        return ""
    reasons: list[str] = []
    for key, value in status.reasons.items():
        if key == "missing_target":
            reasons.append("output missing: " + ", ".join(
                describe_outputs([Path(v) for v in value], pipeline.root)))
        elif key in ("changed_file_dep", "missing_file_dep"):
            what = "changed" if key == "changed_file_dep" else "missing"
            files = describe_outputs([Path(v) for v in value], pipeline.root)
            shown = ", ".join(files[:3]) + (f" (+{len(files) - 3} more)" if len(files) > 3 else "")
            reasons.append(f"input {what}: {shown}")
        elif key in ("added_file_dep", "removed_file_dep"):
            if value:
                reasons.append(f"inputs {key.split('_')[0]}: {len(value)} file(s)")
        elif key == "uptodate_false":
            for utd, _args, _kwargs in value:
                if isinstance(utd, OutputsUnchanged):
                    files = describe_outputs([Path(v) for v in utd.changed], pipeline.root)
                    reasons.append("output changed since the stage wrote it: "
                                   + ", ".join(files[:3])
                                   + (f" (+{len(files) - 3} more)" if len(files) > 3 else ""))
                else:
                    reasons.append(_REASONS[key])
        else:
            reasons.append(_REASONS.get(key, key.replace("_", " ")))
    return "; ".join(reasons) or "out of date"


# --------------------------------------------------------------------------- run


class _Scheduler:
    """Runs the selected stages: up to ``jobs`` at a time, each once its upstream finished.

    graphlib's ``get_ready()``/``done()`` say which stages may start; among the ready ones
    the earliest in the file starts first. Every doit call (the up-to-date check, saving a
    success to the state file) happens in this, the calling thread; a worker thread per
    running stage only waits for its subprocess. After a failure nothing new starts and the
    running stages finish (their successes are recorded).
    """

    def __init__(self, pipeline: Pipeline, selected: list[str], force: bool, quiet: bool,
                 program: Sequence[str], jobs: int) -> None:
        self.pipeline = pipeline
        self.force = force
        self.quiet = quiet
        self.program = list(program)
        self.jobs = jobs
        self.order = {name: i for i, name in enumerate(selected)}
        self.tasks = {t.name: t for t in _tasks(_task_dicts(pipeline))}
        self.dep = Dependency(StateDB, str(pipeline.state_file), checker_cls=MD5Checker)
        self.graph: graphlib.TopologicalSorter[str] = graphlib.TopologicalSorter(
            {n: [u for u in pipeline.stages[n].upstream if u in self.order] for n in selected})
        self.graph.prepare()
        self.ready: list[str] = []
        self.running: dict[str, StageProcess] = {}
        self.finished: queue.Queue[StageRun] = queue.Queue()
        self.status: dict[str, str] = {}
        self.runs: dict[str, StageRun] = {}
        self.first_failure: str | None = None
        self.t0 = time.perf_counter()

    def run(self) -> None:
        """Run to the end; on KeyboardInterrupt stop every running stage, then re-raise."""
        try:
            self._fill()
            while self.running:
                self._finish(self._next_finished())
                self._fill()
        except KeyboardInterrupt:
            stop_all(list(self.running.values()))
            for name in self.running:
                self.status[name] = INTERRUPTED
            raise
        self.dep.close()

    def _next_finished(self) -> StageRun:
        while True:  # a short timeout keeps the wait interruptible by Ctrl-C everywhere
            try:
                return self.finished.get(timeout=0.5)
            except queue.Empty:
                continue

    def _fill(self) -> None:
        """Start ready stages while slots are free (up-to-date ones are skipped at once)."""
        while self.first_failure is None and len(self.running) < self.jobs:
            self.ready = sorted({*self.ready, *self.graph.get_ready()}, key=self.order.__getitem__)
            if not self.ready:
                return
            self._begin(self.ready.pop(0))

    def _begin(self, name: str) -> None:
        task = self.tasks[name]
        res = self.dep.get_status(task, self.tasks)
        if res.status == "error":
            self._fail(name, f"ERROR: Task '{name}' checking dependencies: "
                             f"{res.get_error_message()}")
            return
        if res.status == "up-to-date" and not self.force:
            self.status[name] = UP_TO_DATE
            self.graph.done(name)
            return
        task.init_options()
        proc = StageProcess(self.pipeline.stages[name], self.program, self.pipeline.root,
                            self.quiet, stream=self.jobs == 1)
        self.running[name] = proc
        self.status[name] = "running"
        threading.Thread(target=lambda: self.finished.put(proc.wait()), daemon=True,
                         name=f"stage-{name}").start()

    def _finish(self, run: StageRun) -> None:
        del self.running[run.name]
        self.runs[run.name] = run
        self._print(run)
        if run.error:
            self._fail(run.name, run.error)
            return
        task = self.tasks[run.name]
        task.save_extra_values()
        try:
            self.dep.save_success(task)  # the state file is written here (StateDB)
        except FileNotFoundError as exc:
            self._fail(run.name, f"ERROR: Task '{run.name}' saving success: Dependent file "
                                 f"'{exc.filename}' does not exist.")
            return
        self.status[run.name] = RAN
        self.graph.done(run.name)

    def _fail(self, name: str, error: str) -> None:
        self.status[name] = FAILED
        self.runs.setdefault(name, StageRun(name)).error = error
        self.dep.remove_success(self.tasks[name])
        if self.first_failure is None:
            self.first_failure = name

    def _print(self, run: StageRun) -> None:
        """A stage's kept output, whole, once it finished (stages that ran side by side)."""
        if not (run.stdout or run.stderr):
            return
        sys.stderr.write(f"--- stage {run.name}: {run.end - run.start:.1f} s ---\n")
        sys.stderr.flush()
        sys.stdout.write(run.stdout)
        sys.stdout.flush()
        sys.stderr.write(run.stderr)
        sys.stderr.flush()

    def rows(self, planned: dict[str, StageStatus]) -> list[StageStatus]:
        """One row per selected stage, with start/end in s since the run started."""
        rows = []
        for name in self.order:
            run = self.runs.get(name)
            status = self.status.get(name, NOT_RUN)
            row = StageStatus(stage=name, status=status, outputs=planned[name].outputs,
                              command=self.pipeline.stages[name].command)
            if run is not None and run.end:
                row.time_s = run.end - run.start
                row.start_s = round(run.start - self.t0, 3)
                row.end_s = round(run.end - self.t0, 3)
            if status == RAN:
                row.reason = planned[name].reason or "inputs changed"
            elif status == FAILED and run is not None:
                row.error = run.error
            elif status == NOT_RUN:
                row.reason = "an earlier stage failed" if self.first_failure else ""
            rows.append(row)
        return rows


def run(pipeline: Pipeline, force: bool = False, only: str | None = None, quiet: bool = False,
        program: Sequence[str] = DEFAULT_PROGRAM, jobs: int | None = None) -> list[StageStatus]:
    """Run the stages that are out of date (all with ``force``; just ``only`` if given).

    ``jobs``: how many stages may run at once (default: the pipeline's ``jobs:``, else 1).
    Returns one :class:`StageStatus` per selected stage. A failing stage raises
    :class:`StageFailedError` naming the (first) failed stage, with its one-line error; no
    stage starts after it, those already running finish. KeyboardInterrupt stops the running
    stages (their previous outputs stay), keeps the finished ones in the state file and
    propagates.
    """
    planned = {r.stage: r for r in plan(pipeline, force=force, only=only)}
    if only is not None:
        missing = [p for p in pipeline.stages[only].file_deps if not p.exists()]
        if missing:
            ups = ", ".join(pipeline.stages[only].upstream) or "none"
            first_missing = describe_outputs(missing, pipeline.root)[0]
            raise PipelineError(f"--only {only}: its input {first_missing} does not exist (run the "
                                f"stages before it first: {ups})", pipeline.path)
    pipeline.work.mkdir(parents=True, exist_ok=True)
    _warn_of_stages_gone(pipeline)
    scheduler = _Scheduler(pipeline, list(planned), force, quiet, program,
                           jobs if jobs is not None else pipeline.jobs)
    scheduler.run()
    rows = scheduler.rows(planned)
    if scheduler.first_failure is not None:
        first = next(r for r in rows if r.stage == scheduler.first_failure)
        raise StageFailedError(f"stage '{first.stage}' failed: {first.error}", pipeline.path, rows)
    return rows

def write_run_record(pipeline: Pipeline, rows: list[StageStatus], jobs: int | None = None) -> Path:
    """Write ``<work>/pipeline_run.json``: the last run's rows (each stage's start and end),
    the stages allowed at once, the pedcli version and the variables."""
    target = pipeline.work / "pipeline_run.json"
    from pedcli.io.jsonio import write_json

    write_json(target, {
        "pipeline": os.path.relpath(pipeline.path, pipeline.root),
        "pedcli": __version__,
        "variables": pipeline.variables,
        "jobs": jobs if jobs is not None else pipeline.jobs,
        "stages": [r.to_dict() for r in rows],
    })
    return target
