"""Values no crosswalk scene can hold: the limits shared by ingest (drops and counts such
samples, like non-finite ones) and the stages reading the track tables (refuse them).

The limits are far outside any real scene (a crosswalk and the road a few hundred metres
either side; sessions of minutes) so that they only catch broken or mis-scaled data: a
position of 1e308 m, positions in micrometres read as metres (a million times too large), a
speed in mm/s, a time in nanoseconds read as seconds. Absolute values in the crosswalk frame.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc

from pedcli.errors import SchemaError

LIMITS: dict[str, float] = {
    "x_m": 1e5,  # m: 100 km from the crosswalk
    "y_m": 1e5,
    "speed_mps": 150.0,  # m/s: 540 km/h
    "t_s": 1e6,  # s: 11.6 days of session time
    "gap_start_s": 1e6,
}


def describe(column: str) -> str:
    """``|x_m| <= 100000`` for messages."""
    return f"|{column}| <= {LIMITS[column]:.0f}"


def check_plausible(table: pa.Table, name: str, path: str | Path | None) -> None:
    """Raise :class:`SchemaError` when a column of ``table`` (the ``name`` table, read from
    ``path``) holds a value beyond its limit (infinite values included)."""
    for column in table.column_names:
        limit = LIMITS.get(column)
        col = table.column(column)
        if limit is None or not pa.types.is_floating(col.type):
            continue
        beyond = pc.greater(pc.abs(col), limit)
        n = pc.sum(beyond.cast(pa.int64())).as_py() or 0
        if n:
            row = pc.index(beyond, True).as_py()
            raise SchemaError(f"{name} table: column {column} has {n} value(s) no crosswalk "
                              f"scene holds (row {row}: {col[row].as_py():g}; expected "
                              f"{describe(column)}, metres and seconds)", path)
