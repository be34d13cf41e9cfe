"""Deterministic JSON output (sorted keys, finite floats or null)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pedcli.io.atomic import write_text_atomic


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalar
        return _clean(obj.item())
    return obj


def dumps(obj: Any) -> str:
    """JSON text with sorted keys, 2-space indent, NaN/inf written as null."""
    return json.dumps(_clean(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as deterministic JSON, atomically."""
    write_text_atomic(path, dumps(obj))


def write_schema_files(folder: str | Path, schemas: Mapping[str, Any]) -> list[Path]:
    """Write each JSON Schema of ``schemas`` (file name -> schema) into ``folder`` as
    :func:`dumps` text (the canonical form of ``schemas/*.schema.json``); return the paths."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    for name, schema in schemas.items():
        write_json(out / name, schema)
    return [out / name for name in schemas]

