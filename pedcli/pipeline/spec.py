"""The pipeline file format: stages of pedcli commands with dependencies, outputs and parameters.

A pipeline file is YAML::

    description: what the pipeline does          # optional
    work: results/smoke                          # required: stage outputs and the state file
    jobs: 2                                      # optional: stages run at once (default 1)
    vars:                                        # optional: ${name} variables
      logs: sample_logs
      seed: 7
    stages:                                      # required, in a sensible order
      ingest:
        command: ingest ${logs} --out ${out}     # a pedcli command, without "pedcli"
        out: ${work}/tracks                      # optional: the stage's output folder (${out})
        deps: [${logs}]                          # input files/folders or other stages' outputs
        outputs: [pedestrians.parquet, ...]      # required: files the stage writes (in out)
        params: {seed: ${seed}}                  # optional: appended as --seed 7

Paths are relative to the directory ``pedcli run`` is started in. A dependency that is
another stage's ``out`` folder stands for that stage's declared outputs; an input folder
stands for every (non-hidden) file in it. ``--set name=value`` overrides a variable and
``--set stage.param=value`` a stage parameter. Every problem raises
:class:`~pedcli.errors.PipelineError` naming the file and the key.
"""

from __future__ import annotations

import graphlib
import math
import os
import re
import shlex
import warnings
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pedcli.errors import PedcliWarning, PipelineError
from pedcli.io import outdir
from pedcli.io.csv_reader import damage_note
from pedcli.io.files import check_regular, read_text, special_file, walk
from pedcli.io.yamlio import load_yaml
from pedcli.pipeline.format import NAME_PATTERN, VAR_PATTERN, check_document
from pedcli.pipeline.outputs import COMMAND_OUTPUTS, command_outputs

BUILTIN_VARS = ("work", "out", "pipeline_dir")
STATE_FILE_NAME = ".pedcli-state.json"

_NAME_RE = re.compile(NAME_PATTERN)
_VAR_NAME_RE = re.compile(VAR_PATTERN)
_REF_RE = re.compile(r"\$\$|\$\{([^}]*)\}")
_FORBIDDEN_COMMANDS = ("run",)

Scalar = str | int | float | bool


@dataclass(frozen=True)
class Stage:
    """One stage: the pedcli command line it runs and the files it reads and writes.

    ``argv`` is the command (without the program), parameters appended; ``file_deps`` the
    dependency files after expanding folders (absolute); ``outputs`` the declared outputs
    (absolute); ``upstream`` the stages whose outputs it reads.
    """

    name: str
    argv: tuple[str, ...]
    out: Path | None
    deps: tuple[str, ...]
    file_deps: tuple[Path, ...]
    outputs: tuple[Path, ...]
    params: dict[str, Any]
    upstream: tuple[str, ...]
    description: str = ""

    @property
    def command(self) -> str:
        """The command line as a user would type it after ``pedcli``."""
        return shlex.join(self.argv)


@dataclass(frozen=True)
class Pipeline:
    """A validated pipeline: stages in an order where every stage follows its upstream."""

    path: Path
    name: str
    description: str
    root: Path
    work: Path
    variables: dict[str, str]
    stages: dict[str, Stage] = field(default_factory=dict)
    jobs: int = 1

    @property
    def state_file(self) -> Path:
        """doit's dependency file: what ran, with the state of its inputs."""
        return self.work / STATE_FILE_NAME

    def downstream(self, name: str) -> list[str]:
        """Stages that (transitively) read the outputs of ``name``, in pipeline order."""
        hit = {name}
        out = []
        for stage in self.stages.values():
            if any(u in hit for u in stage.upstream):
                hit.add(stage.name)
                out.append(stage.name)
        return out


def load_pipeline(path: str | Path, overrides: Sequence[str] = (), root: str | Path | None = None,
                  commands: Collection[str] | None = None) -> Pipeline:
    """Read and validate the pipeline file ``path``.

    ``overrides`` are ``--set`` strings (``name=value`` or ``stage.param=value``); ``root``
    the folder relative paths start from (default: the current directory); ``commands`` the
    pedcli command names a stage may run (None: not checked).
    """
    p = Path(path)
    if p.is_dir():
        raise PipelineError("a folder, not a pipeline file (a YAML file such as "
                            "pipelines/smoke.yaml)", p)
    check_regular(p)
    if not p.is_file():
        raise PipelineError("no such pipeline file", p)
    try:
        text = read_text(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise PipelineError(f"cannot read the pipeline file: {exc}", p) from exc
    note = damage_note(p)
    pipeline = parse_pipeline(text, p, overrides=overrides, root=root, commands=commands)
    if note:  # a file cut short may still parse (e.g. a shorter out path): said once read
        warnings.warn(PedcliWarning(f"{p}: {note}"), stacklevel=2)
    return pipeline


def parse_overrides(overrides: Sequence[str], path: Path) -> dict[str, Scalar]:
    """``["seed=3", "train.test_size=0.3"]`` -> ``{"seed": 3, "train.test_size": 0.3}``.

    Values are read as YAML scalars (so numbers stay numbers); anything else stays a string.
    """
    out: dict[str, Scalar] = {}
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise PipelineError(f"--set {item!r}: expected key=value", path)
        parts = key.split(".")
        if len(parts) > 2 or not all(_VAR_NAME_RE.match(x) or _NAME_RE.match(x) for x in parts):
            raise PipelineError(f"--set {item!r}: the key must be a variable name or "
                                "stage.param", path)
        value: Any
        try:
            value = yaml.safe_load(raw) if raw.strip() else raw
        except (yaml.YAMLError, ValueError):
            value = raw
        if not isinstance(value, (str, int, float, bool)):
            value = raw
        out[key] = value
    return out


def parse_pipeline(text: str, path: str | Path, overrides: Sequence[str] = (),
                   root: str | Path | None = None,
                   commands: Collection[str] | None = None) -> Pipeline:
    """Parse and validate pipeline YAML ``text`` (``path`` names it in errors)."""
    path = Path(path)
    root_dir = Path(os.path.abspath(root if root is not None else os.getcwd()))
    doc = _load_yaml(text, path)
    check_document(doc, path)
    sets = parse_overrides(overrides, path)

    # variables: declared ones, --set overrides, then built-ins
    raw_vars = doc.get("vars") or {}
    variables: dict[str, Scalar] = {}
    for name, value in raw_vars.items():
        if name in BUILTIN_VARS:
            raise PipelineError(f"vars.{name}: '{name}' is built in and cannot be redefined",
                                path)
        if value is None:  # required: must be given with --set
            continue
        variables[name] = _scalar(value, f"vars.{name}", path)
    required = [n for n, v in raw_vars.items() if v is None]
    stage_sets: dict[str, dict[str, Scalar]] = {}
    for key, value in sets.items():
        if "." in key:
            st, param = key.split(".")
            stage_sets.setdefault(st, {})[param] = value
        elif key == "work":
            doc = {**doc, "work": value}
        elif key in variables or key in raw_vars:
            variables[key] = value
        else:
            known = ", ".join(sorted(variables)) or "none"
            raise PipelineError(f"--set {key}: no such variable (declared: {known}; "
                                "use stage.param for a stage parameter)", path)

    for name in required:
        if name not in variables:
            raise PipelineError(f"vars.{name}: no value; give one with --set {name}=VALUE", path)
    resolver = _Resolver(variables, path)
    # ${pipeline_dir} may place work beside the pipeline file; ${work} is defined after it
    resolver.builtins = {"pipeline_dir": str(path.parent)}
    work_raw = _scalar(doc["work"], "work", path)
    work_str = resolver.sub(str(work_raw), "work")
    if not work_str.strip():
        raise PipelineError("'work' must be a folder path", path)
    work = _abs(root_dir, work_str)
    problem = outdir.folder_problem(work)
    if problem:
        raise PipelineError(f"work: {work_str!r} {problem}", path)
    # the user named the folder (--set work=..., or --set of a variable work is made of)
    named = "work" in sets or bool(resolver.used & set(sets))
    if not named:
        _check_work_at_home(work, work_str, root_dir, path)
    resolver.builtins = {"work": work_str, "pipeline_dir": str(path.parent)}
    resolved_vars = {n: resolver.value(n) for n in variables}

    raw_stages = doc["stages"]
    for st in stage_sets:
        if st not in raw_stages:
            raise PipelineError(f"--set {st}.…: no stage named '{st}' (stages: "
                                f"{', '.join(map(str, raw_stages))})", path)

    drafts = [_parse_stage(name, body, stage_sets.get(str(name), {}), resolver, root_dir,
                           path, commands)
              for name, body in raw_stages.items()]
    stages = _link(drafts, root_dir, work, path)
    description = doc.get("description") or ""
    return Pipeline(path=path, name=path.stem, description=description, root=root_dir,
                    work=work, variables=resolved_vars, stages=stages,
                    jobs=int(doc.get("jobs", 1)))


# --------------------------------------------------------------------------- helpers


def _load_yaml(text: str, path: Path) -> Any:
    try:
        return load_yaml(text)  # repeated keys and alias bombs refused
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        hint = " (quote values with ${...} inside [ ] or { })" if "{" in str(problem) else ""
        raise PipelineError(f"not valid YAML{where}: {' '.join(str(problem).split())}{hint}",
                            path) from exc
    except (ValueError, TypeError, OverflowError, RecursionError) as exc:
        # the safe constructors raise these for impossible dates, huge numbers, deep nesting
        raise PipelineError(f"not valid YAML: {type(exc).__name__}: {exc}", path) from exc


def _check_work_at_home(work: Path, work_str: str, root: Path, path: Path) -> None:
    """A pipeline file's own ``work`` must lie (resolved) inside the folder ``pedcli run``
    is started in or the pipeline file's folder: a file that points its outputs elsewhere
    (``work: /etc/x``, ``work: ../../x``) writes only where the user names that folder
    (``--set work=...``)."""
    home = Path(os.path.abspath(path.parent))
    if outdir.is_within(work, root) or outdir.is_within(work, home):
        return
    where = (f"the folder pedcli run is started in and the pipeline's own folder ({root})"
             if outdir.resolved(root) == outdir.resolved(home) else
             f"the folder pedcli run is started in ({root}) and the pipeline's own folder "
             f"({home})")
    raise PipelineError(f"work: {work_str!r} ({outdir.resolved(work)}) lies outside {where}; "
                        f"to write there, name it: --set work={shlex.quote(work_str)}", path)


def _scalar(value: Any, key: str, path: Path) -> Scalar:
    if isinstance(value, bool | int | float | str):
        if isinstance(value, float) and not math.isfinite(value):
            raise PipelineError(f"{key}: {value} is not a usable value", path)
        return value
    found = "nothing (null)" if value is None else type(value).__name__
    raise PipelineError(f"{key}: expected a text or number value, found {found}", path)


def _text(value: Scalar) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _abs(root: Path, p: str) -> Path:
    return Path(os.path.normpath(os.path.join(root, os.path.expanduser(p))))


class _Resolver:
    """``${name}`` substitution with cycle detection; ``$$`` is a literal ``$``."""

    def __init__(self, variables: dict[str, Scalar], path: Path) -> None:
        self.variables = variables
        self.path = path
        self.builtins: dict[str, str] = {}
        self._cache: dict[str, str] = {}
        self.used: set[str] = set()  # variables substituted so far (nested ones included)

    def value(self, name: str, stack: tuple[str, ...] = ()) -> str:
        self.used.add(name)
        if name in self._cache:
            return self._cache[name]
        if name in stack:
            cycle = " -> ".join((*stack[stack.index(name):], name))
            raise PipelineError(f"vars: variables refer to each other in a cycle: {cycle}",
                                self.path)
        raw = self.variables[name]
        text = self.sub(_text(raw), f"vars.{name}", (*stack, name)) if isinstance(raw, str) \
            else _text(raw)
        self._cache[name] = text
        return text

    def sub(self, text: str, key: str, stack: tuple[str, ...] = (),
            local: Mapping[str, str] | None = None) -> str:
        def repl(m: re.Match[str]) -> str:
            if m.group(0) == "$$":
                return "$"
            name = m.group(1).strip()
            if local is not None and name in local:
                return local[name]
            if name in self.builtins:
                return self.builtins[name]
            if name in self.variables:
                return self.value(name, stack)
            if name == "out":
                raise PipelineError(f"{key}: ${{out}} is only defined in a stage that has "
                                    "'out'", self.path)
            if name == "work":  # work itself, or a variable work is made of
                raise PipelineError(f"{key}: ${{work}} cannot be used in work itself (nor in "
                                    "a variable work is made of)", self.path)
            known = ", ".join(sorted({*self.variables, *self.builtins})) or "none"
            raise PipelineError(f"{key}: unknown variable ${{{name}}} (known: {known})",
                                self.path)

        stray = _REF_RE.sub("", text)
        if "${" in stray:
            raise PipelineError(f"{key}: unclosed ${{ in {text!r}", self.path)
        return _REF_RE.sub(repl, text)


@dataclass
class _Draft:
    name: str
    argv: list[str]
    out: Path | None
    deps: list[str]
    dep_paths: list[Path]
    outputs: list[Path]
    params: dict[str, Any]
    description: str


_STAGE_NAME = re.compile(r"(?!\.\.?$)[A-Za-z0-9._-]+")


def _parse_stage(name: Any, body: Any, sets: dict[str, Scalar], resolver: _Resolver,
                 root: Path, path: Path, commands: Collection[str] | None) -> _Draft:
    where = f"stages.{name}"
    if not isinstance(name, str) or not _STAGE_NAME.fullmatch(name):
        # `no:` is YAML's false, `7:` a number; a slash or `..` would reach file names
        raise PipelineError(f"{where}: a stage name must be text of letters, digits, '.', '_' "
                            f"or '-' (found {name!r}; quote it in YAML)", path)

    local: dict[str, str] = {}
    out: Path | None = None
    if body.get("out") is not None:
        out_raw = resolver.sub(_text(_scalar(body["out"], f"{where}.out", path)), f"{where}.out")
        if not out_raw.strip():
            raise PipelineError(f"{where}.out: must be a folder path", path)
        local["out"] = out_raw
        out = _abs(root, out_raw)

    # the command: a string (split like a shell would) or a list of words
    cmd = body["command"]
    if isinstance(cmd, str):
        try:
            words = shlex.split(cmd)
        except ValueError as exc:
            raise PipelineError(f"{where}.command: {exc}", path) from exc
    else:
        words = [_text(_scalar(w, f"{where}.command", path)) for w in cmd]
    if not words:
        raise PipelineError(f"{where}.command: empty command", path)
    argv = [resolver.sub(w, f"{where}.command", local=local) for w in words]
    if argv[0] == "pedcli":
        argv = argv[1:]
    if not argv or argv[0].startswith("-"):
        raise PipelineError(f"{where}.command: must start with a pedcli command name", path)
    if argv[0] in _FORBIDDEN_COMMANDS:
        raise PipelineError(f"{where}.command: a stage cannot run 'pedcli {argv[0]}'", path)
    if commands is not None and argv[0] not in commands:
        raise PipelineError(f"{where}.command: unknown pedcli command '{argv[0]}' (known: "
                            f"{', '.join(sorted(commands))})", path)

    # parameters, appended as options
    raw_params = body.get("params") or {}
    params: dict[str, Any] = {}
    for key, value in {**raw_params, **sets}.items():
        pkey = f"{where}.params.{key}"
        if isinstance(value, list):
            params[key] = [resolver.sub(_text(_scalar(v, pkey, path)), pkey, local=local)
                           for v in value]
        elif isinstance(value, bool):
            params[key] = value
        else:
            params[key] = resolver.sub(_text(_scalar(value, pkey, path)), pkey, local=local)
    for key, value in params.items():
        opt = "--" + key.replace("_", "-")
        if isinstance(value, bool):
            if value:
                argv.append(opt)
        elif isinstance(value, list):
            for v in value:
                argv += [opt, v]
        else:
            argv += [opt, value]

    deps = _path_list(body.get("deps"), f"{where}.deps", resolver, local, path)
    outputs_raw = _outputs(body, argv, out, where, resolver, local, path)
    if not outputs_raw:
        raise PipelineError(f"{where}.outputs: declare at least one file the stage writes",
                            path)
    base = out if out is not None else root
    outputs = [_abs(base, o) for o in outputs_raw]
    if out is not None:
        for o, raw in zip(outputs, outputs_raw, strict=True):
            if not _is_within(o, out) or o == out:
                raise PipelineError(f"{where}.outputs: {raw!r} is not a file inside the stage's "
                                    f"out folder {local['out']!r}", path)
    if len(set(outputs)) != len(outputs):
        raise PipelineError(f"{where}.outputs: an output is listed twice", path)
    desc = body.get("description") or ""
    return _Draft(name=name, argv=argv, out=out, deps=deps,
                  dep_paths=[_abs(root, d) for d in deps], outputs=outputs, params=params,
                  description=desc)


def _outputs(body: dict[str, Any], argv: list[str], out: Path | None, where: str,
             resolver: _Resolver, local: Mapping[str, str], path: Path) -> list[str]:
    """The stage's declared ``outputs``, else the files its command is known to write into
    its ``out`` folder (:mod:`pedcli.pipeline.outputs`)."""
    if "outputs" in body:
        return _path_list(body["outputs"], f"{where}.outputs", resolver, local, path)
    known = command_outputs(argv)
    if known is None or out is None:
        raise PipelineError(f"{where}: missing required key 'outputs' (pedcli knows the "
                            "outputs of a stage with 'out' that runs "
                            f"{', '.join(COMMAND_OUTPUTS)})", path)
    return list(known)


def _path_list(value: Any, key: str, resolver: _Resolver, local: Mapping[str, str],
               path: Path) -> list[str]:
    if value is None:
        return []
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list):
        raise PipelineError(f"{key}: expected a list of paths", path)
    out = []
    for item in value:
        text = resolver.sub(_text(_scalar(item, key, path)), key, local=local)
        if not text.strip():
            raise PipelineError(f"{key}: empty path", path)
        out.append(text)
    return out


def _is_within(p: Path, folder: Path) -> bool:
    return p == folder or folder in p.parents


def _link(drafts: list[_Draft], root: Path, work: Path, path: Path) -> dict[str, Stage]:
    """Resolve dependencies to files and stages, check for clashes and cycles, order stages."""
    producer: dict[Path, str] = {}
    outs: dict[Path, _Draft] = {}
    for d in drafts:
        for o in d.outputs:
            if o in producer:
                raise PipelineError(f"stages.{d.name}.outputs: {o} is also an output of stage "
                                    f"'{producer[o]}'", path)
            producer[o] = d.name
        if d.out is not None:
            for other in outs.values():
                if other.out is not None and (_is_within(d.out, other.out)
                                              or _is_within(other.out, d.out)):
                    raise PipelineError(f"stages.{d.name}.out: its folder overlaps the out "
                                        f"folder of stage '{other.name}'", path)
            outs[d.out] = d
    state = work / STATE_FILE_NAME
    files: dict[str, list[Path]] = {}
    upstream: dict[str, list[str]] = {}
    for d in drafts:
        fdeps: list[Path] = []
        ups: list[str] = []
        for raw, dep in zip(d.deps, d.dep_paths, strict=True):
            key = f"stages.{d.name}.deps"
            if dep == state:
                raise PipelineError(f"{key}: {raw!r} is the pipeline's state file", path)
            if dep in producer:
                fdeps.append(dep)
                ups.append(producer[dep])
                continue
            if dep in outs:
                fdeps += outs[dep].outputs
                ups.append(outs[dep].name)
                continue
            inside = [s for f, s in outs.items() if _is_within(dep, f)]
            if inside:
                raise PipelineError(f"{key}: {raw!r} is inside the out folder of stage "
                                    f"'{inside[0].name}' but is not one of its declared "
                                    "outputs", path)
            contains = [s.name for f, s in outs.items() if _is_within(f, dep)]
            contains += [n for o, n in producer.items() if _is_within(o, dep)]
            if contains:
                raise PipelineError(f"{key}: {raw!r} contains outputs of stage "
                                    f"'{contains[0]}'; depend on that stage's out folder or "
                                    "files instead", path)
            if dep.is_file():
                fdeps.append(dep)
            elif dep.is_dir():
                found = _files_in(dep)
                if not found:
                    raise PipelineError(f"{key}: the folder {raw!r} holds no files", path)
                fdeps += found
            elif (what := special_file(dep)) is not None:
                raise PipelineError(f"{key}: {raw!r} is {what}, not a file or folder; a "
                                    "stage reads files (a pipe can block for ever, a device "
                                    "may never end)", path)
            elif os.path.islink(dep):
                raise PipelineError(f"{key}: {raw!r} is a broken symbolic link (its target "
                                    "does not exist) and no stage writes it", path)
            else:
                raise PipelineError(f"{key}: {raw!r} does not exist and no stage writes it",
                                    path)
        for read in _command_paths(d, root):  # what the command reads is a dependency too
            for f, s in outs.items():
                if s.name != d.name and _is_within(read, f):
                    fdeps += s.outputs
                    ups.append(s.name)
            if producer.get(read, d.name) != d.name:
                fdeps.append(read)
                ups.append(producer[read])
        files[d.name] = list(dict.fromkeys(fdeps))
        upstream[d.name] = list(dict.fromkeys(ups))
    order = _topological(drafts, upstream, path)
    for d in drafts:
        _check_inside_work(d, root, work, path)
    by_name = {d.name: d for d in drafts}
    stages: dict[str, Stage] = {}
    for name in order:
        d = by_name[name]
        stages[name] = Stage(name=name, argv=tuple(d.argv), out=d.out, deps=tuple(d.deps),
                             file_deps=tuple(files[name]), outputs=tuple(d.outputs),
                             params=d.params, upstream=tuple(upstream[name]),
                             description=d.description)
    return stages


def _command_paths(d: _Draft, root: Path) -> list[Path]:
    """The words of a stage's command that may be paths it reads (arguments and option
    values, absolute; not the command name, option names or the value of ``--out``). A
    command word in another stage's ``out`` makes that stage upstream even when ``deps``
    leaves it out: otherwise the stage would run before it, or stay "up to date" on its
    previous outputs when they change."""
    found: list[Path] = []
    words = list(d.argv[1:])
    skip = False
    for word in words:
        if skip:
            skip = False
            continue
        if word == "--out":
            skip = True
            continue
        if word.startswith("-"):
            if "=" in word and not word.startswith("--out="):
                found.append(_abs(root, word.split("=", 1)[1]))
            continue
        if word.strip():
            found.append(_abs(root, word))
    return found


def _check_inside_work(d: _Draft, root: Path, work: Path, path: Path) -> None:
    """A stage writes only strictly inside ``work`` (resolved: no ``..``, no symlink out).

    Checked: its ``out`` and every ``--out`` of its command (which must be its ``out`` when
    it has one); pedcli commands write only into their ``--out``.
    """
    where = f"stages.{d.name}"
    if d.out is not None and (not outdir.is_within(d.out, work)
                              or outdir.resolved(d.out) == outdir.resolved(work)):
        raise PipelineError(f"{where}.out: {str(d.out)!r} must be a folder inside 'work' "
                            f"({str(work)!r}; symlinks followed)", path)
    problem = outdir.folder_problem(d.out) if d.out is not None else None
    if problem:
        raise PipelineError(f"{where}.out: {str(d.out)!r} {problem}", path)
    for i, word in enumerate(d.argv):
        value = d.argv[i + 1] if word == "--out" and i + 1 < len(d.argv) else (
            word[len("--out="):] if word.startswith("--out=") else None)
        if value is None:
            continue
        target = _abs(root, value)
        if d.out is not None and outdir.resolved(target) != outdir.resolved(d.out):
            raise PipelineError(f"{where}.command: --out {value!r} is not the stage's out "
                                "folder (write --out ${out})", path)
        problem = outdir.folder_problem(target)
        if problem:
            raise PipelineError(f"{where}.command: --out {value!r} {problem}", path)
        if not outdir.is_within(target, work):
            raise PipelineError(f"{where}.command: --out {value!r} is not inside 'work' "
                                f"({str(work)!r}; symlinks followed)", path)


def _files_in(folder: Path) -> list[Path]:
    """Every non-hidden file below ``folder``, sorted (hidden folders skipped too), folders
    reached through a symbolic link included, as ``ingest`` finds them
    (:func:`pedcli.io.files.walk`)."""
    return walk(folder)[1]


def _topological(drafts: list[_Draft], upstream: dict[str, list[str]], path: Path) -> list[str]:
    """Stage names with every stage after its upstream; among the stages ready to run, the
    earliest in the file first.

    Raises PipelineError naming the cycle (``a -> b -> a``: a reads b's outputs, b reads a's,
    from the first stage of the cycle in the file) when stages depend on each other.
    """
    index = {d.name: i for i, d in enumerate(drafts)}
    sorter = graphlib.TopologicalSorter({d.name: upstream[d.name] for d in drafts})
    try:
        sorter.prepare()
    except graphlib.CycleError as exc:
        ring = list(reversed(exc.args[1][1:]))  # graphlib lists each stage before its reader
        first = min(range(len(ring)), key=lambda i: index[ring[i]])
        ring = ring[first:] + ring[:first]
        raise PipelineError(f"stages: dependency cycle {' -> '.join([*ring, ring[0]])}",
                            path) from exc
    order: list[str] = []
    ready: list[str] = []
    while sorter.is_active():
        ready = sorted([*ready, *sorter.get_ready()], key=index.__getitem__)
        name = ready.pop(0)
        order.append(name)
        sorter.done(name)
    return order
