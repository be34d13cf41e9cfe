"""Shared CLI helpers: consoles, progress bars, rendering tables. Only the CLI prints."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from pedcli.cli.progress import PlainProgress
from pedcli.options import check_option

# No console markup: printed text holds paths, ids and messages from the data, and "[x]" in
# them must be shown as it is, not read as a style (or refused as a bad tag).
console = Console(markup=False)  # results (stdout)
_NUMBER = re.compile(r"^[+\-]?(\d|\.\d)[\d.,eE+\-±% ]*$|^–$")
err_console = Console(stderr=True, markup=False)  # progress, warnings, errors


def bounded(name: str) -> Any:
    """A typer callback that checks the numeric option ``name`` against
    :data:`pedcli.options.BOUNDS` while the command line is parsed (before any work)."""
    def callback(value: Any) -> Any:
        return check_option(name, value)
    return callback


def show_progress(quiet: bool) -> bool:
    """Progress bars only on a terminal and without ``--quiet``."""
    return not quiet and err_console.is_terminal


@contextmanager
def progress_bar(quiet: bool) -> Any:
    """A rich progress bar on a terminal's stderr; plain progress lines on any other stderr
    (a batch job's log, :mod:`pedcli.cli.progress`); nothing with ``--quiet``."""
    if not quiet and not err_console.is_terminal:
        with PlainProgress() as plain:
            yield plain
        return
    prog = Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TimeElapsedColumn(), TimeRemainingColumn(), console=err_console,
        disable=not show_progress(quiet), transient=False,
    )
    with prog:
        yield prog


_DEFERRED: list[list[str]] = []  # while a command runs: its warnings, printed when it ends


def warn(message: str, quiet: bool = False) -> None:
    """One warning line on stderr; while a command runs (:func:`deferred_warnings`) the line
    is kept and printed when the command ends."""
    if not quiet:
        line = " ".join(message.splitlines())
        if _DEFERRED:
            _DEFERRED[-1].append(line)
            return
        err_console.print(Text.assemble(("warning:", "yellow"), " ", line), highlight=False,
                          soft_wrap=True)


@contextmanager
def deferred_warnings() -> Any:
    """Keep the ``warning:`` lines of a command until it ends, so that a refusal after a
    warning (a file repaired, then refused) is one line: the command's error takes the
    warnings (:func:`take_warnings`); those left are printed as ``warning:`` lines when the
    block ends, whatever ends it."""
    _DEFERRED.append([])
    try:
        yield
    finally:
        for line in _DEFERRED.pop():
            warn(line)


def take_warnings() -> list[str]:
    """The warnings kept so far by :func:`deferred_warnings` (they will not be printed)."""
    if not _DEFERRED:
        return []
    taken, _DEFERRED[-1][:] = list(_DEFERRED[-1]), []
    return taken


def render_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]],
                 caption: str | None = None) -> None:
    """Print a rich table of ``rows`` (floats shown with 3 decimals) to stdout.

    Nothing is cut at the console's width (80 columns off a terminal): values keep a line of
    their own while every column's widest value fits (headers wrap, see
    :func:`column_widths`); past that cells fold instead of ending in "…". Text columns are
    left-aligned, numbers right-aligned. The caption goes under the table, as wide as the
    table, or as the console where the table is narrow.
    """
    cells = [[_fmt(v) for v in row] for row in rows]
    names = [str(c) for c in columns]
    numeric = [bool(col) and all(_NUMBER.match(c) for c in col)
               for col in ([r[j] for r in cells if j < len(r)] for j in range(len(names)))]
    widths = column_widths(names, cells, console.width)
    table = Table(title=title, caption_justify="left")
    for j, name in enumerate(names):
        table.add_column(name, justify="right" if numeric[j] else "left", overflow="fold",
                         width=widths[j] if widths else None)
    for row in cells:
        table.add_row(*row)
    narrow = console.measure(table).maximum < console.width * 3 // 4
    if caption and narrow and len(caption) > console.measure(table).maximum:
        # a narrow table would squeeze its caption into a column of a few words a line
        console.print(table)
        console.print(Text(caption, style="table.caption"))
        return
    table.caption = caption
    console.print(table)


def column_widths(names: Sequence[str], cells: Sequence[Sequence[str]],
                  total: int) -> list[int] | None:
    """Column widths (characters) that fit a table of ``cells`` in ``total`` characters with
    no value broken: each column gets its widest value, then the longest word of its header,
    then the rest of its header, as room allows. ``None``: the natural widths fit, or the
    values alone do not (rich then folds cells)."""
    n = len(names)
    room = total - (3 * n + 1)  # a space each side of a cell and a border between
    widest = [max((len(r[j]) for r in cells if j < len(r)), default=0) for j in range(n)]
    natural = [max(w, len(h)) for w, h in zip(widest, names, strict=True)]
    if sum(natural) <= room or sum(widest) > room:
        return None
    widths = [max(w, 1) for w in widest]
    for want in ([max(w, *map(len, h.split() or [""])) for w, h in zip(widths, names,
                                                                      strict=True)], natural):
        for j in sorted(range(n), key=lambda k: want[k] - widths[k]):  # most columns whole
            extra = min(want[j] - widths[j], room - sum(widths))
            widths[j] += max(extra, 0)
    return widths


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:  # NaN
            return "–"
        return f"{v:.3f}"
    return str(v)
