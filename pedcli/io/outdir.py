"""Output-folder checks shared by every stage and by pipelines, done before any work.

Paths are compared resolved (``os.path.realpath``: symlinks followed, ``..`` removed), so a
symlink or a ``..`` cannot carry an output out of the folder it must stay in, nor onto an
input. Every stage's output folder holds a manifest (:data:`MANIFEST`, written by
:func:`pedcli.io.atomic.atomic_outputs`) naming the stage and the files its last run wrote:
the next run of the same stage replaces exactly those; another stage is refused.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from pedcli.errors import ParameterError

MANIFEST = ".pedcli-outputs.json"


def resolved(path: str | Path) -> Path:
    """``path`` absolute, symlinks of its existing part followed and ``..`` removed."""
    return Path(os.path.realpath(os.path.expanduser(str(path))))


def is_within(path: str | Path, folder: str | Path) -> bool:
    """True when ``path`` is ``folder`` or lies below it, compared resolved."""
    p, f = resolved(path), resolved(folder)
    return p == f or f in p.parents


def folder_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be (made) an output folder: it is a file, lies under a file, or is
    (or lies under) a dangling symbolic link (pedcli would create the folder it points at).

    Returns None when ``path`` is a folder or can be created as one.
    """
    try:
        return _folder_problem(Path(path))
    except OSError as exc:  # e.g. a name longer than the file system takes (ENAMETOOLONG)
        return f"cannot be a folder name here ({exc.strerror or exc})"


def _folder_problem(p: Path) -> str | None:
    if p.exists() and not p.is_dir():
        return "is a file, not a folder"
    for link in (p, *p.parents):  # writing through it would make a folder somewhere else
        if link.is_symlink() and not link.exists():
            where = "is" if link == p else f"lies under {link}, which is"
            return (f"{where} a symbolic link to {os.readlink(link)}, which does not exist; "
                    "create that folder or name another one")
        if link.exists():
            break
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                return f"lies under {parent}, which is a file, not a folder"
            break
    return None


def check_out(out: str | Path, stage: str, inputs: Sequence[str | Path] = (),
              roots: Sequence[str | Path] = ()) -> Path:
    """Refuse, before any work, an output folder that would lose data or mix runs.

    ``stage`` is the command writing ``out`` (e.g. ``"train"``); ``inputs`` the files and
    folders it reads; ``roots`` folders of results it searches (``report``), which may hold
    ``out`` but must not be it or lie inside it. Refused (:class:`ParameterError` naming
    ``out``): a file or a path under a file; an input, inside an input folder or holding an
    input; inside another stage's output folder; holding another stage's outputs; not
    writable. Returns ``out`` as a Path.
    """
    out_p = Path(out)
    problem = folder_problem(out_p)
    if problem:
        raise ParameterError(f"--out {problem}", out_p)
    _check_inputs(out_p, inputs, roots)
    for parent in resolved(out_p).parents:
        owner = read_manifest(parent)
        if owner is not None:
            raise ParameterError(f"--out lies inside {parent}, the output folder of "
                                 f"`pedcli {owner['stage']}`; choose a folder outside it", out_p)
    busy = busy_staging(resolved(out_p))
    if busy:
        raise ParameterError(f"--out {busy}", out_p)
    previous = previous_outputs(out_p, stage)
    blocked = blocked_destination(out_p, sorted(previous))
    if blocked:
        raise ParameterError(f"--out {blocked}", out_p)
    _check_writable(out_p)
    return out_p


def staging_folders(out: Path) -> Iterator[tuple[Path, int]]:
    """The staging folders of ``out`` beside it (:func:`pedcli.io.atomic.atomic_outputs`),
    with the pid in their names: exactly ``.NAME.PID.XXXXXXXX.partial``, not those of a
    sibling ``NAME.1``."""
    pattern = re.compile(rf"\.{re.escape(out.name)}\.(\d+)\.[a-z0-9_]{{8}}\.partial")
    try:
        entries = list(out.parent.iterdir())
    except OSError:
        return
    for p in sorted(entries):
        m = pattern.fullmatch(p.name)
        if m is not None and p.is_dir() and not p.is_symlink():
            yield p, int(m.group(1))


def locked(folder: Path) -> bool:
    """Whether a live process holds the staging folder's ``flock`` (atomic_outputs holds it
    while its run lasts; the kernel drops it with the process, however it ends)."""
    return lock_state(folder) == "locked"


def lock_state(folder: Path) -> str:
    """``"locked"`` (a live process holds the folder's ``flock``), ``"free"`` (nobody does,
    and the file system has locks) or ``"unknown"`` (it cannot be told: no such folder, or
    a file system without ``flock``)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return "unknown"
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return "locked"
    except OSError:
        return "unknown"
    finally:
        os.close(fd)
    return "free"


STARTED = ".pedcli-started"  # in a staging folder: when its run made it (ns), then locked it


def started_ns(folder: Path) -> int | None:
    """When the run owning a staging folder made it (its :data:`STARTED` file), or None."""
    try:
        return int((folder / STARTED).read_text(encoding="ascii").strip())
    except (OSError, ValueError):
        return None


def busy_staging(out: Path, skip: Path | None = None) -> str | None:
    """Why ``out`` cannot be written now: another run is writing it (its staging folder is
    locked); two runs moving files in at once would leave a mix of both. None when free.

    ``skip``: this run's own staging folder (made and locked): only a run that made its
    folder first counts, by the time in its :data:`STARTED` file (then by name), so of two
    runs started at the same moment exactly one goes on; a locked folder without that file
    (an older pedcli) always counts."""
    mine = (started_ns(skip), skip.name) if skip is not None else None
    for p, pid in staging_folders(out):
        if p == skip or not locked(p):
            continue
        theirs = started_ns(p)
        if mine is not None and mine[0] is not None and theirs is not None \
                and (theirs, p.name) > (mine[0], mine[1]):
            continue  # it started after this run: it is the one that gives way
        return (f"is being written by another pedcli run (pid {pid}; its staging folder "
                f"{p.name}); wait for it to finish or name another folder")
    return None


def blocked_destination(out: Path, files: Sequence[str]) -> str | None:
    """Why files (relative POSIX paths) and the manifest cannot be moved into ``out``: a
    folder stands where one of them goes, a file where one of their folders goes (a move
    would fail half-way), or a symbolic link where one of their folders goes (the move, and
    the removal of the previous run's files, would write and delete wherever it points).
    None when nothing is in the way."""
    for rel in [*files, MANIFEST]:
        dest = out / rel
        if dest.is_dir() and not dest.is_symlink():
            return (f"holds a folder {rel!r} where this run writes a file; remove it or "
                    "name another --out")
        for parent in reversed(dest.parents):
            if parent == out or out not in parent.parents:
                continue
            where = parent.relative_to(out).as_posix()
            if parent.is_symlink():
                return (f"holds a symbolic link {where!r} (to {os.readlink(parent)}) where "
                        "this run writes a folder: its files would be written and removed "
                        "wherever it points; remove the link or name another --out")
            if parent.exists() and not parent.is_dir():
                return (f"holds a file {where!r} where this run writes a folder; remove it "
                        "or name another --out")
            if not parent.exists():
                break
    return None


def _check_inputs(out: Path, inputs: Sequence[str | Path], roots: Sequence[str | Path]) -> None:
    r = resolved(out)
    for i in inputs:
        ri = resolved(i)
        if r == ri:
            raise ParameterError(f"--out is the input {i}; choose another folder", out)
        if ri in r.parents and ri.is_dir():
            raise ParameterError(f"--out lies inside the input folder {i}; choose a folder "
                                 "outside it", out)
        if r in ri.parents:
            raise ParameterError(f"--out holds the input {i}, which this run would replace; "
                                 "choose another folder", out)
    for root in roots:
        rr = resolved(root)
        if r == rr or r in rr.parents:
            raise ParameterError(f"--out {'is' if r == rr else 'holds'} the results folder "
                                 f"{root}; choose a folder inside or beside it", out)


def _check_writable(out: Path) -> None:
    existing = next((p for p in (out, *out.parents) if p.exists()), None)
    if existing is None:
        return
    # the staging folder is made beside ``out``: its parent must be writable too
    folders = [existing] if existing != out else [out, resolved(out).parent]
    for folder in folders:
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ParameterError(f"--out: cannot write in {folder} (permission denied)", out)
        # permissions do not tell everything (root, a read-only or virtual file system such
        # as /proc): make a folder there and remove it
        try:
            os.rmdir(tempfile.mkdtemp(prefix=".pedcli-probe.", dir=folder))
        except OSError as exc:
            raise ParameterError(f"--out: cannot write in {folder} "
                                 f"({exc.strerror or exc})", out) from exc


def read_manifest(folder: str | Path) -> dict[str, object] | None:
    """The manifest of a pedcli output folder (``{"stage", "files"}``), or None."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("stage"), str) \
            or not isinstance(data.get("files"), list):
        return None
    return data


def previous_outputs(out: Path, stage: str) -> set[str]:
    """Files (relative, POSIX) the last run of ``stage`` wrote into ``out``, per its manifest.

    Raises :class:`ParameterError` when ``out`` holds the outputs of another stage.
    """
    manifest = read_manifest(out) if out.is_dir() else None
    if manifest is None:
        return set()
    if manifest["stage"] != stage:
        raise ParameterError(f"--out holds the outputs of `pedcli {manifest['stage']}`; "
                             f"`pedcli {stage}` would mix its outputs with them: choose "
                             "another folder", out)
    files = {str(f) for f in manifest["files"]}  # type: ignore[attr-defined]
    bad = next((f for f in sorted(files) if not _inside_name(f)), None)
    if bad is not None:  # the next run would remove it: a file outside the folder
        raise ParameterError(f"--out: its {MANIFEST} lists {bad!r}, which is not a file "
                             "inside the folder (pedcli writes relative names without '..'); "
                             "the manifest is damaged or not pedcli's: remove it", out)
    return files


def _inside_name(rel: str) -> bool:
    """``rel`` is a name a manifest may list: relative, POSIX, no ``.`` / ``..`` / empty
    part, no NUL (a file pedcli wrote inside the folder)."""
    if not rel or "\0" in rel or rel.startswith("/"):
        return False
    return all(part not in ("", ".", "..") for part in rel.split("/"))


def visible_files(folder: Path) -> list[str]:
    """Relative POSIX paths of the files below ``folder``, hidden files and folders skipped."""
    found = []
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames[:] = sorted(n for n in dirnames if not n.startswith("."))
        rel = Path(dirpath).relative_to(folder)
        found += [(rel / f).as_posix() for f in sorted(filenames) if not f.startswith(".")]
    return found
