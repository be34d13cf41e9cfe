"""``--json``: a stage command's summary as one JSON object on stdout (instead of its tables).

The object always has ``command`` and ``out`` (the output folder); the rest is the command's
own summary (counts, metrics, protocol, warnings), as :func:`pedcli.io.jsonio.dumps` writes
it: sorted keys, NaN as null. Progress and warnings stay on stderr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from pedcli.io.jsonio import dumps

JSON_HELP = "Print a JSON summary on stdout instead of the tables."


def emit_json(command: str, out: Path | str | None, summary: dict[str, Any]) -> None:
    """Print ``summary`` with ``command`` and ``out`` (paths as strings)."""
    typer.echo(dumps({**_plain(summary), "command": command,
                      "out": None if out is None else str(out)}), nl=False)


def _plain(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj
