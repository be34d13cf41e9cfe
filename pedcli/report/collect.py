"""Find the result files of pedcli stages in the folders given to ``pedcli report``."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pedcli.compare.result import ComparisonResult
from pedcli.errors import InputError
from pedcli.provenance import file_sha256
from pedcli.results import ResultFile

R = TypeVar("R", bound=ResultFile | ComparisonResult)

# every file the report knows how to show, by stage
KNOWN_FILES = (
    "ingest_report.json", "features_report.json",
    "classifier_metrics.json", "feature_ranking.json", "reliability_diagram.png",
    "trajectory_metrics.json", "trajectory_metrics_by_state.json",
    "error_vs_horizon.png", "error_by_state.png",
    "comparison.json", "walking_speed.csv", "gap_cdf.png", "acceptance_curve.png",
    "walking_speed.png",
    "dut_breakdown.json", "params.json",
)


@dataclass
class ResultDir:
    """One stage output folder and the known result files found in it."""

    path: Path
    label: str
    files: dict[str, Path] = field(default_factory=dict)
    _json: dict[str, Any] = field(default_factory=dict, repr=False)
    _results: dict[str, ResultFile | ComparisonResult] = field(default_factory=dict,
                                                               repr=False)

    def has(self, name: str) -> bool:
        return name in self.files

    def result(self, cls: type[R]) -> R:
        """The typed result file ``cls.FILE`` (checked against its schema on first read)."""
        if cls.FILE not in self._results:
            self._results[cls.FILE] = cls.load(self.files[cls.FILE])
        found = self._results[cls.FILE]
        assert isinstance(found, cls)
        return found

    def json(self, name: str) -> Any:
        """The parsed JSON file ``name`` (InputError naming it if it is not JSON)."""
        if name not in self._json:
            p = self.files[name]
            try:
                self._json[name] = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
                raise InputError(f"not a readable JSON result file: {exc}", p) from exc
        return self._json[name]


@dataclass
class InputFile:
    """A file the report read, with its SHA-256 and size (bytes)."""

    path: str
    sha256: str
    size_bytes: int


SIMULATED_NOTE = "simulated: a check of the pipeline, not evidence"


def collect(results: list[Path], exclude: Path | None = None,
            simulated: Sequence[Path] = ()) -> list[ResultDir]:
    """Every folder under ``results`` holding known result files: in the order the folders
    are given, and sorted by path inside each given folder.

    A RESULTS argument may be a stage's output folder, a folder of such folders (the
    pipeline's work folder) or a single result file. ``exclude`` (the report's own output
    folder) and hidden folders are skipped. Folders inside a ``simulated`` path carry
    :data:`SIMULATED_NOTE` in their label, so every table and figure of theirs says so.
    """
    found: dict[Path, ResultDir] = {}
    excl = exclude.resolve() if exclude is not None else None
    for r in results:
        p = Path(r)
        if not p.exists():
            raise InputError("no such results file or folder", p)
        if p.is_file():
            if p.name not in KNOWN_FILES:
                raise InputError(f"not a pedcli result file (known: {', '.join(KNOWN_FILES)})",
                                 p)
            _add(found, p.parent, p)
            continue
        for dirpath, dirnames, filenames in os.walk(p):
            d = Path(dirpath)
            dirnames[:] = sorted(n for n in dirnames if not n.startswith(".")
                                 and (excl is None or (d / n).resolve() != excl))
            for name in sorted(filenames):
                if name in KNOWN_FILES:
                    _add(found, d, d / name)
    sims = [(q.parent if q.is_file() else q) for q in (Path(p).resolve() for p in simulated)]
    used: set[Path] = set()
    for rd in found.values():
        here = rd.path.resolve()
        marks = {p for p in sims if here == p or p in here.parents}
        if marks:
            rd.label = f"{rd.label} ({SIMULATED_NOTE})"
            used |= marks
    for given, p in zip(simulated, sims, strict=True):
        # a typo here would present simulated results as real ones
        if not Path(given).exists():
            raise InputError("--simulated: no such results file or folder", given)
        if p not in used:
            raise InputError("--simulated: none of the result folders read lies in it; give "
                             "it among the RESULTS as well", given)
    return list(found.values())


def _add(found: dict[Path, ResultDir], folder: Path, file: Path) -> None:
    key = folder.resolve()
    if key not in found:
        found[key] = ResultDir(path=folder, label=folder.name or str(folder))
    found[key].files[file.name] = file


def input_files(dirs: list[ResultDir]) -> list[InputFile]:
    """The files the report read, hashed."""
    out = []
    for rd in dirs:
        for name in sorted(rd.files):
            p = rd.files[name]
            out.append(InputFile(path=str(p), sha256=file_sha256(p), size_bytes=p.stat().st_size))
    return out
