"""Units told by physics, per ingested session (:mod:`pedcli.io.motion`).

After a session's streams are written to their part files, its pedestrians' and vehicles'
samples are read back (ids, times, positions; vehicles' speeds) and checked: people moving
faster than anyone runs, vehicles beyond any road speed, or a speed column that is not the
speed of the positions are refused, naming the file; people slower than anyone walks are a
warning (an error under ``--strict``). These are positions in centimetres or millimetres,
times in milliseconds or MCAP log times in microseconds: inside the plausibility limits for
a small scene, wrong by a factor physics shows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pedcli.errors import SchemaError, StrictModeError
from pedcli.ingest.session import SessionResult
from pedcli.io import arrays
from pedcli.io.motion import track_problems

_KINDS = {"pedestrians": ("pedestrian", "pedestrian_id", "pedestrian.csv"),
          "vehicles": ("vehicle", "vehicle_id", "vehicles.csv")}


def _read_parts(files: list[str], columns: list[str]) -> pa.Table | None:
    tables = []
    for f in files:
        with pa.memory_map(f) as src:
            tables.append(pa.ipc.open_stream(src).read_all().select(columns))
    return pa.concat_tables(tables) if tables else None


def check_units(result: SessionResult, strict: bool) -> None:
    """Raise :class:`SchemaError` (or, under ``strict``, :class:`StrictModeError` for a
    warning) naming the session's file; else add the warnings to ``result``."""
    for stream, (kind, id_col, csv_name) in _KINDS.items():
        files = result.parts.get(stream)
        if not files:
            continue
        cols = [id_col, "t_s", "x_m", "y_m"] + (["speed_mps"] if kind == "vehicle" else [])
        table = _read_parts(files, cols)
        if table is None or not table.num_rows:
            continue

        def col(name: str, t: pa.Table = table) -> np.ndarray:
            return arrays.floats(t.column(name))

        # ids as dictionary codes: no Python string per sample (and no pandas import)
        codes = arrays.integers(pc.dictionary_encode(table.column(id_col)
                                                     .combine_chunks()).indices)
        found = track_problems(kind, col("t_s"), codes, col("x_m"), col("y_m"),
                               col("speed_mps") if kind == "vehicle" else None)
        where = (str(Path(result.source_path) / csv_name) if result.source_format == "csv"
                 else result.source_path)
        for level, what in found:
            message = f"{stream}: {what}"
            if level == "error":
                raise SchemaError(message, where)
            if strict:
                raise StrictModeError(message + " (--strict)", where)
            result.warnings.append(f"{where}: {message}")
