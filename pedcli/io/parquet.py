"""Parquet tables with their schema: deterministic writes, checked reads."""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from pedcli import __version__
from pedcli.errors import InputError, PedcliWarning, SchemaError
from pedcli.io.atomic import atomic_path
from pedcli.tables import FRAME, TableSpec, column_doc, column_unit, validate, validate_arrow

if TYPE_CHECKING:  # pandas is imported where a DataFrame is read (ingest never does)
    import pandas as pd

# pq.read_table options of every reader: pages written with a CRC are checked against it
VERIFY: dict[str, Any] = {"page_checksum_verification": True}
# Keys of the key-value metadata of every Parquet file pedcli writes.
META_VERSION, META_TABLE, META_FRAME = "pedcli_version", "pedcli_table", "frame"
META_UNITS, META_COLUMNS = "units", "columns"


def table_metadata(spec: TableSpec) -> dict[str, str]:
    """The key-value metadata of ``spec``'s Parquet files: pedcli's version, the table name,
    the frame, units (JSON: column -> unit) and one-line column meanings (JSON: column ->
    text), in schema order. Depends only on the schema and the version (reproducible bytes)."""
    units = {c: u for c in spec.columns if (u := column_unit(c)) is not None}
    docs = {c: d for c in spec.columns if (d := column_doc(spec, c)) is not None}
    return {META_VERSION: __version__, META_TABLE: spec.name, META_FRAME: FRAME,
            META_UNITS: json.dumps(units), META_COLUMNS: json.dumps(docs)}


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The pedcli metadata of a Parquet file (units and columns decoded from JSON); ``{}``
    for a file pedcli did not write."""
    p = Path(path)
    try:
        raw = pq.read_metadata(p).metadata or {}
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"cannot read the Parquet metadata: {exc}", p) from exc
    meta: dict[str, Any] = {k.decode("utf-8", "replace"): v.decode("utf-8", "replace")
                            for k, v in raw.items() if not k.startswith(b"ARROW:")}
    for key in (META_UNITS, META_COLUMNS):
        if key in meta:
            try:
                meta[key] = json.loads(meta[key])
            except ValueError as exc:
                raise InputError(f"Parquet metadata {key!r} is not JSON: {exc}", p) from exc
    return meta


@contextmanager
def parquet_writer(path: str | Path, schema: pa.Schema, spec: TableSpec,
                   **options: Any) -> Iterator[pq.ParquetWriter]:
    """A :class:`pyarrow.parquet.ParquetWriter` (zstd, no Arrow schema nor pandas metadata:
    equal tables give equal bytes; a CRC per page, so readers passing ``VERIFY`` refuse a
    damaged page instead of reading changed numbers) that stamps :func:`table_metadata`
    into the file as it closes. ``options`` go to the writer (e.g. ``use_dictionary``)."""
    writer = pq.ParquetWriter(str(path), schema, compression="zstd", store_schema=False,
                              write_page_checksum=True, **options)
    try:
        yield writer
        writer.add_key_value_metadata(table_metadata(spec))
    finally:
        writer.close()


def write_parquet(table: pa.Table, path: str | Path, spec: TableSpec, **options: Any) -> None:
    """Write an Arrow table (already in ``spec``'s schema) to ``path`` with the metadata."""
    with parquet_writer(path, table.schema, spec, **options) as writer:
        writer.write_table(table)


def write_table(df: pd.DataFrame | pa.Table, spec: TableSpec, path: str | Path) -> None:
    """Validate ``df`` against ``spec`` and write it to ``path`` atomically.

    Written without timestamps or pandas metadata, so equal tables give equal bytes.
    """
    table = df if isinstance(df, pa.Table) else validate_arrow(df, spec, path)
    if isinstance(df, pa.Table) and not table.schema.equals(spec.schema) and not spec.open:
        table = validate_arrow(table.to_pandas(), spec, path)
    table = table.replace_schema_metadata(None)
    with atomic_path(path) as tmp:
        write_parquet(table, tmp, spec)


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
            import pandas as pd

            df = pd.read_csv(p)
            if filters:
                for col, op, val in filters:
                    if op != "in":
                        raise ValueError(f"unsupported CSV filter {op!r}")
                    df = df[df[col].astype(str).isin([str(v) for v in val])]
        else:
            df = pq.read_table(p, filters=filters, **VERIFY).to_pandas()
            _warn_absent_optional(df, spec, p)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", p) from exc
    return validate(df, spec, p)


def _warn_absent_optional(df: pd.DataFrame, spec: TableSpec, path: Path) -> None:
    """A warning for optional columns a Parquet table does not have at all (pedcli writes
    every column; read as empty, they would leave rows out of what uses them silently)."""
    absent = [c for c in spec.columns if c not in df.columns and c not in spec.required]
    if absent:
        warnings.warn(PedcliWarning(
            f"{path}: {spec.name} table without column(s) {', '.join(absent)}: read as "
            "empty (not measured)"), stacklevel=3)


def find_table(folder: str | Path, spec: TableSpec) -> Path:
    """The path of ``<spec.name>.parquet`` in ``folder`` (or ``folder`` itself if it is a file)."""
    p = Path(folder)
    if p.is_file():
        return p
    if not p.exists():
        raise InputError(f"no such file or folder; expected {spec.name}.parquet or the folder "
                         "holding it (the output of an earlier stage)", p)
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
