"""Shared CLI helpers: consoles, progress bars, rendering tables. Only the CLI prints."""

from __future__ import annotations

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

console = Console()  # results (stdout)
err_console = Console(stderr=True)  # progress, warnings, errors


def show_progress(quiet: bool) -> bool:
    """Progress bars only on a terminal and without ``--quiet``."""
    return not quiet and err_console.is_terminal


@contextmanager
def progress_bar(quiet: bool) -> Any:
    """A rich progress bar on stderr, or a no-op when not wanted."""
    prog = Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TimeElapsedColumn(), TimeRemainingColumn(), console=err_console,
        disable=not show_progress(quiet), transient=False,
    )
    with prog:
        yield prog


def warn(message: str, quiet: bool = False) -> None:
    """One warning line on stderr."""
    if not quiet:
        err_console.print(f"[yellow]warning:[/yellow] {message}", highlight=False, soft_wrap=True)


def render_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]],
                 caption: str | None = None) -> None:
    """Print a rich table of ``rows`` (floats shown with 3 decimals) to stdout."""
    table = Table(title=title, caption=caption, caption_justify="left")
    for col in columns:
        table.add_column(str(col), justify="right" if col not in ("model", "stage") else "left")
    for row in rows:
        table.add_row(*[_fmt(v) for v in row])
    console.print(table)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:  # NaN
            return "–"
        return f"{v:.3f}"
    return str(v)
