"""Typed result files: one small dataclass per JSON result a stage writes and the report reads.

Each class names its file (``FILE``) and declares its JSON Schema (``SCHEMA``, draft 2020-12;
``schemas/<file>.schema.json`` is generated from it by :func:`write_schema_files`).
``save(folder)`` writes the file deterministically (:func:`pedcli.io.jsonio.write_json`);
``load(path)`` checks it against the schema and returns the dataclass, so a reader uses
attributes, never guesses keys. The schemas require what readers use and allow more keys
(kept in ``extra``, written back by ``save``), so a stage can add a result without breaking
older readers.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from pedcli.errors import InputError, SchemaError
from pedcli.io import jsonio
from pedcli.io.files import read_text
from pedcli.io.jsonio import dumps, loads_strict, write_json

R = TypeVar("R", bound="ResultFile")

_NUMBER = {"type": ["number", "null"]}  # NaN and infinities are written as null
_PROTOCOL = {"type": "object"}
# What a value means bounds it: a distance or a spread is never negative, a horizon or a
# time step lies after its origin, a share (F1, AUC, Brier) lies in [0, 1]. Null (NaN) passes.
_METRES = {"type": ["number", "null"], "minimum": 0}
_SHARE = {"type": ["number", "null"], "minimum": 0, "maximum": 1}
_SPREAD = {"type": ["number", "null"], "minimum": 0}
_AFTER_ORIGIN_S = {"type": "number", "exclusiveMinimum": 0}
_COUNT = {"type": "integer", "minimum": 0}


def _schema(name: str, title: str, properties: dict[str, Any], required: list[str]
            ) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": f"https://pedcli.invalid/schemas/{name}.schema.json", "title": title,
            "type": "object", "required": required, "properties": properties}


@dataclass
class ResultFile:
    """Base of the result dataclasses: ``extra`` holds keys the schema does not name."""

    FILE: ClassVar[str] = ""
    SCHEMA: ClassVar[dict[str, Any]] = {}

    extra: dict[str, Any] = field(default_factory=dict, kw_only=True)

    def to_json(self) -> dict[str, Any]:
        """The file's content: the declared fields (an optional one, default None, only when
        set), then the extra keys."""
        data = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "extra"
                and not (f.default is None and getattr(self, f.name) is None)}
        return {**self.extra, **data}

    def save(self, folder: str | Path) -> Path:
        """Check against ``SCHEMA`` (as :meth:`load` does) and write ``FILE`` into ``folder``
        (sorted keys, NaN as null); return its path."""
        path = Path(folder) / self.FILE
        data = self.to_json()
        check(type(self), json.loads(dumps(data)), path)
        write_json(path, data)
        return path

    @classmethod
    def load(cls: type[R], path: str | Path) -> R:
        """Read and check a result file (InputError if it is not JSON, SchemaError naming
        the file and the key if it does not follow the schema)."""
        p = Path(path)
        try:
            data = loads_strict(read_text(p))  # not a pipe; a leading BOM dropped
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise InputError(f"not a readable JSON result file: {exc}", p) from exc
        check(cls, data, p)
        names = {f.name for f in fields(cls)} - {"extra"}
        return cls(**{k: v for k, v in data.items() if k in names},
                   extra={k: v for k, v in data.items() if k not in names})


def check(cls: type[ResultFile], data: Any, path: Path) -> None:
    """SchemaError (naming ``path`` and the first bad key) unless ``data`` follows
    ``cls.SCHEMA``."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(cls.SCHEMA)
    error = jsonschema.exceptions.best_match(validator.iter_errors(data))
    if error is not None:
        where = ".".join(str(p) for p in error.absolute_path) or "the top level"
        raise SchemaError(f"{where}: {error.message} (see schemas/{schema_file_name(cls)})",
                          path)


_FILE_HASH = {"type": "object", "required": ["file", "sha256"],
              "properties": {"file": {"type": "string"}, "sha256": {"type": "string"}}}
# what evaluate scored: the predictions file and the gap model predict used (null: none,
# e.g. constant velocity only, or a predictions folder without predict's params.json)
_EVALUATED = {"type": "object", "required": ["predictions", "gap_model"],
              "properties": {"predictions": _FILE_HASH,
                             "gap_model": {"anyOf": [_FILE_HASH, {"type": "null"}]}}}
_TRAJECTORY_ROW = {"type": "object", "required": ["model", "horizon_s", "n"], "properties": {
    "model": {"type": "string"}, "horizon_s": _AFTER_ORIGIN_S, "n": _COUNT,
    **{k: _METRES for k in ("ade_m", "fde_m", "rmse_m", "min_ade_m", "min_fde_m")}}}
# evaluate's protocol: sample step, observed history (null: not recorded) and horizons in s,
# origins scored
_TRAJECTORY_PROTOCOL = {"type": "object", "properties": {
    "dt_s": _AFTER_ORIGIN_S, "history_s": {"type": ["number", "null"], "minimum": 0},
    "horizons_s": {"type": "array", "items": _AFTER_ORIGIN_S}, "n_origins": _COUNT}}


@dataclass
class TrajectoryMetrics(ResultFile):
    """``trajectory_metrics.json`` (evaluate): one row per model and horizon (errors in m,
    ``n`` origins) and the scoring protocol."""

    FILE: ClassVar[str] = "trajectory_metrics.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "trajectory_metrics", "pedcli trajectory metrics by horizon",
        {"protocol": _TRAJECTORY_PROTOCOL, "rows": {"type": "array", "items": _TRAJECTORY_ROW},
         "inputs": _EVALUATED},
        ["protocol", "rows"])

    protocol: dict[str, Any]
    rows: list[dict[str, Any]]
    inputs: dict[str, Any] | None = None  # {"predictions", "gap_model"}: file and sha256


@dataclass
class TrajectoryMetricsByState(TrajectoryMetrics):
    """``trajectory_metrics_by_state.json`` (evaluate): the rows of
    :class:`TrajectoryMetrics` per discrete state at the origin (``origin_state``)."""

    FILE: ClassVar[str] = "trajectory_metrics_by_state.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "trajectory_metrics_by_state", "pedcli trajectory metrics by origin state",
        {"protocol": _TRAJECTORY_PROTOCOL, "rows": {"type": "array", "items": {
            **_TRAJECTORY_ROW, "required": ["origin_state", "model", "horizon_s", "n"],
            "properties": {**_TRAJECTORY_ROW["properties"],  # type: ignore[dict-item]
                           "origin_state": {"type": "string"}}}},
         "inputs": _EVALUATED},
        ["protocol", "rows"])


_MODEL_METRICS = {"type": "object", "required": ["accuracy", "precision", "recall", "f1",
                                                 "n_test"],
                  "properties": {
                      **{k: _SHARE for k in ("accuracy", "precision", "recall", "f1", "brier",
                                             "roc_auc")},
                      **{f"{k}_sd": _SPREAD for k in ("accuracy", "precision", "recall", "f1",
                                                      "brier", "roc_auc")},
                      "n_test": _SPREAD}}  # a mean count over the evaluations


@dataclass
class ClassifierMetrics(ResultFile):
    """``classifier_metrics.json`` (train, Table III): per model the test metrics (mean over
    the evaluations, ``<metric>_sd`` beside when there were several), and the protocol
    (``description`` says it in words)."""

    FILE: ClassVar[str] = "classifier_metrics.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "classifier_metrics", "pedcli gap-acceptance classifier metrics (Table III)",
        {"protocol": {"type": "object", "required": ["description"],
                      "properties": {"description": {"type": "string"}}},
         "models": {"type": "object", "additionalProperties": _MODEL_METRICS}},
        ["protocol", "models"])

    protocol: dict[str, Any]
    models: dict[str, dict[str, Any]]


_RANKING_ROW = {"type": "object", "required": ["rank", "feature", "f1"], "properties": {
    "rank": {"type": "integer", "minimum": 1}, "feature": {"type": "string"}, "f1": _SHARE,
    **{k: _SHARE for k in ("accuracy", "precision", "recall", "paper_f1_without")},
    **{k: _NUMBER for k in ("f1_drop", "perm_f1_drop")},  # a feature may help by its absence
    **{k: _SPREAD for k in ("f1_drop_sd", "perm_f1_drop_sd")}}}


@dataclass
class FeatureRanking(ResultFile):
    """``feature_ranking.json`` (train, Table IV): one row per feature (``rank`` 1 = most
    important; the SVM's metrics without the feature), the protocol and the method."""

    FILE: ClassVar[str] = "feature_ranking.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "feature_ranking", "pedcli SVM feature ranking (Table IV)",
        {"protocol": _PROTOCOL, "method": {"type": "string"},
         "features": {"type": "array", "items": _RANKING_ROW}},
        ["protocol", "features"])

    protocol: dict[str, Any]
    features: list[dict[str, Any]]


_OBJECT = {"type": "object"}
_VS_CV_ROWS = {"type": "array", "items": {"type": "object", "required": ["horizon_s", "n"],
                                          "properties": {"horizon_s": _AFTER_ORIGIN_S,
                                                         "n": _COUNT}}}
_GOAL = {"type": "object", "required": ["metric", "at_s", "no_worse_at", "better_beyond", "met"],
         "properties": {"better_beyond": {"type": "object",
                                          "additionalProperties": {"type": "boolean"}}}}


@dataclass
class DutBreakdown(ResultFile):
    """``dut_breakdown.json`` (convert dut-breakdown): the hybrid against constant velocity on
    real clips. Always the ``protocol``, the errors ``by_transition`` of the predicted
    sequence, how often the ``gap_model`` fired and the ``observed`` behaviour; with
    evaluate's outputs the ``evaluation_protocol``, the errors ``by_horizon`` and
    ``by_state`` (metres; ``*_diff_*`` hybrid minus CV) and the ``goal`` check; with tuning
    clips the same on the ``held_out`` clips alone and on the ``tuning`` clips. An absent
    block is ``None`` here and left out of the file."""

    FILE: ClassVar[str] = "dut_breakdown.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "dut_breakdown", "pedcli hybrid vs constant velocity on real clips",
        {"protocol": _OBJECT, "by_transition": {"type": "array", "items": _OBJECT},
         "gap_model": {"type": "object", "properties": {  # file, sha256: as predict read it
             "file": {"type": ["string", "null"]}, "sha256": {"type": ["string", "null"]}}},
         "observed": _OBJECT, "evaluation_protocol": _OBJECT,
         "by_horizon": _VS_CV_ROWS, "by_state": _VS_CV_ROWS, "goal": _GOAL,
         "held_out": {"type": "object", "required": ["sessions", "tuning_sessions",
                                                     "by_horizon", "goal"],
                      "properties": {"by_horizon": _VS_CV_ROWS, "goal": _GOAL}},
         "tuning": {"type": "object", "required": ["sessions", "by_horizon"]}},
        ["protocol", "by_transition", "gap_model", "observed"])

    protocol: dict[str, Any]
    by_transition: list[dict[str, Any]]
    gap_model: dict[str, Any]
    observed: dict[str, Any]
    evaluation_protocol: dict[str, Any] | None = None
    by_horizon: list[dict[str, Any]] | None = None
    by_state: list[dict[str, Any]] | None = None
    goal: dict[str, Any] | None = None
    held_out: dict[str, Any] | None = None
    tuning: dict[str, Any] | None = None


_SESSION_COUNTS = {"type": "object", "required": [
    "session_id", "participant_id", "condition", "pedestrians", "pedestrian_samples",
    "crossings", "gaps_evaluated", "gaps_accepted", "gaze_missing"],
    "properties": {"session_id": {"type": "string"}, "participant_id": {"type": "string"},
                   "condition": {"type": "string"}, "gaze_missing": {"type": "boolean"},
                   "action_samples": {"type": "object", "additionalProperties": _COUNT}},
    "additionalProperties": {"anyOf": [_COUNT, {"type": ["string", "boolean", "object"]}]}}


@dataclass
class FeaturesReport(ResultFile):
    """``features_report.json`` (features): what was counted per session (``sessions``, one
    object each: ids, condition, counts of samples, pedestrians, crossings and evaluated /
    accepted gaps, ``gaze_missing``), the ``totals`` of every count, the
    ``sessions_without_gaze``, the ``protocol`` in words and, for simulated sessions, the
    ``truth_check`` (agreement with the simulator's truth; null for recorded data)."""

    FILE: ClassVar[str] = "features_report.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "features_report", "pedcli features report (counts per session)",
        {"protocol": {"type": "object", "additionalProperties": {"type": "string"}},
         "sessions": {"type": "array", "items": _SESSION_COUNTS},
         "totals": {"type": "object", "additionalProperties": _COUNT},
         "sessions_without_gaze": {"type": "array", "items": {"type": "string"}},
         "truth_check": {"type": ["object", "null"]}},
        ["protocol", "sessions", "totals", "sessions_without_gaze", "truth_check"])

    protocol: dict[str, str]
    sessions: list[dict[str, Any]]
    totals: dict[str, int]
    sessions_without_gaze: list[str]
    truth_check: dict[str, Any] | None  # written as null when absent (no default)

    def origin(self) -> str:
        """"simulated" when the sessions carried simulator truth, else "recorded"."""
        truth = self.truth_check or {}
        gaps, labels = truth.get("gaps") or {}, truth.get("labels") or {}
        return "simulated" if (gaps.get("truth") or labels.get("samples")) else "recorded"


_STRINGS = {"type": "array", "items": {"type": "string"}}
_STREAM_COUNTS = {"type": "object", "required": ["read", "kept", "repaired", "rejected"],
                  "properties": {"read": _COUNT, "kept": _COUNT, "rejected": _COUNT,
                                 "repaired": {"type": "object", "additionalProperties": _COUNT}}}
_INGEST_SESSION = {"type": "object", "required": [
    "session_id", "participant_id", "condition", "source_path", "source_format", "reader",
    "streams", "repaired_records", "rejected_records", "ignored", "warnings"],
    "properties": {"session_id": {"type": "string"}, "participant_id": {"type": "string"},
                   "condition": {"type": "string"}, "source_path": {"type": "string"},
                   "source_format": {"enum": ["mcap", "csv"]}, "reader": {"type": "object"},
                   "streams": {"type": "object", "additionalProperties": _STREAM_COUNTS},
                   "repaired_records": _COUNT, "rejected_records": _COUNT,
                   "ignored": {"type": "object"}, "warnings": _STRINGS}}


@dataclass
class IngestReport(ResultFile):
    """``ingest_report.json`` (ingest): the ``sessions`` read (one object each: ids, source,
    how it was read, per-stream counts of records read, kept, repaired and rejected, what was
    ignored, its warnings), the ``totals`` per stream, all ``warnings``, the ``parameters``
    of the run, the coordinate ``frame`` in words and the library ``versions``. No times nor
    worker counts: equal inputs give equal bytes."""

    FILE: ClassVar[str] = "ingest_report.json"
    SCHEMA: ClassVar[dict[str, Any]] = _schema(
        "ingest_report", "pedcli ingest report (sessions read, counts, warnings)",
        {"stage": {"const": "ingest"}, "pedcli_version": {"type": "string"},
         "versions": {"type": "object", "additionalProperties": {"type": "string"}},
         "parameters": {"type": "object", "required": ["inputs", "strict"]},
         "frame": {"type": "string"}, "session_count": _COUNT,
         "sessions": {"type": "array", "items": _INGEST_SESSION},
         "totals": {"type": "object", "additionalProperties": {
             "type": "object", "additionalProperties": _COUNT}},
         "repaired_records": _COUNT, "rejected_records": _COUNT, "warnings": _STRINGS},
        ["stage", "pedcli_version", "versions", "parameters", "frame", "session_count",
         "sessions", "totals", "repaired_records", "rejected_records", "warnings"])

    stage: str
    pedcli_version: str
    versions: dict[str, str]
    parameters: dict[str, Any]
    frame: str
    session_count: int
    sessions: list[dict[str, Any]]
    totals: dict[str, dict[str, int]]
    repaired_records: int
    rejected_records: int
    warnings: list[str]


RESULT_TYPES: tuple[type[ResultFile], ...] = (
    TrajectoryMetrics, TrajectoryMetricsByState, ClassifierMetrics, FeatureRanking, DutBreakdown,
    FeaturesReport, IngestReport)


def schema_file_name(cls: type[ResultFile]) -> str:
    """``trajectory_metrics.json`` -> ``trajectory_metrics.schema.json``."""
    return cls.FILE.replace(".json", ".schema.json")


def schema_text(cls: type[ResultFile]) -> str:
    """The canonical text of ``cls``'s JSON Schema (the file under schemas/)."""
    return dumps(cls.SCHEMA)


def write_schema_files(folder: str | Path) -> list[Path]:
    """(Re)generate ``schemas/<result>.schema.json`` from this module."""
    return jsonio.write_schema_files(folder, {schema_file_name(c): c.SCHEMA
                                              for c in RESULT_TYPES})


if __name__ == "__main__":  # pragma: no cover
    for path in write_schema_files(sys.argv[1] if len(sys.argv) > 1 else "schemas"):
        print(path)
