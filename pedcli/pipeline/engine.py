"""Run a pipeline with doit: stages rerun only when their inputs, parameters, command or
the pedcli version changed.

Each stage becomes one doit task:

- ``file_dep``: the stage's dependency files; doit's MD5 checker decides whether their
  *content* changed (it looks at the modification time first and hashes only when it moved);
- ``targets``: the stage's declared outputs (a missing output reruns the stage);
- ``uptodate``: ``doit.tools.config_changed`` over the command line (parameters included)
  and the pedcli version.

doit links a stage to the stages whose outputs it reads and runs them in order. Its state
file (``<work>/.pedcli-state.json``, doit's JSON dependency file) is written atomically after
every successful stage, so an interrupted run keeps what finished and the next run resumes.

A stage runs ``python -m pedcli <command>`` as a subprocess; its own outputs are written
atomically by the stage, so an interrupted or failed stage leaves the previous outputs intact.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from doit.cmd_base import TaskLoader2
from doit.dependency import Dependency, JsonDB, MD5Checker
from doit.doit_cmd import DoitMain
from doit.exceptions import BaseFail, TaskFailed
from doit.loader import generate_tasks
from doit.task import Task
from doit.tools import config_changed

from pedcli import __version__
from pedcli.errors import PipelineError
from pedcli.io.atomic import write_text_atomic
from pedcli.pipeline.spec import Pipeline, Stage
from pedcli.pipeline.status import (
    FAILED,
    INTERRUPTED,
    NOT_RUN,
    RAN,
    UP_TO_DATE,
    WOULD_RUN,
    StageStatus,
    describe_outputs,
)

DEFAULT_PROGRAM: tuple[str, ...] = (sys.executable, "-m", "pedcli")
BACKEND_NAME = "pedcli-json"
INTERRUPT_GRACE_S = 15.0


class StageFailedError(PipelineError):
    """A stage's command failed; ``rows`` holds the status of every stage of the run."""

    def __init__(self, message: str, path: str | Path | None, rows: list[StageStatus]) -> None:
        super().__init__(message, path)
        self.rows = rows


class StateDB(JsonDB):  # type: ignore[misc]
    """doit's JSON dependency file, written atomically, and after every successful stage.

    doit saves a task's state key by key and writes the file once at the end of a run;
    ``deps:`` is the last key it saves for a successful task, so writing then makes the
    state survive a run that is killed later.
    """

    desc = "pedcli: JSON state file, saved after each stage"

    def set(self, task_id: str, dependency: str, value: Any) -> None:
        super().set(task_id, dependency, value)
        if dependency == "deps:":
            self.dump()

    def dump(self) -> None:
        write_text_atomic(self.name, self.codec.encode(self._db))


def _check_state_file(pipeline: Pipeline) -> None:
    """Refuse a corrupt state file with a one-line error instead of doit's traceback."""
    state = pipeline.state_file
    if not state.exists():
        return
    try:
        json.loads(state.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise PipelineError(f"the pipeline state file is unreadable ({exc}); delete it to "
                            "rerun every stage", state) from exc


def _config(stage: Stage) -> dict[str, Any]:
    """What, besides its input files, makes a stage's outputs what they are."""
    return {"argv": list(stage.argv), "pedcli": __version__}


class _StageAction:
    """The doit action of a stage: run its pedcli command as a subprocess."""

    def __init__(self, pipeline: Pipeline, stage: Stage, program: Sequence[str], quiet: bool,
                 log: dict[str, dict[str, Any]]) -> None:
        self.pipeline = pipeline
        self.stage = stage
        self.program = list(program)
        self.quiet = quiet
        self.log = log

    def __call__(self) -> TaskFailed | None:
        stage = self.stage
        entry = self.log.setdefault(stage.name, {})
        entry["start"] = time.perf_counter()
        if stage.out is not None:
            stage.out.parent.mkdir(parents=True, exist_ok=True)
        argv = [*self.program, *stage.argv]
        # its own process group: a Ctrl-C reaches the stage only through us, exactly once
        proc = subprocess.Popen(
            argv, cwd=self.pipeline.root, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL if self.quiet else None, stderr=subprocess.PIPE,
            text=True, errors="replace", process_group=0)
        tail: deque[str] = deque(maxlen=50)
        try:
            assert proc.stderr is not None
            for line in proc.stderr:
                tail.append(line.rstrip("\n"))
                if not self.quiet:
                    sys.stderr.write(line)
                    sys.stderr.flush()
            rc = proc.wait()
        except BaseException:
            _stop(proc)
            entry["end"] = time.perf_counter()
            entry["interrupted"] = True
            raise
        entry["end"] = time.perf_counter()
        entry["returncode"] = rc
        if rc != 0:
            entry["error"] = _error_line(list(tail), rc)
            return TaskFailed(entry["error"])
        missing = [p for p in stage.outputs if not p.exists()]
        if missing:
            rel = describe_outputs(missing, self.pipeline.root)
            entry["error"] = f"finished but did not write the declared output(s) {', '.join(rel)}"
            return TaskFailed(entry["error"])
        return None


def _stop(proc: subprocess.Popen[str]) -> None:
    """Interrupt a running stage like Ctrl-C would, then kill it if it does not stop."""
    if proc.poll() is not None:
        return
    try:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=INTERRUPT_GRACE_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    except ProcessLookupError:
        pass


def _error_line(tail: list[str], rc: int) -> str:
    """The stage's one-line error (``pedcli: error: ...``), or its last line of stderr."""
    for line in reversed(tail):
        if line.startswith("pedcli: "):
            return f"exit {rc}: {line.removeprefix('pedcli: ').strip()}"
    last = next((ln for ln in reversed(tail) if ln.strip()), "")
    return f"exit {rc}" + (f": {last.strip()}" if last else " (no message)")


class _Reporter:
    """A silent doit reporter that records what happened to each task."""

    def __init__(self) -> None:
        self.events: dict[str, str] = {}
        self.failures: dict[str, str] = {}
        self.runtime_errors: list[str] = []

    def initialize(self, tasks: Any, selected_tasks: Any) -> None:
        pass

    def get_status(self, task: Task) -> None:
        pass

    def execute_task(self, task: Task) -> None:
        self.events[task.name] = "running"

    def add_failure(self, task: Task, fail: BaseFail) -> None:
        self.events[task.name] = FAILED
        self.failures[task.name] = fail.get_msg().strip().splitlines()[-1] if fail.get_msg() \
            else type(fail).__name__

    def add_success(self, task: Task) -> None:
        self.events[task.name] = RAN

    def skip_uptodate(self, task: Task) -> None:
        self.events[task.name] = UP_TO_DATE

    def skip_ignore(self, task: Task) -> None:
        self.events[task.name] = NOT_RUN

    def cleanup_error(self, exception: Any) -> None:
        self.runtime_errors.append(str(exception))

    def runtime_error(self, msg: str) -> None:
        self.runtime_errors.append(msg)

    def teardown_task(self, task: Task) -> None:
        pass

    def complete_run(self) -> None:
        pass


class _Loader(TaskLoader2):  # type: ignore[misc]
    """Hands doit the pipeline's stages as tasks, in pipeline order."""

    def __init__(self, task_dicts: list[dict[str, Any]], doit_config: dict[str, Any]) -> None:
        super().__init__()
        self._dicts = task_dicts
        self._config = doit_config

    def setup(self, opt_values: Any) -> None:
        pass

    def load_doit_config(self) -> dict[str, Any]:
        return dict(self._config)

    def load_tasks(self, cmd: Any, pos_args: Any) -> list[Task]:
        return _tasks(self._dicts)


def _tasks(task_dicts: list[dict[str, Any]]) -> list[Task]:
    tasks: list[Task] = []
    for d in task_dicts:
        d = dict(d)
        name = d.pop("basename")
        tasks += list(generate_tasks(name, d))
    return tasks


def _task_dicts(pipeline: Pipeline, action: Callable[[Stage], Any] | None) -> list[dict[str, Any]]:
    return [{
        "basename": s.name,
        "actions": [action(s)] if action is not None else [],
        "file_dep": [str(p) for p in s.file_deps],
        "targets": [str(p) for p in s.outputs],
        "uptodate": [config_changed(_config(s))],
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
    tasks = {t.name: t for t in _tasks(_task_dicts(pipeline, None))}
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
        else:
            reasons.append(_REASONS.get(key, key.replace("_", " ")))
    return "; ".join(reasons) or "out of date"


# --------------------------------------------------------------------------- run


def run(pipeline: Pipeline, force: bool = False, only: str | None = None, quiet: bool = False,
        program: Sequence[str] = DEFAULT_PROGRAM) -> list[StageStatus]:
    """Run the stages that are out of date (all with ``force``; just ``only`` if given).

    Returns one :class:`StageStatus` per selected stage. A failing stage raises
    :class:`StageFailedError` naming the stage, with its one-line error; later stages do
    not run. KeyboardInterrupt stops the running stage (its previous outputs stay), records
    the finished ones in the state file and propagates.
    """
    planned = {r.stage: r for r in plan(pipeline, force=force, only=only)}
    if only is not None:
        missing = [p for p in pipeline.stages[only].file_deps if not p.exists()]
        if missing:
            ups = ", ".join(pipeline.stages[only].upstream) or "none"
            first_missing = describe_outputs(missing, pipeline.root)[0]
            raise PipelineError(f"--only {only}: its input {first_missing} does not exist (run the "
                                f"stages before it first: {ups})", pipeline.path)
    selected = list(planned)
    pipeline.work.mkdir(parents=True, exist_ok=True)
    log: dict[str, dict[str, Any]] = {}
    reporter = _Reporter()
    dicts = _task_dicts(pipeline, lambda s: _StageAction(pipeline, s, program, quiet, log))
    doit_config = {
        "dep_file": str(pipeline.state_file),
        "backend": BACKEND_NAME,
        "check_file_uptodate": "md5",
        "verbosity": 2,
        "reporter": reporter,
    }
    main = DoitMain(_Loader(dicts, doit_config), config_filenames=(),
                    extra_config={"BACKEND": {BACKEND_NAME: f"{__name__}:StateDB"}})
    args = ["run"]
    if force:
        args.append("--always-execute")
    if only is not None:
        args.append("--single")
    args += selected
    try:
        code = main.run(args)
    except KeyboardInterrupt:
        for name, entry in log.items():
            if entry.get("interrupted"):
                reporter.events[name] = INTERRUPTED
        raise
    rows = _rows(pipeline, selected, planned, reporter, log)
    failed = [r for r in rows if r.status == FAILED]
    if failed:
        first = failed[0]
        raise StageFailedError(f"stage '{first.stage}' failed: {first.error}", pipeline.path, rows)
    if code != 0:
        detail = "; ".join(reporter.runtime_errors) or f"doit exit code {code}"
        raise StageFailedError(f"the pipeline did not run: {detail}", pipeline.path, rows)
    return rows


def _rows(pipeline: Pipeline, selected: list[str], planned: dict[str, StageStatus],
          reporter: _Reporter, log: dict[str, dict[str, Any]]) -> list[StageStatus]:
    rows = []
    for name in selected:
        stage = pipeline.stages[name]
        entry = log.get(name, {})
        status = reporter.events.get(name, NOT_RUN)
        if status == "running":
            status = FAILED
        row = StageStatus(stage=name, status=status, outputs=planned[name].outputs,
                          command=stage.command)
        if "start" in entry and "end" in entry:
            row.time_s = entry["end"] - entry["start"]
        if status == RAN:
            row.reason = planned[name].reason or "inputs changed"
        elif status == FAILED:
            row.error = entry.get("error") or reporter.failures.get(name, "failed")
        elif status == NOT_RUN:
            row.reason = "an earlier stage failed" if reporter.failures else ""
        rows.append(row)
    return rows


def write_run_record(pipeline: Pipeline, rows: list[StageStatus]) -> Path:
    """Write ``<work>/pipeline_run.json``: the last run's rows, pedcli version and variables."""
    target = pipeline.work / "pipeline_run.json"
    from pedcli.io.jsonio import write_json

    write_json(target, {
        "pipeline": os.path.relpath(pipeline.path, pipeline.root),
        "pedcli": __version__,
        "variables": pipeline.variables,
        "stages": [r.to_dict() for r in rows],
    })
    return target
