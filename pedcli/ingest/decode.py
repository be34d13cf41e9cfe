"""Batched decoding of JSON message payloads into Arrow columns, checked against the contract.

The fast path hands a whole batch (newline-joined payloads) to ``pyarrow.json`` with the
topic's explicit Arrow schema: no Python object per message or field. ``pyarrow.json`` reads
a stream of JSON values (a newline is only whitespace to it), so the batch goes that way only
when each payload starts with ``{`` and ends with ``}`` (:func:`decodable_together`) and the
text decodes into one row per payload: then every row is the message in its place. When that
test or the decoding fails (a payload that is not one JSON object, a value of the wrong type,
NaN literals), the batch is
decoded again message by message to name the first offending record, or to turn
``NaN``/``Infinity`` literals into missing values that the stream repairs count.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.json as pj

from pedcli.errors import SchemaError
from pedcli.io import arrays
from pedcli.io import log_schemas as ls
from pedcli.tables import ACTIONS, GAZE_TARGET_KINDS


@dataclass(frozen=True)
class TopicFields:
    """The message fields ingest reads from one topic: Arrow types, requiredness, enums."""

    schema: pa.Schema
    required_strings: tuple[str, ...]  # must be present and non-null
    enums: dict[str, tuple[str, ...]]
    required_bools: tuple[str, ...] = ()


_S, _F, _I, _B = pa.string(), pa.float64(), pa.int64(), pa.bool_()
_GAP_NUM = ("gap_start_s", "p_accept", "av_distance_m", "av_speed_mps", "wait_time_s",
            "gaze_ratio", "curb_distance_m", "cw_distance_m", "ped_speed_mps")

TOPIC_FIELDS: dict[str, TopicFields] = {
    ls.PEDESTRIAN_STATE: TopicFields(
        pa.schema([("pedestrian_id", _S), ("x", _F), ("y", _F)]), ("pedestrian_id",), {}),
    ls.VEHICLE_STATE: TopicFields(
        pa.schema([("vehicle_id", _S), ("x", _F), ("y", _F), ("speed_mps", _F), ("lane", _I)]),
        ("vehicle_id",), {}),
    ls.GAZE_TOPIC: TopicFields(
        pa.schema([("target_kind", _S), ("target_id", _S), ("confidence", _F)]),
        ("target_kind",), {"target_kind": GAZE_TARGET_KINDS}),
    ls.TRUTH_ACTION: TopicFields(
        pa.schema([("pedestrian_id", _S), ("action", _S)]), ("pedestrian_id", "action"),
        {"action": ACTIONS}),
    ls.TRUTH_GAP: TopicFields(
        pa.schema([("pedestrian_id", _S), ("accepted", _B), ("vehicle_id", _S)]
                  + [(n, _F) for n in _GAP_NUM]),
        ("pedestrian_id",), {}, ("accepted",)),
}


def decodable_together(data: bytes, starts: np.ndarray, ends: np.ndarray) -> bool:
    """Whether the payloads ``data[starts[k]:ends[k]]`` (apart from each other, a newline
    between neighbours) may be decoded as one text: each starts with ``{`` and ends with ``}``.

    Then, if the text decodes into exactly as many rows as there are payloads, its rows are
    the payloads in order (:func:`decode_batch` checks the count). No object spans two
    payloads: a payload's last ``}`` closes its first object, since an object left open
    would need that ``}`` inside a string (a string cannot run on into the next payload:
    the newline is a control character, which JSON refuses in strings) or to close an inner
    value, after which JSON needs ``,`` or a closing bracket, not the next payload's ``{``.
    So each payload gives at least one row, and a payload holding two objects (or anything
    but whitespace after its object) gives two or fails to decode: one row each means one
    object each.
    """
    n = len(starts)
    if n == 0 or (ends - starts < 2).any():
        return False
    text = np.frombuffer(data, np.uint8)
    return bool((text[starts] == 0x7B).all() and (text[ends - 1] == 0x7D).all())


def _read_json(text: bytes | memoryview, schema: pa.Schema, rows: int) -> pa.Table | None:
    """``text`` decoded with ``schema`` (other fields ignored), or None if it does not
    decode into ``rows`` rows."""
    try:
        table = pj.read_json(
            pa.py_buffer(text),
            read_options=pj.ReadOptions(use_threads=False,
                                        block_size=max(1 << 20, 2 * len(text))),
            parse_options=pj.ParseOptions(explicit_schema=schema,
                                          unexpected_field_behavior="ignore"))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError):
        return None
    return table if table.num_rows == rows else None


def decode_batch(topic: str, data: bytes, bounds: np.ndarray, first_number: int,
                 path: str | Path) -> pa.Table:
    """Decode the JSON payloads of ``topic`` into a table of its fields (missing -> null).

    ``data`` holds the payloads joined by newlines, ``bounds`` (shape (n, 2)) the
    ``[start, end)`` of each. Raises :class:`SchemaError` naming ``path``, the topic and the
    record number (``first_number`` is the 1-based number of the first payload) for a payload
    that is not a JSON object, a field of the wrong type, a missing id, or a value outside
    its enum.
    """
    spec = TOPIC_FIELDS[topic]
    table: pa.Table | None = None
    if len(bounds) and decodable_together(data, bounds[:, 0],
                                       bounds[:, 1]):
        table = _read_json(data, spec.schema, len(bounds))
    if table is None:
        payloads = [data[a:b] for a, b in np.asarray(bounds).tolist()]
        table = _decode_slow(topic, spec, payloads, first_number, path, f"{topic} message")
    else:
        table = table.select(spec.schema.names)
    check_fields(topic, table, first_number, path, f"{topic} message")
    return table


def check_fields(topic: str, table: pa.Table, first_number: int, path: str | Path,
                 what: str) -> None:
    """Required ids present, enums respected; raise :class:`SchemaError` at the first record
    that misses one (within a record, a missing id before an enum).

    Messages read ``"<what> <first_number + i>: ..."`` (``what`` e.g. ``"line"``).
    """
    spec = TOPIC_FIELDS[topic]
    found: list[tuple[int, int, str]] = []  # (record, check order, problem)
    for order, name in enumerate((*spec.required_strings, *spec.required_bools)):
        col = table.column(name)
        if col.null_count:
            found.append((_first_true(pc.is_null(col)), order, _missing(name)))
    required = len(spec.required_strings) + len(spec.required_bools)
    for order, (name, allowed) in enumerate(spec.enums.items(), start=required):
        col = table.column(name)
        bad = pc.invert(pc.is_in(col, value_set=arrays.strings(allowed)))
        bad = pc.and_kleene(bad, pc.is_valid(col))
        if pc.any(bad).as_py():
            i = _first_true(bad)
            found.append((i, order, _not_allowed(name, col[i].as_py(), allowed)))
    if found:
        i, _, problem = min(found)
        raise SchemaError(f"{what} {first_number + i}: {problem}", path)


def _row_problem(spec: TopicFields, row: dict[str, Any]) -> str | None:
    """What :func:`check_fields` would say of this one record, or None."""
    for name in (*spec.required_strings, *spec.required_bools):
        if row[name] is None:
            return _missing(name)
    for name, allowed in spec.enums.items():
        if row[name] is not None and row[name] not in allowed:
            return _not_allowed(name, row[name], allowed)
    return None


def _missing(name: str) -> str:
    return f"missing {name}; every record needs one"


def _not_allowed(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    return f"{name} is {value!r}; expected one of {', '.join(allowed)}"


def _first_true(mask: pa.ChunkedArray | pa.Array) -> int:
    return int(pc.index(mask, True).as_py())


def _decode_slow(topic: str, spec: TopicFields, payloads: list[bytes], first_number: int,
                 path: str | Path, what: str) -> pa.Table:
    cols: dict[str, list[Any]] = {f.name: [] for f in spec.schema}
    for k, raw in enumerate(payloads):
        where = f"{what} {first_number + k}"
        try:
            obj = json.loads(raw)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SchemaError(f"{where}: not valid JSON ({exc})", path) from exc
        if not isinstance(obj, dict):
            raise SchemaError(f"{where}: expected a JSON object, found "
                              f"{type(obj).__name__}", path)
        row = {f.name: _check_value(obj.get(f.name), f.type, where, f.name, path)
               for f in spec.schema}
        problem = _row_problem(spec, row)
        if problem is not None:  # before any later record's problem, as alone
            raise SchemaError(f"{where}: {problem}", path)
        for name, v in row.items():
            cols[name].append(v)
    return pa.table({f.name: pa.array(cols[f.name], type=f.type) for f in spec.schema})


def _check_value(v: Any, typ: pa.DataType, where: str, name: str, path: str | Path) -> Any:
    if v is None:
        return None
    if typ == pa.float64():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SchemaError(f"{where}: {name} must be a number, found {v!r}", path)
        fv = float(v)
        return fv if math.isfinite(fv) else math.nan  # NaN/inf: repaired by the stream
    if typ == pa.int64():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (
                isinstance(v, float) and not v.is_integer()):
            raise SchemaError(f"{where}: {name} must be an integer, found {v!r}", path)
        if abs(v) >= 2**31:
            raise SchemaError(f"{where}: {name} is out of range, found {v!r}", path)
        return int(v)
    if typ == pa.bool_():
        if not isinstance(v, bool):
            raise SchemaError(f"{where}: {name} must be true or false, found {v!r}", path)
        return v
    if not isinstance(v, str):
        raise SchemaError(f"{where}: {name} must be a string, found {v!r}", path)
    try:  # JSON may escape a lone UTF-16 surrogate (\ud800): no text, no Arrow string
        v.encode("utf-8")
    except UnicodeEncodeError:
        raise SchemaError(f"{where}: {name} holds a lone surrogate escape (\\ud800-\\udfff), "
                          f"not text: {v[:40]!r}", path) from None
    if "\x00" in v:
        raise SchemaError(f"{where}: {name} holds a NUL character (\\u0000): {v[:40]!r}", path)
    return v
