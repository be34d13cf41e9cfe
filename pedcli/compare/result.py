"""comparison.json as a typed result: :class:`ComparisonResult`, its JSON Schema, save / load.

The schema is defined here (draft 2020-12); ``schemas/comparison.schema.json`` is generated
from it (``python -m pedcli.compare.result schemas``) and a test checks that the file equals
:func:`schema_text` and that the dataclass fields are the schema's properties. ``save``
validates before writing and ``load`` after reading (:mod:`jsonschema`), so a report reads
exactly what compare wrote or stops with one line naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import jsonschema

from pedcli.errors import InputError
from pedcli.io.files import check_regular
from pedcli.io.jsonio import dumps, loads_strict, write_json, write_schema_files

SCHEMA_NAME = "comparison"
_DRAFT = "https://json-schema.org/draft/2020-12/schema"
_NUM = {"type": ["number", "null"]}
_CI = {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
_STR = {"type": "string"}
_OBJ = {"type": "object"}
_BY_REF = {"type": "object", "additionalProperties": _NUM}
_CI_BY_REF = {"type": "object", "additionalProperties": _CI}
_CURVE = {"type": "object", "required": ["gap_s", "p_accept"],
          "properties": {"gap_s": {"type": "array", "items": _NUM},
                         "p_accept": {"type": "array", "items": _NUM}}}
_CURVE_ENTRY = {"type": "object", "required": ["p50_gap_s", "curve"],
                "properties": {"p50_gap_s": _NUM, "curve": _CURVE}}
_HDV_METRICS = ("kl_divergence", "kl_divergence_reverse", "ks_statistic", "wasserstein_s")
_HDV = {
    "type": ["object", "null"],
    "required": [*_HDV_METRICS, *(f"{m}_ci95" for m in _HDV_METRICS), "n_gaps",
                 "kl_sensitivity", "gap_sample"],
    "properties": {
        **{m: _NUM for m in _HDV_METRICS}, **{f"{m}_ci95": _CI for m in _HDV_METRICS},
        "n_gaps": {"type": "array", "items": {"type": "integer"}, "minItems": 2,
                   "maxItems": 2},
        "kl_sensitivity": {"type": "array", "items": {
            "type": "object", "required": ["bin_width_s", "epsilon", "kl_divergence",
                                           "kl_divergence_reverse"]}},
        "gap_sample": {"type": "object", "required": ["study", "hdv_study"]},
    },
}
_FILE_HASH = {"type": "object", "required": ["file", "sha256"],
              "properties": {"file": _STR, "sha256": _STR}}
_SOURCE = {"type": ["object", "null"], "required": ["folder", "tables"],
           "properties": {"folder": _STR,
                          "tables": {"type": "object", "additionalProperties": _FILE_HASH}}}
_UNIT = {"enum": ["participant", "session", None]}
_PROPERTIES: dict[str, dict[str, Any]] = {
    "acceptance_curve": {"type": "object", "required": ["study"],
                         "additionalProperties": _CURVE_ENTRY},
    "acceptance_curve_protocol": _STR,
    "binning": {"type": "object", "required": ["edges_s", "bin_width_s", "max_gap_s",
                                               "n_bins", "smoothing"]},
    "bootstrap": {"type": "object", "required": ["replicates", "seed", "unit"]},
    "compared": {"type": ["object", "null"], "required": ["study", "hdv_study"],
                 "properties": {"study": _SOURCE, "hdv_study": _SOURCE}},
    "data_origin": {"enum": ["simulated", "recorded", "unknown"]},
    "gap_sample": {"type": "object", "required": ["n_crossings", "n_used",
                                                  "excluded_vehicle_stopped"]},
    "hdv_study": _HDV,
    "inputs": _OBJ,
    "kl_direction": _STR,
    "kl_divergence": _BY_REF, "kl_divergence_ci95": _CI_BY_REF,
    "ks": _BY_REF, "ks_ci95": _CI_BY_REF, "ks_note": _STR, "ks_pvalue": _BY_REF,
    "paper_kl": {"type": "object", "required": ["value_nats", "against", "beside",
                                                "what_differs", "note"],
                 "properties": {"beside": _BY_REF}},
    "parameters": _OBJ,
    "participant_unit": {"type": ["object", "null"], "required": ["study", "hdv_study"],
                         "properties": {"study": _UNIT, "hdv_study": _UNIT}},
    "protocol": _STR,
    "references": {"type": "array", "items": {"type": "object",
                                              "required": ["name", "kind", "file", "sha256"]}},
    "versions": {"type": "object", "additionalProperties": _STR},
    "walking_speed_by_condition": _OBJ,
    "walking_speed_ci95": {"type": "object", "required": ["sidewalk", "crossing"],
                           "properties": {"sidewalk": _CI, "crossing": _CI}},
    "walking_speed_counts": _OBJ,
    "walking_speed_definition": _STR,
    "walking_speed_mps": {"type": "object", "required": ["sidewalk", "crossing",
                                                         "sidewalk_sd", "crossing_sd",
                                                         "n_crossings", "n_participants"],
                          "properties": {"sidewalk": _NUM, "crossing": _NUM,
                                         "sidewalk_sd": _NUM, "crossing_sd": _NUM,
                                         "n_crossings": {"type": "integer"},
                                         "n_participants": {"type": "integer"}},
                          "additionalProperties": False},
    "walking_speed_reference_note": _OBJ,
    "walking_speed_references": _OBJ,
    "walking_speed_test": {"type": "object", "required": ["ttest_rel", "wilcoxon",
                                                          "data_origin", "label"]},
    "wasserstein_note": _STR,
    "wasserstein_s": _BY_REF, "wasserstein_s_ci95": _CI_BY_REF,
}
# keys a comparison.json written by an older pedcli lacks (loaded as None)
OPTIONAL = ("compared", "participant_unit")
SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "$id": f"https://pedcli.invalid/schemas/{SCHEMA_NAME}.schema.json",
    "title": "pedcli.ComparisonResult",
    "description": "comparison.json of pedcli compare (docs/references.md): accepted gaps "
                   "against gap_cdf references and another study (hdv_study), P(accept | gap) "
                   "against logit references (acceptance_curve), walking speeds. Times in s, "
                   "speeds in m/s, KL in nats; null where a value is undefined.",
    "type": "object",
    "properties": _PROPERTIES,
    "required": sorted(set(_PROPERTIES) - set(OPTIONAL)),
    "additionalProperties": False,
}


@dataclass
class ComparisonResult:
    """comparison.json, one field per top-level key (:data:`SCHEMA`; docs/references.md)."""

    FILE: ClassVar[str] = "comparison.json"

    acceptance_curve: dict[str, Any]
    acceptance_curve_protocol: str
    binning: dict[str, Any]
    bootstrap: dict[str, Any]
    data_origin: str
    gap_sample: dict[str, Any]
    hdv_study: dict[str, Any] | None
    inputs: dict[str, Any]
    kl_direction: str
    kl_divergence: dict[str, float | None]
    kl_divergence_ci95: dict[str, list[float] | None]
    ks: dict[str, float | None]
    ks_ci95: dict[str, list[float] | None]
    ks_note: str
    ks_pvalue: dict[str, float | None]
    paper_kl: dict[str, Any]
    parameters: dict[str, Any]
    protocol: str
    references: list[dict[str, Any]]
    versions: dict[str, str]
    walking_speed_by_condition: dict[str, Any]
    walking_speed_ci95: dict[str, list[float] | None]
    walking_speed_counts: dict[str, Any]
    walking_speed_definition: str
    walking_speed_mps: dict[str, Any]
    walking_speed_reference_note: dict[str, Any]
    walking_speed_references: dict[str, Any]
    walking_speed_test: dict[str, Any]
    wasserstein_note: str
    wasserstein_s: dict[str, float | None]
    wasserstein_s_ci95: dict[str, list[float] | None]
    # the folders and files compared ({"study", "hdv_study"}: {"folder", "tables": {name:
    # {"file", "sha256"}}}, absolute paths; hdv_study null without --hdv); None: older file
    compared: dict[str, Any] | None = None
    # what a participant_id stands for, per study: "participant" (a person, in one or more
    # sessions) or "session" (each session its own id: clips of anonymous pedestrians, e.g.
    # DUT); hdv_study null without --hdv; None: older file
    participant_unit: dict[str, Any] | None = None

    @classmethod
    def from_summary(cls, summary: dict[str, Any]) -> ComparisonResult:
        """From the stage's summary mapping (NaN becomes null, as in the file)."""
        return cls(**json.loads(dumps(summary)))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        """Validate against :data:`SCHEMA` and write ``path`` atomically (sorted keys)."""
        data = json.loads(dumps(self.to_dict()))
        _validate(data, path)
        write_json(path, data)

    @classmethod
    def load(cls, path: str | Path) -> ComparisonResult:
        """Read and validate a comparison.json; InputError naming the file and the field."""
        p = Path(path)
        check_regular(p)
        try:
            data = loads_strict(p.read_text(encoding="utf-8-sig"))  # a BOM an editor wrote
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise InputError(f"cannot read comparison.json: {exc}", p) from exc
        _validate(data, p)
        return cls(**data)


def _validate(data: Any, path: str | Path) -> None:
    err = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(SCHEMA).iter_errors(data))
    if err is not None:
        where = "/".join(str(k) for k in err.absolute_path) or "(top level)"
        message = " ".join(err.message.split())
        message = message if len(message) <= 200 else message[:197] + "..."
        raise InputError(f"not a comparison result ({SCHEMA_NAME}.schema.json): {where}: "
                         f"{message}", path)


def schema_text() -> str:
    """The canonical text of schemas/comparison.schema.json."""
    return dumps(SCHEMA)


if __name__ == "__main__":  # pragma: no cover
    for path in write_schema_files(sys.argv[1] if len(sys.argv) > 1 else "schemas",
                                   {f"{SCHEMA_NAME}.schema.json": SCHEMA}):
        print(path)
