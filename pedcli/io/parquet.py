"""Parquet tables with their schema: deterministic writes, checked reads."""

from __future__ import annotations

import hashlib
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
from pedcli.io.files import check_regular
from pedcli.io.parquet_footer import verify_parquet
from pedcli.tables import FRAME, TableSpec, column_doc, column_unit, validate, validate_arrow

if TYPE_CHECKING:  # pandas is imported where a DataFrame is read (ingest never does)
    import pandas as pd

# pq.read_table options of every reader: pages written with a CRC are checked against it
VERIFY: dict[str, Any] = {"page_checksum_verification": True}
# Keys of the key-value metadata of every Parquet file pedcli writes.
META_VERSION, META_TABLE, META_FRAME = "pedcli_version", "pedcli_table", "frame"
META_UNITS, META_COLUMNS = "units", "columns"
# SHA-256 of the other key-value entries (metadata_digest): the page CRCs cover the pages,
# not the footer, where a flipped byte in the units or column texts still decodes
META_DIGEST = "pedcli_metadata_sha256"


def metadata_digest(meta: dict[str, str], columns: list[str]) -> str:
    """The SHA-256 (hex) pedcli stamps as ``META_DIGEST``: of the other key-value entries
    and the column names, as sorted JSON."""
    body = json.dumps({"columns": columns,
                       "metadata": {k: meta[k] for k in sorted(meta) if k != META_DIGEST}},
                      ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(body.encode("utf-8")).hexdigest()


def _near_digest_key(key: bytes) -> bool:
    """``key`` is ``META_DIGEST`` damaged: one byte changed, or its length (the checksum's
    own name flipped)."""
    want = META_DIGEST.encode()
    if key != want and key.startswith(want[:15]):
        return True  # its length changed: the name runs into its value or stops short
    return len(key) == len(want) and sum(a != b for a, b in zip(key, want, strict=True)) == 1


def _read_footer(p: Path) -> pq.FileMetaData:
    """The footer of the Parquet file ``p`` (checked to be one first); InputError if unreadable."""
    verify_parquet(p)
    try:
        return pq.read_metadata(p)
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"cannot read the Parquet metadata: {' '.join(str(exc).split())}",
                         p) from exc


def check_footer(path: str | Path, footer: pq.FileMetaData | None = None) -> None:
    """InputError when a Parquet file pedcli wrote has key-value metadata or column names
    that no longer match their checksum (a damaged footer: a flipped byte in the units, the
    column texts, a column's name). Files without the checksum (other tools, older pedcli)
    pass. ``footer``: the file's metadata when already read."""
    p = Path(path)
    footer = footer if footer is not None else _read_footer(p)
    raw = footer.metadata or {}
    key = META_DIGEST.encode()
    damaged = key not in raw and any(_near_digest_key(k) for k in raw)
    if key in raw:
        try:
            meta = {k.decode("utf-8"): v.decode("utf-8") for k, v in raw.items()
                    if not k.startswith(b"ARROW:")}
            damaged = metadata_digest(meta, list(footer.schema.names)) != meta[META_DIGEST]
        except UnicodeDecodeError:
            damaged = True
    if damaged:
        raise InputError("the Parquet footer does not match its checksum "
                         f"({META_DIGEST}): the file is damaged (a flipped byte?) or its "
                         "metadata were edited; write it again", p)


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
    for a file pedcli did not write. A damaged footer is an InputError (:func:`check_footer`)."""
    p = Path(path)
    footer = _read_footer(p)
    check_footer(p, footer)
    raw = footer.metadata or {}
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
    and their checksum with the column names (``META_DIGEST``, :func:`check_footer`) into
    the file as it closes. ``options`` go to the writer (e.g. ``use_dictionary``)."""
    writer = pq.ParquetWriter(str(path), schema, compression="zstd", store_schema=False,
                              write_page_checksum=True, **options)
    try:
        yield writer
        meta = table_metadata(spec)
        writer.add_key_value_metadata({**meta, META_DIGEST: metadata_digest(meta,
                                                                           schema.names)})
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
    check_regular(p)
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
            verify_parquet(p, spec.name)  # a damaged footer can abort or hang pyarrow
            table = read_filtered(p, filters) if filters else pq.read_table(p, **VERIFY)
            check_footer(p)  # what decoded: are its units, texts and names the written ones?
            df = table.to_pandas()
            _warn_absent_optional(df, spec, p)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {' '.join(str(exc).split())}",
                          p) from exc
    return validate(df, spec, p)


def read_filtered(path: str | Path, filters: list[tuple[str, str, Any]]) -> pa.Table:
    """The rows of a Parquet file matching ``filters`` (``==`` / ``in`` on columns, all of
    them), row group by row group, without trusting the footer's statistics: a flipped byte
    in a min / max made pyarrow's row-group pruning skip a whole session without a word.
    Each row group's filter columns are read (CRC-checked) and only groups holding a match
    are read whole. Other operators go to pyarrow's own filtering."""
    verify_parquet(path)
    if any(op not in ("==", "in") for _col, op, _val in filters):
        return pq.read_table(path, filters=filters, **VERIFY)
    import pyarrow.compute as pc

    pf = pq.ParquetFile(path, **VERIFY)
    cols = list(dict.fromkeys(col for col, _op, _val in filters))
    absent = [c for c in cols if c not in pf.schema_arrow.names]
    if absent:
        raise SchemaError(f"missing column(s) {', '.join(absent)} (rows are selected by "
                          "them)", path)
    parts = []
    for rg in range(pf.num_row_groups):
        keys = pf.read_row_group(rg, columns=cols)
        mask = None
        for col, op, val in filters:
            values = pa.array(val if op == "in" else [val])
            key = keys.column(col)
            if pa.types.is_dictionary(key.type):  # ids dictionary-encoded by another writer
                key = key.cast(key.type.value_type)
            hit = pc.is_in(key, value_set=values.cast(key.type)
                           if values.type != key.type else values)
            mask = hit if mask is None else pc.and_(mask, hit)
        if mask is not None and pc.any(mask).as_py():
            parts.append(pf.read_row_group(rg).filter(mask))
    if not parts:
        return pf.schema_arrow.empty_table()
    return pa.concat_tables(parts)


def _warn_absent_optional(df: pd.DataFrame, spec: TableSpec, path: Path) -> None:
    """A warning for optional columns a Parquet table does not have at all (pedcli writes
    every column; read as empty, they would leave rows out of what uses them silently)."""
    absent = [c for c in spec.columns if c not in df.columns and c not in spec.required]
    if absent:
        warnings.warn(PedcliWarning(
            f"{path}: {spec.name} table without column(s) {', '.join(absent)}: read as "
            "empty (not measured)"), stacklevel=3)


def find_table(folder: str | Path, spec: TableSpec) -> Path:
    """The path of ``<spec.name>.parquet`` in ``folder`` (or ``folder`` itself if it is a file),
    its footer checked (:func:`pedcli.io.parquet_footer.verify_parquet`): a damaged one is
    refused before pyarrow, which can abort or hang on it, reads it."""
    p = Path(folder)
    if p.is_file():
        verify_parquet(p, spec.name)  # checked here: every stage finds its tables so
        return p
    if not p.exists():
        raise InputError(f"no such file or folder; expected {spec.name}.parquet or the folder "
                         "holding it (the output of an earlier stage)", p)
    candidate = p / f"{spec.name}.parquet"
    if not candidate.exists():
        raise InputError(f"no {spec.name}.parquet here; expected the output of an earlier stage", p)
    verify_parquet(candidate, spec.name)
    return candidate


def dictionary_columns(schema: pa.Schema) -> list[str]:
    """The columns worth dictionary-encoding in Parquet: the strings (ids, labels). Floats
    are nearly all distinct; trying a dictionary for them costs most of the encoding time
    and makes the file bigger."""
    return [f.name for f in schema if pa.types.is_string(f.type) or pa.types.is_large_string(
        f.type) or pa.types.is_dictionary(f.type)]
