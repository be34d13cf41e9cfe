"""Parquet tables with their schema: deterministic writes, checked reads."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pedcli.errors import InputError, SchemaError
from pedcli.io.atomic import atomic_path
from pedcli.tables import TableSpec, validate, validate_arrow


def write_table(df: pd.DataFrame | pa.Table, spec: TableSpec, path: str | Path) -> None:
    """Validate ``df`` against ``spec`` and write it to ``path`` atomically.

    Written without timestamps or pandas metadata, so equal tables give equal bytes.
    """
    table = df if isinstance(df, pa.Table) else validate_arrow(df, spec, path)
    if isinstance(df, pa.Table) and not table.schema.equals(spec.schema) and not spec.open:
        table = validate_arrow(table.to_pandas(), spec, path)
    table = table.replace_schema_metadata(None)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", store_schema=False)


def read_table(path: str | Path, spec: TableSpec,
               filters: list[tuple[str, str, Any]] | None = None) -> pd.DataFrame:
    """Read a Parquet (or, for open tables, CSV) file and check it against ``spec``.

    ``filters`` (pyarrow's DNF, e.g. ``[("session_id", "in", ids)]``) reads only the
    matching rows of a Parquet file, skipping row groups by their statistics.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"no such file; expected the {spec.name} table", p)
    try:
        if p.suffix.lower() == ".csv":
            df = pd.read_csv(p)
            if filters:
                for col, op, val in filters:
                    if op != "in":
                        raise ValueError(f"unsupported CSV filter {op!r}")
                    df = df[df[col].astype(str).isin([str(v) for v in val])]
        else:
            df = pq.read_table(p, filters=filters).to_pandas()
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", p) from exc
    return validate(df, spec, p)


def find_table(folder: str | Path, spec: TableSpec) -> Path:
    """The path of ``<spec.name>.parquet`` in ``folder`` (or ``folder`` itself if it is a file)."""
    p = Path(folder)
    if p.is_file():
        return p
    candidate = p / f"{spec.name}.parquet"
    if not candidate.exists():
        raise InputError(f"no {spec.name}.parquet here; expected the output of an earlier stage", p)
    return candidate


def dictionary_columns(schema: pa.Schema) -> list[str]:
    """The columns worth dictionary-encoding in Parquet: the strings (ids, labels). Floats
    are nearly all distinct; trying a dictionary for them costs most of the encoding time
    and makes the file bigger."""
    return [f.name for f in schema if pa.types.is_string(f.type) or pa.types.is_large_string(
        f.type) or pa.types.is_dictionary(f.type)]
