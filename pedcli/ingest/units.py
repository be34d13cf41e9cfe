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
from pedcli.ingest.session import CLOCK_STEP_S, SessionResult
from pedcli.io import arrays
from pedcli.io.motion import UNIT_HINT, track_problems

_KINDS = {"pedestrians": ("pedestrian", "pedestrian_id", "pedestrian.csv"),
          "vehicles": ("vehicle", "vehicle_id", "vehicles.csv")}


def _read_parts(files: list[str], columns: list[str]) -> pa.Table | None:
    tables = []
    for f in files:
        with pa.memory_map(f) as src:
            tables.append(pa.ipc.open_stream(src).read_all().select(columns))
    return pa.concat_tables(tables) if tables else None


def _span(files: list[str] | None) -> tuple[float, float] | None:
    table = _read_parts(files, ["t_s"]) if files else None
    if table is None or not table.num_rows:
        return None
    t = arrays.floats(table.column("t_s"))
    return float(t.min()), float(t.max())


def _clock_problem(result: SessionResult) -> list[tuple[str, str]]:
    """Gaze on another clock or in another time unit than the pedestrians (ms): the time
    spans barely overlap or differ tenfold. (stream, message) for a warning. (Vehicles may
    pass long before and after a pedestrian; their times in ms are told by their speeds.)"""
    ped = _span(result.parts.get("pedestrians"))
    if ped is None or not ped[1] > ped[0]:
        return []
    found = []
    for stream in ("gaze",):  # the participant's eye tracker: the pedestrians' time span
        span = _span(result.parts.get(stream))
        if span is None or not span[1] > span[0]:
            continue
        overlap = max(0.0, min(ped[1], span[1]) - max(ped[0], span[0]))
        lengths = sorted((ped[1] - ped[0], span[1] - span[0]))
        if overlap < 0.1 * lengths[0] or lengths[1] > 10 * lengths[0]:
            found.append((stream, f"{stream}: its times span {span[0]:.6g} .. {span[1]:.6g} s, "
                          f"the pedestrians' {ped[0]:.6g} .. {ped[1]:.6g} s: they overlap by "
                          f"{overlap / lengths[0]:.1%} of the shorter, one is "
                          f"{lengths[1] / lengths[0]:.3g} times the other (another clock, or "
                          "times in other units than seconds?)"))
    return found


def check_units(result: SessionResult, strict: bool) -> None:
    """Raise :class:`SchemaError` (or, under ``strict``, :class:`StrictModeError` for a
    warning) naming the session's file; else add the warnings to ``result``."""
    for stream, message in _clock_problem(result):
        where = (str(Path(result.source_path) / f"{'gaze' if stream == 'gaze' else stream}.csv")
                 if result.source_format == "csv" else result.source_path)
        if strict:
            raise StrictModeError(message + " (--strict)", where)
        result.warnings.append(f"{where}: {message}")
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
        encoded = pc.dictionary_encode(table.column(id_col).combine_chunks())
        codes = arrays.integers(encoded.indices)
        found = track_problems(kind, col("t_s"), codes, col("x_m"), col("y_m"),
                               col("speed_mps") if kind == "vehicle" else None,
                               names=encoded.dictionary.to_pylist())
        where = (str(Path(result.source_path) / csv_name) if result.source_format == "csv"
                 else result.source_path)
        back = result.counts[stream].back_step_s if stream in result.counts else 0.0
        for level, what in found:
            message = f"{stream}: {what}"
            if level == "error" and back >= CLOCK_STEP_S:
                # two stretches of one clock, interleaved once sorted: not other units
                message = (f"{stream}: the times step back by {back:.3f} s in the file (the "
                           "clock was set back?): read in time order, the samples before and "
                           "after the step interleave, and "
                           f"{what.removesuffix(': ' + UNIT_HINT)}; correct the times or "
                           "split the log at the step")
            if level == "error":
                raise SchemaError(message, where)
            if strict:
                raise StrictModeError(message + " (--strict)", where)
            result.warnings.append(f"{where}: {message}")
