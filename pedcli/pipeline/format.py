"""The pipeline file format, declared once as a JSON Schema (draft 2020-12).

``schemas/pipeline.schema.json`` is generated from :data:`SCHEMA` (``python -m
pedcli.pipeline.format schemas``). :func:`check_document` validates a parsed YAML document
and turns the first violation into one :class:`~pedcli.errors.PipelineError` naming the key;
what a schema cannot say (variables, paths, links between stages) is checked in
:mod:`pedcli.pipeline.spec`. Each subschema's ``x-problem`` is the error text shown for it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import jsonschema

from pedcli.errors import PipelineError

NAME_PATTERN = "^[A-Za-z][A-Za-z0-9_-]*$"  # stage and parameter names
VAR_PATTERN = "^[A-Za-z_][A-Za-z0-9_]*$"  # variable names

_SCALAR = {"type": ["string", "number", "boolean"],
           "x-problem": "expected a text or number value, found {found}"}
_PATHS = {"type": ["array", "string"], "items": _SCALAR,
          "x-problem": "expected a list of paths"}

STAGE: dict[str, Any] = {
    "type": "object",
    "x-problem": "expected a mapping with 'command' and 'outputs'",
    "required": ["command"],
    "additionalProperties": False,
    "properties": {
        "command": {"type": ["string", "array"], "items": _SCALAR,
                    "x-problem": "expected a pedcli command line"},
        "out": _SCALAR,
        "deps": _PATHS,
        "outputs": {**_PATHS, "minItems": 1,
                    "x-problem": "expected a list of paths; declare at least one file the "
                                 "stage writes"},
        "params": {"type": "object", "x-problem": "expected a mapping of option: value",
                   "propertyNames": {"pattern": NAME_PATTERN,
                                     "x-problem": "{found} is not a valid option name"},
                   "additionalProperties": {"anyOf": [_SCALAR, {"type": "array",
                                                                "items": _SCALAR}],
                                            "x-problem": _SCALAR["x-problem"]}},
        "description": {"type": "string", "x-problem": "must be text"},
    },
}

SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "https://pedcli.invalid/schemas/pipeline.schema.json",
    "title": "pedcli pipeline file (pedcli run)",
    "type": "object",
    "x-problem": "expected a mapping with keys description, work, jobs, vars, stages; found "
                 "{found}",
    "required": ["work", "stages"],
    "additionalProperties": False,
    "properties": {
        "description": {"type": "string", "x-problem": "must be text"},
        "work": _SCALAR,
        "jobs": {"type": "integer", "minimum": 1,
                 "x-problem": "must be a whole number of stages to run at once (1 or more)"},
        "vars": {"type": ["object", "null"], "x-problem": "must be a mapping of name: value",
                 "propertyNames": {"pattern": VAR_PATTERN,
                                   "x-problem": "{found} is not a valid variable name "
                                                "(letters, digits, _)"},
                 "additionalProperties": {"type": ["string", "number", "boolean", "null"],
                                          "x-problem": _SCALAR["x-problem"]}},
        "stages": {"type": "object", "minProperties": 1,
                   "x-problem": "must be a non-empty mapping of stage name: stage",
                   "propertyNames": {"pattern": NAME_PATTERN,
                                     "x-problem": "{found} is not a valid stage name (a "
                                                  "letter, then letters, digits, - or _)"},
                   "additionalProperties": STAGE},
    },
}

TOP_KEYS: tuple[str, ...] = tuple(SCHEMA["properties"])
STAGE_KEYS: tuple[str, ...] = tuple(STAGE["properties"])
_VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)


def _found(value: Any) -> str:
    return "nothing (null)" if value is None else type(value).__name__


def _where(path: list[Any]) -> str:
    """``["stages", "a", "params", "p"]`` -> ``stages.a.params.p``; [] -> the pipeline."""
    return ".".join(str(p) for p in path)


def problem(doc: Any) -> str | None:
    """The first violation of :data:`SCHEMA` in ``doc`` as text naming the key, or None."""
    errors = sorted(_VALIDATOR.iter_errors(doc), key=lambda e: (len(e.absolute_path),
                                                                list(map(str, e.path))))
    if not errors:
        return None
    err = errors[0]
    path = list(err.absolute_path)
    where = _where(path)
    inst = err.instance
    if err.validator == "required":
        missing = next(k for k in err.validator_value if k not in inst)
        return f"{where + ': ' if where else ''}missing required key '{missing}'"
    if err.validator == "additionalProperties" and err.validator_value is False:
        allowed = list(err.schema["properties"])
        extra = next(k for k in inst if k not in allowed)
        owner = f"stage '{path[-1]}'" if len(path) == 2 else "the pipeline"
        return f"unknown key {extra!r} in {owner} (expected one of: {', '.join(allowed)})"
    text = str(err.schema.get("x-problem", err.message))
    if err.validator == "pattern" and err.schema.get("x-problem"):  # a bad mapping key
        return f"{where or 'the pipeline'}: {text.format(found=repr(inst))}"
    text = text.format(found=_found(inst))
    if not where:
        return text
    if len(path) == 1 and where != "work":  # as the file says it: 'stages' must be ...
        return f"'{where}' {text}"
    return f"{where}: {text}"


def check_document(doc: Any, path: Path) -> None:
    """PipelineError naming ``path`` and the key unless ``doc`` follows :data:`SCHEMA`."""
    text = problem(doc)
    if text is not None:
        raise PipelineError(text, path)


def schema_text() -> str:
    """The canonical text of ``schemas/pipeline.schema.json``."""
    return json.dumps(SCHEMA, indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":  # pragma: no cover
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "schemas") / "pipeline.schema.json"
    out.write_text(schema_text(), encoding="utf-8")
    print(out)
