"""Input files pedcli can read: regular files (symlinks followed), nothing else.

A named pipe (FIFO) blocks the reader until someone writes to it, a device such as
``/dev/zero`` or ``/dev/urandom`` never ends (a text reader fills the memory), a socket
cannot be opened: none is a recording. :func:`check_regular` refuses them with one line
before a reader opens them; a missing path or a folder is left to the caller's own message.

A file replaced or rewritten while a stage reads it (a copy still running, another program
saving over it) would give outputs of one version recorded with the SHA-256 of the other:
:func:`fingerprint` before the reads and :func:`check_unchanged` after the hashes refuse it.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterable
from pathlib import Path

from pedcli.errors import InputError

_KINDS = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def special_file(path: str | Path) -> str | None:
    """What ``path`` is when it is neither a regular file nor a folder (``"a named pipe
    (FIFO)"``...), else None (also when it does not exist or cannot be looked at)."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def check_regular(path: str | Path, shown: str | Path | None = None) -> None:
    """Raise :class:`InputError` naming ``shown`` (default ``path``) when ``path`` is a
    pipe, a device or a socket."""
    what = special_file(path)
    if what is not None:
        target = os.path.realpath(path)
        via = f" ({target})" if target != os.path.abspath(path) else ""
        raise InputError(f"is {what}{via}, not a regular file; pedcli reads files (a pipe "
                         "can block for ever, a device may never end)", shown or path)


def read_text(path: str | Path, shown: str | Path | None = None) -> str:
    """A UTF-8 text file's text, its leading byte-order mark dropped. Refused
    (:class:`InputError` naming ``shown``): a pipe or device, and a byte-order mark inside
    the text (two files joined: the mark would become part of a name or a value)."""
    check_regular(path, shown)
    text = Path(path).read_text(encoding="utf-8")
    body = text[1:] if text.startswith("\ufeff") else text
    at = body.find("\ufeff")
    if at >= 0:
        line = body.count("\n", 0, at) + 1
        raise InputError(f"line {line}: a byte-order mark (U+FEFF) inside the text (two files "
                         "joined?)", shown or path)
    return body


Fingerprint = dict[str, tuple[int, int, int, int]]


def fingerprint(paths: Iterable[str | Path]) -> Fingerprint:
    """What identifies each file's version (device, inode, size, mtime in ns), taken before
    a stage reads it: :func:`check_unchanged` then tells a file replaced (renamed over) or
    rewritten while the stage read it. Paths that cannot be looked at are left out."""
    out: Fingerprint = {}
    for p in paths:
        with contextlib.suppress(OSError, ValueError):
            st = os.stat(p)
            out[str(p)] = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
    return out


def check_unchanged(before: Fingerprint) -> None:
    """Raise :class:`InputError` naming the first file whose version changed since
    :func:`fingerprint` (another program writing it while this stage read it: the outputs
    would mix two versions, or name the SHA-256 of one and hold the data of the other)."""
    now = fingerprint(before)
    for p, key in before.items():
        if now.get(p) != key:
            raise InputError("changed while this run read it (another program writing or "
                             "replacing it?); its outputs would mix two versions of it: run "
                             "again once it is complete", p)


def walk(folder: str | Path) -> tuple[list[Path], list[Path]]:
    """The non-hidden folders and files below ``folder``, each list sorted (a name starting
    with "." and everything below it are left out; a symbolic link to a folder counts as a
    folder, any other entry as a file, as :func:`os.walk` splits them).

    Folders reached through a symbolic link are searched as well, each real folder once (so
    a link to an ancestor does not loop): a session linked into a logs folder is read by
    ingest and is a dependency of a pipeline stage like any other (both use this walk).
    """
    dirs: list[Path] = []
    files: list[Path] = []
    seen: set[str] = set()
    for dirpath, dirnames, filenames in os.walk(folder, followlinks=True):
        real = os.path.realpath(dirpath)
        if real in seen:
            dirnames[:] = []
            continue
        seen.add(real)
        dirnames[:] = sorted(n for n in dirnames if not n.startswith("."))
        dirs += [Path(dirpath) / n for n in dirnames]
        files += [Path(dirpath) / f for f in filenames if not f.startswith(".")]
    return sorted(dirs), sorted(files)
