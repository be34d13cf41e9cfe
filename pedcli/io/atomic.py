"""Atomic outputs: write to a temporary name, rename when complete.

A failed or interrupted stage leaves the previous outputs intact and nothing half-written.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

from pedcli.errors import ParameterError, PedcliWarning
from pedcli.io import outdir


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success it replaces ``target``.

    On any exception (including KeyboardInterrupt) the temporary file is removed and
    ``target`` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, _default_file_mode())  # mkstemp makes 0600; outputs get the usual umask mode
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _default_file_mode() -> int:
    """0666 less the process umask (what ``open(path, "w")`` would give)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_bytes_atomic(target: str | Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(target: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically."""
    write_bytes_atomic(target, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_outputs(out_dir: str | Path, stage: str | None = None) -> Iterator[Path]:
    """Stage a whole output folder: yield a fresh temporary folder beside ``out_dir``.

    When the block succeeds, every file in the temporary folder is moved into ``out_dir``
    (each by an atomic rename). With ``stage`` (the command, e.g. ``"train"``) the run's
    outputs replace the previous run's as a whole: files the manifest
    (:data:`pedcli.io.outdir.MANIFEST`) lists from the last run of ``stage`` and this run did
    not write are removed, and the manifest then lists this run's files; files pedcli did
    not write are kept, with a :class:`PedcliWarning` naming them; a folder holding another
    stage's outputs is refused before the block runs. Without ``stage`` (a sub-folder
    written inside a stage's own staging folder) files are only added.

    When the block fails or is interrupted, the temporary folder is removed and ``out_dir``
    keeps its previous contents. A process killed outright (SIGKILL, power loss) cannot
    clean up: its staging folder (``.OUT.<pid>.<random>.partial``) is removed by the next
    stage that writes the same ``out_dir``, once no process with that pid is alive.
    """
    out = outdir.resolved(out_dir)  # a symlinked folder is staged beside its target
    problem = outdir.folder_problem(out)
    if problem:
        raise ParameterError(f"--out {problem}", out_dir)
    previous = outdir.previous_outputs(out, stage) if stage is not None else set()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(out)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.{os.getpid()}.",
                                        suffix=".partial", dir=out.parent))
    except OSError as exc:
        raise ParameterError(f"--out: cannot create the output folder ({exc.strerror})",
                             out_dir) from exc
    lock = None
    try:  # from here on the staging folder goes, however the block ends (Ctrl-C included)
        with contextlib.suppress(OSError):  # without it the run still has its lock (as an
            (staging / outdir.STARTED).write_text(str(time.time_ns()), encoding="ascii")
        lock = _hold(staging)  # older pedcli's run)
        _refuse_concurrent_run(out, staging, out_dir)
        yield staging
        written = sorted(src.relative_to(staging).as_posix() for src in staging.rglob("*")
                         if not src.is_dir() and src.name != outdir.STARTED)
        out.mkdir(parents=True, exist_ok=True)
        _check_destinations(out, written, out_dir)
        _move_in(staging, out, written, stage, previous)
        if stage is not None:
            _remove_stale(out, previous - set(written))
            _write_manifest(staging, out, stage, written)
            _warn_kept(out, stage, written)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if lock is not None:
            os.close(lock)


def _hold(staging: Path) -> int | None:
    """An exclusive ``flock`` on the staging folder, held while the run lasts (released by
    the kernel when the process ends, however it ends): another run writing the same
    ``--out`` sees it. None where the file system has no locks."""
    try:
        fd = os.open(staging, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _refuse_concurrent_run(out: Path, staging: Path, out_dir: str | Path) -> None:
    """Refuse a run while another one writes the same ``--out`` (check_out asks first,
    before any work; this catches a run that started since)."""
    busy = outdir.busy_staging(out, skip=staging)
    if busy:
        raise ParameterError(f"--out {busy}", out_dir)


def _check_destinations(out: Path, written: list[str], out_dir: str | Path) -> None:
    """Refuse, before anything is moved, a run whose file would land on a folder (or under
    a file) in ``out``: the move would fail half-way. (check_out refuses it before any work
    when the previous run wrote the same files; this catches a new file.)"""
    blocked = outdir.blocked_destination(out, written)
    if blocked:
        raise ParameterError(f"--out {blocked}", out_dir)


def _move_in(staging: Path, out: Path, written: list[str], stage: str | None,
             previous: set[str]) -> None:
    """Move the staged files into ``out`` (the manifest first lists old and new files, so
    a crash leaves every pedcli file listed). When a move fails (a disk error, a file
    system that refuses), the files already moved are put back: ``out`` is as it was."""
    backup = staging / ".pedcli-previous"  # removed with the staging folder
    moved: list[tuple[Path, bool]] = []
    try:
        for rel in ([outdir.MANIFEST] if stage is not None else []) + written:
            dest = out / rel
            had = dest.exists() or dest.is_symlink()
            if had:
                keep = backup / rel
                keep.parent.mkdir(parents=True, exist_ok=True)
                os.replace(dest, keep)
            moved.append((Path(rel), had))
            if rel == outdir.MANIFEST and stage is not None:
                _write_manifest(staging, out, stage, sorted({*previous, *written}))
            else:
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(staging / rel, dest)
    except BaseException:
        for back, had in reversed(moved):
            with contextlib.suppress(OSError):
                if had:
                    os.replace(backup / back, out / back)
                else:
                    (out / back).unlink(missing_ok=True)
                    for parent in (out / back).parents:  # the folders this run made
                        if parent == out:
                            break
                        with contextlib.suppress(OSError):  # not empty: kept
                            parent.rmdir()
        raise
    finally:
        shutil.rmtree(backup, ignore_errors=True)


def _write_manifest(staging: Path, out: Path, stage: str, files: list[str]) -> None:
    text = json.dumps({"stage": stage, "files": files}, indent=1) + "\n"
    tmp = staging / outdir.MANIFEST
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out / outdir.MANIFEST)


def _remove_stale(out: Path, stale: set[str]) -> None:
    """Remove files an earlier run wrote and this one did not, then their emptied folders."""
    for rel in sorted(stale, reverse=True):
        path = out / rel
        if not _plain_path(out, path):  # through a symlinked folder: not in ``out``
            continue
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        for parent in path.parents:
            if parent == out:
                break
            with contextlib.suppress(OSError):  # not empty: another output is in it
                parent.rmdir()


def _plain_path(out: Path, path: Path) -> bool:
    """``path`` lies in ``out`` without passing through a symbolic link (check_out and
    :func:`_check_destinations` refuse such links first; this guards a link made since)."""
    parent = path.parent
    while parent != out:
        if parent.is_symlink() or out not in parent.parents:
            return False
        parent = parent.parent
    return True


def _warn_kept(out: Path, stage: str, written: list[str]) -> None:
    kept = sorted(set(outdir.visible_files(out)) - set(written))
    if kept:
        warnings.warn(PedcliWarning(
            f"{out}: kept {len(kept)} file(s) `pedcli {stage}` did not write (not pedcli "
            f"outputs, so never removed): {', '.join(kept[:5])}"
            f"{', ...' if len(kept) > 5 else ''}"), stacklevel=3)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: the pid exists (another user's process)
        return True
    return True


STALE_AFTER_S = 60.0  # an unlocked staging folder untouched this long is no live run's


def remove_stale_staging(out_dir: Path) -> list[Path]:
    """Remove staging folders of ``out_dir`` left by runs that no longer exist.

    A folder nobody holds locked is stale when its pid is gone, when the process now
    holding that pid started after the folder last changed (the pid was reused), or, on a
    file system with locks, when it has not changed for :data:`STALE_AFTER_S` (a live run
    locks its folder right after making it; the pid check alone never removed the folder of
    a dead run whose pid came back)."""
    removed = []
    for p, pid in list(outdir.staging_folders(out_dir)):
        if pid == os.getpid():
            continue
        state = outdir.lock_state(p)
        if state == "locked":
            continue
        try:
            changed = p.stat().st_mtime
        except OSError:
            continue
        stale = (not _pid_alive(pid) or _started_after(pid, changed)
                 or (state == "free" and time.time() - changed > STALE_AFTER_S))
        if stale:
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def _started_after(pid: int, when: float) -> bool:
    """The process ``pid`` started after ``when`` (epoch s), by Linux's /proc (False where
    that cannot be read): its pid was free when ``when`` was."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        ticks = int(fields[19])  # starttime, in clock ticks since boot (field 22)
        boot = next(int(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime "))
        start = boot + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration):
        return False
    return start > when + 1.0  # btime is whole seconds
