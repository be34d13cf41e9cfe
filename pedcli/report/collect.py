"""Find the result files of pedcli stages in the folders given to ``pedcli report``."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pedcli.compare.result import ComparisonResult
from pedcli.errors import InputError
from pedcli.io.files import check_regular
from pedcli.io.jsonio import loads_strict
from pedcli.provenance import file_sha256
from pedcli.results import FeaturesReport, IngestReport, ResultFile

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

REPORT_FILES = {"report.md", "report.html"}  # a report's own folder, skipped when searched
SIMULATED_NOTE = "simulated: a check of the pipeline, not evidence"
REAL_NOTE = "real: recorded data"


@dataclass
class ResultDir:
    """One stage output folder and the known result files found in it.

    ``name`` is the folder's name, or as much of its path as tells it from the other folders
    read (``dut/evaluation``, ``sim/evaluation``); ``origin`` is "simulated", "recorded" or
    "" (nothing says).
    """

    path: Path
    name: str
    files: dict[str, Path] = field(default_factory=dict)
    origin: str = ""
    _json: dict[str, Any] = field(default_factory=dict, repr=False)
    _results: dict[str, ResultFile | ComparisonResult] = field(default_factory=dict,
                                                               repr=False)

    @property
    def label(self) -> str:
        """The name every table and figure of this folder carries, with its data's origin."""
        note = {"simulated": SIMULATED_NOTE, "recorded": REAL_NOTE}.get(self.origin)
        return f"{self.name} ({note})" if note else self.name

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
            check_regular(p)
            try:
                self._json[name] = loads_strict(p.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
                raise InputError(f"not a readable JSON result file: {exc}", p) from exc
        return self._json[name]


@dataclass
class InputFile:
    """A file the report read, with its SHA-256 and size (bytes)."""

    path: str
    sha256: str
    size_bytes: int


def _unreadable(exc: OSError) -> None:
    """A folder of the results that cannot be listed: its results would be left out without
    a word (os.walk skips it), so it is refused, naming it."""
    raise InputError(f"cannot read this folder of the results ({exc.strerror or exc}); its "
                     "results would be left out of the report", exc.filename or "?") from exc


def collect(results: list[Path], exclude: Path | None = None,
            simulated: Sequence[Path] = (), real: Sequence[Path] = ()) -> list[ResultDir]:
    """Every folder under ``results`` holding known result files: in the order the folders
    are given, and sorted by path inside each given folder.

    A RESULTS argument may be a stage's output folder, a folder of such folders (the
    pipeline's work folder) or a single result file. ``exclude`` (the report's own output
    folder), the folders of earlier reports and hidden folders are skipped.

    Folders inside a ``simulated`` path are simulated; so is a folder whose own files say so
    (simulator truth in its ingest or features report, a comparison of simulated data).
    Folders inside a ``real`` path, or whose files say their data were recorded, are real.
    Its :attr:`ResultDir.label` says which, and so every table and figure of it does.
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
        for dirpath, dirnames, filenames in os.walk(p, onerror=_unreadable):
            d = Path(dirpath)
            dirnames[:] = sorted(n for n in dirnames if not n.startswith(".")
                                 and (excl is None or (d / n).resolve() != excl))
            if set(filenames) >= REPORT_FILES:  # an earlier report: not a stage's results
                dirnames[:] = []
                continue
            for name in dirnames:  # e.g. trajectory_metrics.json/: its section would vanish
                if name in KNOWN_FILES:
                    raise InputError("a folder where a result file belongs", d / name)
            for name in sorted(filenames):
                if name in KNOWN_FILES:
                    _add(found, d, d / name)
    names = unique_names([rd.path for rd in found.values()])
    for rd in found.values():
        rd.name = names[rd.path]
        rd.origin = _origin(rd)
    as_real = _mark(list(found.values()), real, "recorded")
    both = as_real & _mark(list(found.values()), simulated, "simulated")
    if both:
        raise InputError("given with both --real and --simulated", sorted(both)[0])
    return list(found.values())


def unique_names(paths: Sequence[Path]) -> dict[Path, str]:
    """Each path's last part, or as many of its last parts as tell it from the others:
    ``a/x/f``, ``b/x/f``, ``c/y/g`` -> ``a/x/f``, ``b/x/f``, ``g``."""
    parts = {p: p.resolve().parts for p in paths}
    depth = dict.fromkeys(paths, 1)
    while True:
        names = {p: "/".join(parts[p][-depth[p]:]) for p in paths}
        seen: dict[str, list[Path]] = {}
        for p, n in names.items():
            seen.setdefault(n, []).append(p)
        clash = [p for group in seen.values() if len(group) > 1 for p in group
                 if depth[p] < len(parts[p])]
        if not clash:
            return names
        for p in clash:
            depth[p] += 1


def _origin(rd: ResultDir) -> str:
    """What the folder's own files say of its data: "simulated", "recorded" or ""."""
    if rd.has(FeaturesReport.FILE):
        return rd.result(FeaturesReport).origin()
    if rd.has(IngestReport.FILE):
        totals = rd.result(IngestReport).totals
        truth = sum(totals.get(s, {}).get("kept", 0) for s in ("truth_gaps", "truth_actions"))
        return "simulated" if truth else "recorded"
    if rd.has(ComparisonResult.FILE):
        origin = rd.result(ComparisonResult).data_origin
        return origin if origin in ("simulated", "recorded") else ""
    return ""


def _mark(dirs: list[ResultDir], given: Sequence[Path], origin: str) -> set[Path]:
    """Folders inside a path of ``given`` (``--simulated`` or ``--real``) get ``origin``;
    returns those folders.

    A simulated mark stands whatever the files say; a real one is refused on a folder whose
    files say its data are simulated. A path that does not exist or holds none of the
    folders read is refused: a typo there would present simulated results as real ones.
    """
    option = "--simulated" if origin == "simulated" else "--real"
    marks = [(q.parent if q.is_file() else q) for q in (Path(p).resolve() for p in given)]
    used: set[Path] = set()
    marked: set[Path] = set()
    for rd in dirs:
        here = rd.path.resolve()
        inside = {p for p in marks if here == p or p in here.parents}
        if not inside:
            continue
        if origin == "recorded" and rd.origin == "simulated":
            raise InputError(f"{option}: its results say they are simulated (simulator truth "
                             "or a simulated comparison)", rd.path)
        rd.origin = origin
        used |= inside
        marked.add(rd.path)
    for path, p in zip(given, marks, strict=True):
        if not Path(path).exists():
            raise InputError(f"{option}: no such results file or folder", path)
        if p not in used:
            raise InputError(f"{option}: none of the result folders read lies in it; give "
                             "it among the RESULTS as well", path)
    return marked


def _add(found: dict[Path, ResultDir], folder: Path, file: Path) -> None:
    check_regular(file)  # a pipe or device named like a result: hashed, read, embedded
    key = folder.resolve()
    if key not in found:
        found[key] = ResultDir(path=folder, name=folder.name or str(folder))
    found[key].files[file.name] = file


def input_files(dirs: list[ResultDir]) -> list[InputFile]:
    """The files the report read, hashed."""
    out = []
    for rd in dirs:
        for name in sorted(rd.files):
            p = rd.files[name]
            out.append(InputFile(path=str(p), sha256=file_sha256(p), size_bytes=p.stat().st_size))
    return out
