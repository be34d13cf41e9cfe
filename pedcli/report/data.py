"""The report's Data and Provenance sections: what ingest and features read and counted,
the files the report read, the stages' parameters and the library versions."""

from __future__ import annotations

from typing import Any

from pedcli.provenance import library_versions
from pedcli.report.blocks import Cell, Section, Table
from pedcli.report.cells import (
    compact,
    fmt,
    kv_table,
    not_produced,
)
from pedcli.report.collect import InputFile, ResultDir
from pedcli.results import (
    FeaturesReport,
    IngestReport,
)

# features_report.json's per-session counts shown in the report, in this order
_SESSION_COLUMNS = (("condition", "condition"), ("pedestrians", "pedestrians"),
                    ("pedestrian_samples", "samples"), ("crossings", "crossings"),
                    ("gaps_evaluated", "gaps evaluated"),
                    ("gaps_evaluated_at_zone_entry", "at zone entry"),
                    ("gaps_accepted", "accepted"), ("gaze_missing", "no gaze"))


def _features_table(d: ResultDir) -> Table:
    """The features report of ``d``: one row per session and a total row."""
    report = d.result(FeaturesReport)
    rows = [[s["session_id"], *(fmt(s.get(k)) for k, _ in _SESSION_COLUMNS)]
            for s in report.sessions]
    rows.append(["total", "", *(fmt(report.totals.get(k)) for k, _ in _SESSION_COLUMNS[1:-1]),
                 str(len(report.sessions_without_gaze))])
    origin = report.origin()
    note = (f"{len(report.sessions)} session(s), {origin} data; every count per session in "
            f"{d.files[FeaturesReport.FILE]}.")
    return Table(title=f"Features report — {d.label}",
                 columns=["session", *(label for _, label in _SESSION_COLUMNS)], rows=rows,
                 note=note, protocol="; ".join(f"{k}: {v}" for k, v in report.protocol.items()))


INGEST_STREAMS = ("pedestrians", "vehicles", "gaze")  # samples kept, one column each


def _ingest_table(d: ResultDir) -> Table:
    """The ingest report of ``d``: samples kept per stream, repaired and rejected records and
    warnings, one row per session and a total row."""
    report = d.result(IngestReport)

    def kept(streams: dict[str, Any], name: str) -> Cell:
        return fmt(streams.get(name, {}).get("kept"))

    rows = [[s["session_id"], s["source_format"], *(kept(s["streams"], n) for n in INGEST_STREAMS),
             fmt(s["repaired_records"]), fmt(s["rejected_records"]), str(len(s["warnings"]))]
            for s in report.sessions]
    rows.append(["total", "", *(kept(report.totals, n) for n in INGEST_STREAMS),
                 fmt(report.repaired_records), fmt(report.rejected_records),
                 str(len(report.warnings))])
    params = report.parameters
    warned = "; ".join(report.warnings[:3]) + (
        f" (and {len(report.warnings) - 3} more)" if len(report.warnings) > 3 else "")
    return Table(
        title=f"Ingest report — {d.label}",
        columns=["session", "format", *(f"{n} kept" for n in INGEST_STREAMS), "repaired",
                 "rejected", "warnings"], rows=rows,
        protocol=f"inputs: {compact(params['inputs'])}; strict: {fmt(params['strict'])}; "
                 f"frame: {report.frame}",
        note=f"{report.session_count} session(s), pedcli {report.pedcli_version}; samples "
             f"kept per stream; every count per stream in {d.files[IngestReport.FILE]}."
             + (f" Warnings: {warned}" if warned else ""))


def data_section(dirs: list[ResultDir]) -> Section:
    sec = Section("Data")
    found = [d for d in dirs if d.has(IngestReport.FILE)]
    if not found:
        sec.blocks.append(not_produced("Ingest report", IngestReport.FILE))
    sec.blocks.extend(_ingest_table(d) for d in found)
    found = [d for d in dirs if d.has(FeaturesReport.FILE)]
    if not found:
        sec.blocks.append(not_produced("Features report", FeaturesReport.FILE))
    sec.blocks.extend(_features_table(d) for d in found)
    return sec


def provenance_section(dirs: list[ResultDir], inputs: list[InputFile]) -> Section:
    sec = Section("Provenance: inputs, parameters, seeds, versions")
    sec.blocks.append(Table(
        title="Files this report read", columns=["file", "sha256", "bytes"],
        rows=[[f.path, f.sha256, str(f.size_bytes)] for f in inputs]))
    params = [d for d in dirs if d.has("params.json")]
    if not params:
        sec.blocks.append(not_produced("Stage parameters", "params.json"))
    for d in params:
        sec.blocks.append(kv_table(f"Parameters of {d.label} ({d.files['params.json']})",
                                    d.json("params.json")))
    sec.blocks.append(Table(title="Versions (of the run that wrote this report)",
                            columns=["package", "version"],
                            rows=[[k, v] for k, v in sorted(library_versions().items())]))
    return sec

