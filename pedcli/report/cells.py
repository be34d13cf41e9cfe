"""How the report writes values: table cells (3 decimals, mean ± sd, 95 % intervals),
protocols in words, key/value tables and the "not produced" line."""

from __future__ import annotations

import json
import math
from typing import Any

from pedcli.report.blocks import Cell, Table, Text


def count_cell(v: Any) -> Cell:
    """A count, or a mean count over test parts (187.8 gaps per fold): at most one decimal."""
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.0f}" if v == round(v) else f"{v:.1f}"
    return fmt(v)


def fmt(v: Any) -> Cell:
    """A cell: 3 decimals for floats, mean ± sd for a ``{mean, sd}`` summary, the value and
    its 95 % interval for a ``{value, ci95_low, ci95_high}`` one, – for missing."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        return f"{v:.3f}" if abs(v) >= 0.001 or v == 0 else f"{v:.2e}"
    if isinstance(v, dict):
        if "mean" in v:  # pedcli's summaries: {mean, sd, ...}
            s = fmt(v["mean"])
            if v.get("sd") is not None:
                s += f" ± {fmt(v['sd'])}"
            return s
        if "value" in v:  # compare's rows: {value, ci95_low, ci95_high, ...}
            s = fmt(v["value"])
            if "ci95_low" in v and "ci95_high" in v:
                s += f" [{fmt(v['ci95_low'])}, {fmt(v['ci95_high'])}]"
            return s
        return json.dumps(v, sort_keys=True, default=str)
    if isinstance(v, list | tuple):
        return ", ".join(fmt(x) for x in v)
    return str(v)


def protocol_text(protocol: Any) -> str:
    """``{"split": "random", "seed": 1}`` -> ``split: random; seed: 1``."""
    if not protocol:
        return ""
    if not isinstance(protocol, dict):
        return compact(protocol)
    parts = [str(protocol["description"])] if isinstance(protocol.get("description"), str) \
        else []
    skipped = 0
    for k, v in sorted(protocol.items()):
        if k == "description":
            continue
        if isinstance(v, dict) or (isinstance(v, list | tuple) and (
                len(v) > 12 or any(isinstance(x, dict | list) for x in v))):
            skipped += 1
            continue
        parts.append(f"{k}: {compact(v)}")
    if skipped:
        parts.append(f"({skipped} more entries in the file)")
    return "; ".join(parts)


def compact(v: Any) -> str:
    """Protocol values as written: 0.1, 10, [1, 2, 3] (not padded to 3 decimals)."""
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(compact(x) for x in v) + "]"
    return fmt(v)


def number(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, dict) and isinstance(v.get("mean"), int | float):
        return float(v["mean"])
    return None


def ordered_columns(rows: list[dict[str, Any]], first: list[str]) -> list[str]:
    """Column names in a stable order; ``x_sd`` columns are shown inside ``x`` (x ± sd)."""
    cols = [c for c in first if any(c in r for r in rows)]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return [c for c in cols if not (c.endswith("_sd") and c[:-3] in cols)]


def value_cell(row: dict[str, Any], col: str) -> Cell:
    """``row[col]``, with ``row[col + "_sd"]`` beside it when present."""
    v = row.get(col)
    sd = row.get(f"{col}_sd")
    if sd is not None and not isinstance(v, dict) and fmt(v) != "–":
        return f"{fmt(v)} ± {fmt(sd)}"
    return fmt(v)


def not_produced(what: str, files: str) -> Text:
    return Text(f"*{what}: not produced* (no {files} among the results given to the report).")


def mean_sd(vals: dict[str, Any], key: str) -> Cell:
    """``vals[key]``, with `` ± vals[key_sd]`` when the sd is there (several evaluations)."""
    cell = fmt(vals.get(key))
    if vals.get(f"{key}_sd") is not None:
        cell += f" ± {fmt(vals[f'{key}_sd'])}"
    return cell


def pct(v: Any, scale: float = 1.0) -> Cell:
    if not isinstance(v, int | float) or not math.isfinite(v):
        return "–"
    return f"{v * scale:+.1f} %" if round(v * scale, 1) != 0 else "0.0 %"


def signed(v: Any) -> Cell:
    """A difference in metres: +0.012 (rounded to the millimetre, signed)."""
    if not isinstance(v, int | float) or not math.isfinite(v):
        return "–"
    return f"{v:+.3f}" if round(v, 3) != 0 else "0.000"


def with_ci(v: Any, ci: Any) -> Cell:
    s = fmt(v)
    if isinstance(ci, list | tuple) and len(ci) == 2 and s != "–":
        s += f" [{fmt(ci[0])}, {fmt(ci[1])}]"
    return s


def sentence(text: str) -> str:
    """``text`` as a sentence: a capital first letter and a full stop."""
    text = text.strip().rstrip(".")
    return text[:1].upper() + text[1:] + "." if text else ""


def _flatten(obj: Any, prefix: str = "", depth: int = 3) -> list[tuple[str, Any]]:
    if isinstance(obj, dict) and depth > 0:
        out: list[tuple[str, Any]] = []
        for k in sorted(obj, key=str):
            out += _flatten(obj[k], f"{prefix}{k}.", depth - 1)
        return out
    return [(prefix.rstrip("."), obj)]


def kv_table(title: str, obj: Any, limit: int = 60, protocol: str = "") -> Table:
    items = _flatten(obj)
    rows = [[k, fmt(v)] for k, v in items[:limit]]
    note = f"{len(items) - limit} more entries in the file." if len(items) > limit else ""
    return Table(title=title, columns=["key", "value"], rows=rows, note=note, protocol=protocol)

