"""Atomic outputs: write to a temporary name, rename when complete.

A failed or interrupted stage leaves the previous outputs intact and nothing half-written.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path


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
def atomic_outputs(out_dir: str | Path) -> Iterator[Path]:
    """Stage a whole output folder: yield a fresh temporary folder beside ``out_dir``.

    When the block succeeds, every file in the temporary folder is moved into ``out_dir``
    (each by an atomic rename; files of ``out_dir`` the stage did not write are kept).
    When it fails or is interrupted, the temporary folder is removed and ``out_dir`` keeps
    its previous contents. A process killed outright (SIGKILL, power loss) cannot clean up:
    its staging folder (``.OUT.<pid>.<random>.partial``) is removed by the next stage that
    writes the same ``out_dir``, once no process with that pid is alive.
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_staging(out)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.{os.getpid()}.", suffix=".partial",
                                    dir=out.parent))
    try:
        yield staging
        out.mkdir(parents=True, exist_ok=True)
        for src in sorted(staging.rglob("*")):
            if src.is_dir():
                continue
            dest = out / src.relative_to(staging)
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dest)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. PermissionError: the pid exists (another user's process)
        return True
    return True


def remove_stale_staging(out_dir: Path) -> list[Path]:
    """Remove staging folders of ``out_dir`` left by processes that no longer exist."""
    removed = []
    prefix = f".{out_dir.name}."
    for p in out_dir.parent.glob(f"{glob.escape(prefix)}*.partial"):
        pid_part = p.name[len(prefix):].split(".", 1)[0]
        if not p.is_dir() or not pid_part.isdigit():
            continue
        if int(pid_part) != os.getpid() and not _pid_alive(int(pid_part)):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed
