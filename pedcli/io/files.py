"""Input files pedcli can read: regular files (symlinks followed), nothing else.

A named pipe (FIFO) blocks the reader until someone writes to it, a device such as
``/dev/zero`` or ``/dev/urandom`` never ends (a text reader fills the memory), a socket
cannot be opened: none is a recording. :func:`check_regular` refuses them with one line
before a reader opens them; a missing path or a folder is left to the caller's own message.
"""

from __future__ import annotations

import os
import stat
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
