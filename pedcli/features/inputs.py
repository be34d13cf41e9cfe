"""Checks of the track tables that `features` and `predict` read, beyond their Arrow schema.

A tracks folder may come from ingest, from another tool or from a hand edit. Ingest never
writes a duplicated sample, an unknown gaze target kind, a row of a session the sessions
table does not hold or an impossible road; such tables are refused here with one line
naming the file, so that no stage silently counts a sample twice, drops rows or reads a
road no data fits.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pedcli.errors import SceneError, SchemaError
from pedcli.io.motion import track_problems
from pedcli.io.parquet import VERIFY
from pedcli.scene import parse_scene
from pedcli.tables import GAZE_TARGET_KINDS, TableSpec

# one sample per id and time: the key of each track table (ingest keeps the first)
SAMPLE_KEYS: dict[str, tuple[str, ...]] = {
    "pedestrians": ("session_id", "pedestrian_id", "t_s"),
    "vehicles": ("session_id", "vehicle_id", "t_s"),
}


def check_sessions(sess: pd.DataFrame, path: Path | str) -> None:
    """Every session once, each row a scene :func:`pedcli.scene.parse_scene` accepts
    (lanes, widths and decision zone in range, finite origin and heading)."""
    dup = sess["session_id"][sess["session_id"].duplicated()]
    if len(dup):
        raise SchemaError(f"sessions table: session_id {dup.iloc[0]!r} appears twice", path)
    for row in sess.to_dict("records"):
        try:
            parse_scene(_scene_object(row))
        except SceneError as exc:
            raise SchemaError(f"sessions table: session {row['session_id']!r}: {exc.message}",
                              path) from exc


def _scene_object(row: dict[Any, Any]) -> dict[str, Any]:
    """A sessions row as the scene object of the log contract (plain Python values)."""
    return {
        "session_id": str(row["session_id"]), "participant_id": str(row["participant_id"]),
        "condition": str(row["condition"]),
        "crosswalk": {"origin_xy": [float(row["origin_x_m"]), float(row["origin_y_m"])],
                      "road_heading_rad": float(row["road_heading_rad"]),
                      "width_m": float(row["crosswalk_width_m"])},
        "road": {"lanes": int(row["lanes"]), "lane_width_m": float(row["lane_width_m"]),
                 "one_way": bool(row["one_way"])},
        "decision_zone_m": float(row["decision_zone_m"]),
    }


def check_samples(df: pd.DataFrame, name: str, path: Path | str) -> list[str]:
    """No two samples of one id at one time (pedestrians, vehicles), speeds people and
    vehicles can have, and only the log contract's gaze target kinds (gaze). Returns what
    is only worth a warning (people slower than anyone walks)."""
    found: list[str] = []
    keys = SAMPLE_KEYS.get(name)
    if keys is not None and len(df) and all(k in df.columns for k in keys):
        dup = df.duplicated(list(keys))
        n = int(dup.sum())
        if n:
            first = df.iloc[int(np.flatnonzero(dup.to_numpy())[0])]
            where = ", ".join(f"{k} {_plain(first[k])!r}" for k in keys)
            raise SchemaError(f"{name} table: {n} duplicated sample(s) (same "
                              f"{', '.join(keys)}), first {where}; expected one sample per "
                              "id and time", path)
    if name in _MOVERS and len(df):
        found += _check_units(df, name, path)
    if name == "gaze" and "target_kind" in df.columns and len(df):
        bad = ~df["target_kind"].isin(GAZE_TARGET_KINDS)
        if bad.any():
            raise SchemaError(f"gaze table: column target_kind has {int(bad.sum())} value(s) "
                              f"outside {', '.join(GAZE_TARGET_KINDS)} (first "
                              f"{df['target_kind'].to_numpy()[bad.to_numpy()][0]!r})", path)
    return found


_MOVERS = {"pedestrians": ("pedestrian", "pedestrian_id"), "vehicles": ("vehicle", "vehicle_id")}


def _check_units(df: pd.DataFrame, name: str, path: Path | str) -> list[str]:
    """People faster than anyone runs, vehicles beyond any road speed, a speed column that
    is not the speed of the positions (pedcli.io.motion): positions or times in other
    units, refused; people slower than anyone walks: returned, for a warning."""
    kind, id_col = _MOVERS[name]
    if not {id_col, "t_s", "x_m"} <= set(df.columns):
        return []
    ids = df[id_col].astype(str).to_numpy(dtype=object)
    if "session_id" in df.columns:  # one track per session and id
        ids = (df["session_id"].astype(str) + "\x00").to_numpy(dtype=object) + ids
    y = df["y_m"].to_numpy(np.float64) if "y_m" in df.columns else np.zeros(len(df))
    # the speed column against the positions' speed needs both coordinates (a car turning
    # across x reads slower on x alone); features reads y_m of the vehicles for this
    speed = (df["speed_mps"].to_numpy(np.float64)
             if kind == "vehicle" and {"speed_mps", "y_m"} <= set(df.columns) else None)
    found = []
    for level, what in track_problems(kind, df["t_s"].to_numpy(np.float64), ids,
                                      df["x_m"].to_numpy(np.float64), y, speed):
        if level == "error":
            raise SchemaError(f"{name} table: {what}", path)
        found.append(f"{path}: {name} table: {what}")
    return found


def _plain(value: Any) -> Any:
    """A NumPy scalar as the Python value (for messages: 0.5, not np.float64(0.5))."""
    return value.item() if hasattr(value, "item") else value


def session_counts(path: Path, spec: TableSpec, known: set[str]) -> dict[str, int]:
    """Rows per session of one input table; checks ``session_id`` (no nulls, every id in
    the sessions table), so that no row is left out by the per-session reads."""
    try:
        sid = pq.read_table(path, columns=["session_id"], **VERIFY).column("session_id")
    except (OSError, KeyError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    kind = sid.type.value_type if pa.types.is_dictionary(sid.type) else sid.type
    if not (pa.types.is_string(kind) or pa.types.is_large_string(kind)):
        raise SchemaError(f"{spec.name} table: column session_id is {sid.type}; expected "
                          "text", path)
    if sid.null_count:
        raise SchemaError(f"{spec.name} table: column session_id has {sid.null_count} empty "
                          "value(s); expected none", path)
    counts = pc.value_counts(sid.cast(pa.string())).to_pylist()
    out = {str(c["values"]): int(c["counts"]) for c in counts}
    unknown = sorted(set(out) - known)
    if unknown:
        raise SchemaError(f"{spec.name} table: session_id {unknown[0]!r} is not in the sessions "
                          "table", path)
    return out
