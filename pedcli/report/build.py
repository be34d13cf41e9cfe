"""``build_report``: result folders -> report.md (+ figures/) and a self-contained report.html."""

from __future__ import annotations

import re
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pedcli import __version__
from pedcli.errors import InputError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.jsonio import write_json
from pedcli.io.outdir import check_out
from pedcli.report.blocks import Figure, Table, Text
from pedcli.report.collect import collect, input_files, unique_names
from pedcli.report.document import build_document
from pedcli.report.render import to_html, to_markdown

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_problem(data: bytes) -> str | None:
    """What is wrong with ``data`` as a PNG image, or None: the signature, then every chunk
    (length, type, data, CRC-32) up to ``IEND``, which must end the file. A figure cut short
    or with a damaged byte would be embedded as a broken image without a word."""
    if not data.startswith(PNG_SIGNATURE):
        return "not a PNG image"
    at = len(PNG_SIGNATURE)
    while True:
        if at + 8 > len(data):
            return "not a complete PNG image (it ends inside a chunk: cut short?)"
        length = int.from_bytes(data[at:at + 4], "big")
        kind = data[at + 4:at + 8]
        end = at + 12 + length
        if end > len(data):
            return "not a complete PNG image (it ends inside a chunk: cut short?)"
        if zlib.crc32(data[at + 4:end - 4]) != int.from_bytes(data[end - 4:end], "big"):
            name = kind.decode("ascii", "replace")
            return f"a damaged PNG image (its {name!r} chunk at byte {at} fails its CRC)"
        if kind == b"IEND":
            if end != len(data):
                return f"a PNG image with {len(data) - end} byte(s) after its end"
            return None
        at = end


@dataclass
class ReportSummary:
    """What the report holds: counts of tables and figures, and the pieces not produced (one
    plain sentence each: "Table IV: not produced (no feature_ranking.json among ...)")."""

    out: Path
    n_inputs: int
    n_tables: int
    n_figures: int
    missing: list[str] = field(default_factory=list)


def build_report(results: list[Path], out: Path, simulated: Sequence[Path] = (),
                 real: Sequence[Path] = ()) -> ReportSummary:
    """Read every known result file under ``results`` and write the report to ``out``;
    result folders inside a ``simulated`` path are labelled as simulated, those inside a
    ``real`` path as real (recorded) data.

    Writes ``report.md`` with its figures in ``figures/``, ``report.html`` (one file, figures
    embedded) and ``params.json``; all atomically. Output bytes depend only on the inputs.
    """
    out = check_out(out, "report", roots=results)
    dirs = collect([Path(r) for r in results], exclude=out, simulated=simulated, real=real)
    if not dirs:
        raise InputError("no pedcli result files here (expected the output folders of "
                         "train, evaluate, compare, ...)", ", ".join(map(str, results)))
    inputs = input_files(dirs)
    doc = build_document(dirs, inputs, __version__)
    figures = [b for s in doc.sections for b in s.blocks if isinstance(b, Figure)]
    images: dict[str, bytes] = {}
    for f in figures:
        data = f.path.read_bytes()
        problem = png_problem(data)
        if problem:
            raise InputError(problem, f.path)
        images[str(f.path)] = data
    names = figure_names([f.path for f in figures])
    with atomic_outputs(out, "report") as stage:
        (stage / "figures").mkdir()
        for src, rel in names.items():
            (stage / rel).write_bytes(images[src])
        (stage / "report.md").write_text(to_markdown(doc, names), encoding="utf-8")
        (stage / "report.html").write_text(to_html(doc, images), encoding="utf-8")
        write_json(stage / "params.json", {
            "command": "report", "pedcli": __version__,
            "results": [str(r) for r in results],
            **({"simulated": [str(p) for p in simulated]} if simulated else {}),
            **({"real": [str(p) for p in real]} if real else {}),
            "inputs": {f.path: f.sha256 for f in inputs},
        })
    missing = [b.text.replace("*", "") for s in doc.sections for b in s.blocks
               if isinstance(b, Text) and "not produced" in b.text]
    n_tables = sum(isinstance(b, Table) for s in doc.sections for b in s.blocks)
    return ReportSummary(out=out, n_inputs=len(inputs), n_tables=n_tables,
                         n_figures=len(figures), missing=missing)


def figure_names(paths: list[Path]) -> dict[str, str]:
    """``figures/<name>`` for each figure: its folder and file name, and as much more of its
    path as tells it from the others (``dut/evaluation`` and ``sim/evaluation`` both hold an
    ``error_vs_horizon.png``)."""
    unique = unique_names(list(dict.fromkeys(paths)))
    names: dict[str, str] = {}
    for p in unique:
        parts = unique[p].split("/")
        if len(parts) == 1 and p.parent.name:  # the folder is named when the file is alone
            parts = [p.parent.name, *parts]
        base = re.sub(r"[^A-Za-z0-9_.-]+", "_", "-".join(parts))
        name, k = base, 2
        while f"figures/{name}" in names.values():
            name, k = f"{k}-{base}", k + 1
        names[str(p)] = f"figures/{name}"
    return names
