"""Per-stage status rows of a pipeline run or plan (what the rich table and the JSON show)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

# status values
RAN = "ran"
UP_TO_DATE = "up to date"
FAILED = "failed"
NOT_RUN = "not run"
WOULD_RUN = "would run"
INTERRUPTED = "interrupted"


@dataclass
class StageStatus:
    """One stage's row: what happened (or would happen), why, how long, what it wrote.

    ``time_s`` is the wall time of the stage's command (0 when it did not run);
    ``start_s``/``end_s`` when it started and ended, in s since the run started (None when
    it did not run).
    """

    stage: str
    status: str
    reason: str = ""
    time_s: float = 0.0
    outputs: list[str] = field(default_factory=list)
    command: str = ""
    error: str = ""
    start_s: float | None = None
    end_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def describe_outputs(outputs: tuple[Path, ...] | list[Path], root: Path) -> list[str]:
    """Outputs as paths relative to ``root`` where possible (as a user typed them)."""
    out = []
    for p in outputs:
        try:
            rel = os.path.relpath(p, root)
            out.append(str(p) if rel.startswith("..") else rel)
        except ValueError:  # another drive (Windows)
            out.append(str(p))
    return out


def summarize_outputs(outputs: list[str]) -> str:
    """A short cell: the common folder and the file count, or the single file."""
    if not outputs:
        return ""
    if len(outputs) == 1:
        return outputs[0]
    common = os.path.commonpath(outputs)
    return f"{common}/ ({len(outputs)} files)" if common else f"{len(outputs)} files"


def table_rows(rows: list[StageStatus], under: str = ""
               ) -> list[tuple[str, str, str, str, str]]:
    """Rows for :func:`pedcli.cli.common.render_table`: stage, status, time, outputs, reason;
    outputs inside the folder ``under`` (the pipeline's work folder, as
    :func:`describe_outputs` writes it) are shown relative to it."""
    def short(outputs: list[str]) -> list[str]:
        prefix = under.rstrip("/") + "/"
        return [o[len(prefix):] if under and o.startswith(prefix) else o for o in outputs]

    return [(r.stage, r.status, f"{r.time_s:.2f}" if r.status in (RAN, FAILED, INTERRUPTED)
             else "–", summarize_outputs(short(r.outputs)), r.error or r.reason) for r in rows]


TABLE_COLUMNS = ("stage", "status", "time_s", "outputs", "why")
