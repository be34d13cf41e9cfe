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


def _text(value: Any) -> None:
    """A string escape JSON allows but no text holds: a lone UTF-16 surrogate (``\\ud800``)
    cannot be written as UTF-8 (a Parquet id, a report), a NUL is no name or id."""
    if isinstance(value, str):
        if "\x00" in value:
            raise ValueError(f"a NUL character (\\u0000) in the string {value[:40]!r}")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            raise ValueError(f"a lone surrogate escape (\\ud800-\\udfff) in the string "
                             f"{value[:40]!r}: not text") from None
    elif isinstance(value, list):
        for v in value:
            _text(v)


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    for k, v in pairs:
        _text(k)
        _text(v)
    keys = [k for k, _ in pairs]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:  # json.loads keeps the last silently: which one did the writer mean?
        raise ValueError(f"key(s) {', '.join(map(repr, twice))} appear more than once in an "
                         "object")
    return dict(pairs)


def _constant(token: str) -> Any:
    raise ValueError(f"{token} is not JSON (a number is finite; pedcli writes null)")


def loads_strict(text: str) -> Any:
    """JSON text as :func:`json.loads` reads it, except that a key given twice in an object
    and the ``NaN`` / ``Infinity`` tokens (not JSON; Python writes them) are a ValueError,
    as is a number beyond a float (``1e400``, read as infinity) and a string holding a lone
    surrogate escape or a NUL (in an object; a bare string document is returned as it is)."""
    def big(token: str) -> float:
        value = float(token)
        if not math.isfinite(value):
            raise ValueError(f"the number {token[:40]} is beyond a float")
        return value
    return json.loads(text, object_pairs_hook=_pairs, parse_constant=_constant,
                      parse_float=big)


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

