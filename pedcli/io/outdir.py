"""Output-folder checks shared by every stage and by pipelines, done before any work.

Paths are compared resolved (``os.path.realpath``: symlinks followed, ``..`` removed), so a
symlink or a ``..`` cannot carry an output out of the folder it must stay in.
"""

from __future__ import annotations

import os
from pathlib import Path


def resolved(path: str | Path) -> Path:
    """``path`` absolute, symlinks of its existing part followed and ``..`` removed."""
    return Path(os.path.realpath(os.path.expanduser(str(path))))


def is_within(path: str | Path, folder: str | Path) -> bool:
    """True when ``path`` is ``folder`` or lies below it, compared resolved."""
    p, f = resolved(path), resolved(folder)
    return p == f or f in p.parents


def folder_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be (made) an output folder: it is a file, or lies under a file.

    Returns None when ``path`` is a folder or can be created as one.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        return "is a file, not a folder"
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                return f"lies under {parent}, which is a file, not a folder"
            break
    return None
