"""Arrow schemas of every table pedcli reads or writes: defined once, checked at stage boundaries.

Units are in the column names (``_m``, ``_s``, ``_mps``, ``_rad``). Positions are in the
crosswalk frame (see :mod:`pedcli.frames`). A stage validates its input tables with
:func:`validate` and writes its outputs with :func:`pedcli.io.parquet.write_table`, which
casts to the schema, so a table on disk always has exactly the columns listed here
(plus, for tables marked ``open``, extra columns kept as they came).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa

from pedcli.errors import SchemaError
from pedcli.plausible import check_plausible

if TYPE_CHECKING:  # only annotations: ingest writes its tables without importing pandas
    import pandas as pd

ACTIONS = ("approach", "wait", "cross", "walkaway")
GAZE_TARGET_KINDS = ("vehicle", "road", "sidewalk", "other", "none")


@dataclass(frozen=True)
class TableSpec:
    """One table's name, Arrow schema and which columns may hold nulls."""

    name: str
    schema: pa.Schema
    open: bool = False  # extra columns allowed (kept, ignored unless asked for)

    @property
    def columns(self) -> list[str]:
        return list(self.schema.names)

    @property
    def required(self) -> list[str]:
        return [f.name for f in self.schema if not f.nullable]


def _f(name: str, typ: pa.DataType, nullable: bool = False) -> pa.Field:
    return pa.field(name, typ, nullable=nullable)


STR = pa.string()
F64 = pa.float64()
I32 = pa.int32()
I64 = pa.int64()
BOOL = pa.bool_()

# --- ingest outputs -------------------------------------------------------------------------
PEDESTRIANS = TableSpec(
    "pedestrians",
    pa.schema([_f("session_id", STR), _f("pedestrian_id", STR), _f("t_s", F64),
               _f("x_m", F64), _f("y_m", F64)]),
)
VEHICLES = TableSpec(
    "vehicles",
    pa.schema([_f("session_id", STR), _f("vehicle_id", STR), _f("t_s", F64),
               _f("x_m", F64), _f("y_m", F64), _f("speed_mps", F64),
               _f("lane", I32, nullable=True)]),
)
GAZE = TableSpec(
    "gaze",
    pa.schema([_f("session_id", STR), _f("t_s", F64), _f("target_kind", STR),
               _f("target_id", STR, nullable=True),
               _f("confidence", F64, nullable=True)]),
)
SESSIONS = TableSpec(
    "sessions",
    pa.schema([
        _f("session_id", STR), _f("participant_id", STR), _f("condition", STR),
        _f("source_path", STR), _f("source_format", STR),
        _f("origin_x_m", F64), _f("origin_y_m", F64), _f("road_heading_rad", F64),
        _f("crosswalk_width_m", F64), _f("lanes", I32), _f("lane_width_m", F64),
        _f("one_way", BOOL), _f("decision_zone_m", F64),
        _f("start_time_ns", I64, nullable=True),
    ]),
)
TRUTH_ACTIONS = TableSpec(
    "truth_actions",
    pa.schema([_f("session_id", STR), _f("pedestrian_id", STR), _f("t_s", F64),
               _f("action", STR)]),
)
TRUTH_GAPS = TableSpec(
    "truth_gaps",
    pa.schema([
        _f("session_id", STR), _f("pedestrian_id", STR), _f("gap_start_s", F64),
        _f("accepted", BOOL),
        _f("vehicle_id", STR, nullable=True),
        _f("p_accept", F64, nullable=True),
        _f("av_distance_m", F64, nullable=True), _f("av_speed_mps", F64, nullable=True),
        _f("wait_time_s", F64, nullable=True), _f("gaze_ratio", F64, nullable=True),
        _f("curb_distance_m", F64, nullable=True), _f("cw_distance_m", F64, nullable=True),
        _f("ped_speed_mps", F64, nullable=True),
    ]),
)

# --- features outputs -----------------------------------------------------------------------
ACTIONS_TABLE = TableSpec(
    "actions",
    pa.schema([_f("session_id", STR), _f("pedestrian_id", STR), _f("t_s", F64),
               _f("x_m", F64), _f("y_m", F64), _f("vx_mps", F64), _f("vy_mps", F64),
               _f("action", STR)]),
)
GAP_FEATURES = (
    "av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio",
    "curb_distance_m", "cw_distance_m", "ped_speed_mps",
)
GAPS = TableSpec(
    "gaps",
    pa.schema(
        [_f("session_id", STR), _f("participant_id", STR), _f("condition", STR),
         _f("pedestrian_id", STR), _f("gap_start_s", F64)]
        + [_f(c, F64, nullable=True) for c in GAP_FEATURES]
        + [_f("accepted", BOOL),
           _f("gap_end_s", F64, nullable=True),
           _f("opening_vehicle_id", STR, nullable=True),
           _f("closing_vehicle_id", STR, nullable=True),
           _f("crossing_id", I64, nullable=True),
           _f("crossing_delay_s", F64, nullable=True),
           # "gap_start" | "zone_entry" (docs/features.md); null in outside tables
           _f("evaluated_at", STR, nullable=True)]
    ),
    open=True,
)
# The columns an outside gaps table (CSV/Parquet) must have for `train`.
GAPS_REQUIRED_INPUT = (
    "session_id", "participant_id", "condition", "pedestrian_id", "gap_start_s",
    *GAP_FEATURES, "accepted",
)
CROSSINGS = TableSpec(
    "crossings",
    pa.schema([
        _f("session_id", STR), _f("participant_id", STR), _f("condition", STR),
        _f("pedestrian_id", STR), _f("crossing_id", I64),
        _f("start_s", F64), _f("end_s", F64),
        _f("direction", I32),  # +1: towards +y, -1: towards -y (crosswalk frame)
        _f("wait_time_s", F64, nullable=True),
        _f("sidewalk_speed_before_mps", F64, nullable=True),
        _f("sidewalk_speed_after_mps", F64, nullable=True),
        _f("crossing_speed_mps", F64, nullable=True),
        _f("start_speed_mps", F64, nullable=True),
        _f("accepted_gap_s", F64, nullable=True),
        _f("gap_vehicle_id", STR, nullable=True),
        _f("vehicle_stopped", BOOL, nullable=True),
        _f("road_entry_s", F64, nullable=True),  # |y| passes the road edge (features stage)
        _f("road_exit_s", F64, nullable=True),
    ]),
)

# --- predict outputs ------------------------------------------------------------------------
PREDICTIONS = TableSpec(
    "predictions",
    pa.schema([
        _f("session_id", STR), _f("pedestrian_id", STR), _f("origin_s", F64),
        _f("model", STR),
        _f("sample", I32),  # 0: the most likely future; 1..K: sampled futures
        _f("horizon_s", F64), _f("x_m", F64), _f("y_m", F64), _f("state", STR),
        _f("origin_state", STR),
        _f("true_x_m", F64, nullable=True), _f("true_y_m", F64, nullable=True),
    ]),
)

ALL_TABLES = {
    spec.name: spec
    for spec in (PEDESTRIANS, VEHICLES, GAZE, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS,
                 ACTIONS_TABLE, GAPS, CROSSINGS, PREDICTIONS)
}


# --- what the columns mean (one line each; written into every Parquet file's metadata) --------
FRAME = ("crosswalk frame: origin on the crosswalk centre line at the road centre line, x along "
         "the road in the direction of vehicle travel, y across the road (x rotated +90 deg); "
         "metres, seconds, m/s, radians; t_s and *_s times are session time (s), zero at the "
         "session start (sessions.start_time_ns)")
# By column name; "table.column" entries override the meaning in one table.
COLUMN_DOCS: dict[str, str] = {
    "session_id": "session: one participant in one driving condition (one log)",
    "participant_id": "participant of the session",
    "condition": "driving condition of the session (e.g. the AV's behaviour)",
    "pedestrian_id": "pedestrian (track) id within the session",
    "vehicle_id": "vehicle id within the session",
    "t_s": "sample time, session time",
    "x_m": "position along the road, crosswalk frame",
    "y_m": "position across the road, crosswalk frame",
    "speed_mps": "vehicle speed as logged",
    "lane": "lane index as logged (null: not logged)",
    "target_kind": "what the gaze falls on: vehicle, road, sidewalk, other or none",
    "target_id": "id of the gazed-at object (a vehicle_id; null: none)",
    "confidence": "eye-tracker confidence in [0, 1] (null: not logged)",
    "source_path": "log file or CSV folder the session was read from",
    "source_format": "mcap or csv",
    "origin_x_m": "crosswalk-frame origin, world-frame x",
    "origin_y_m": "crosswalk-frame origin, world-frame y",
    "road_heading_rad": "direction of vehicle travel in the world frame (crosswalk x axis)",
    "crosswalk_width_m": "width of the crosswalk along the road",
    "lanes": "number of lanes",
    "lane_width_m": "width of one lane",
    "one_way": "true: one-way road (vehicles travel towards +x)",
    "decision_zone_m": "|x| below which an approaching pedestrian evaluates gaps",
    "start_time_ns": "session time zero on the log's clock: the MCAP log_time (ns) of the "
                     "/scene message; null for CSV sessions",
    "action": "action label: approach, wait, cross or walkaway",
    "vx_mps": "causal velocity along the road (trailing window)",
    "vy_mps": "causal velocity across the road (trailing window)",
    "gap_start_s": "time of the vehicle sample showing it passed the pedestrian's x (the "
                   "gap-start sample; evaluated_at = zone_entry: the entry time)",
    "accepted": "true: the pedestrian started crossing before the gap ended",
    "p_accept": "simulator's probability of accepting the gap",
    "av_distance_m": "|x| distance from the pedestrian to the next approaching vehicle",
    "av_speed_mps": "logged speed of the next approaching vehicle",
    "wait_time_s": "time since the current wait started (0 when approaching)",
    "gaze_ratio": "share of the previous 1 s spent looking at vehicles (NaN: no gaze)",
    "curb_distance_m": "|y| minus the road half width (positive on the sidewalk)",
    "cw_distance_m": "distance to the crosswalk's kerb point, hypot(x, curb_distance_m), as "
                     "in the released VR table",
    "ped_speed_mps": "mean causal pedestrian speed over the previous 1 s",
    "gap_end_s": "next gap start of the same pedestrian (null: none before the log ends)",
    "opening_vehicle_id": "vehicle whose passing started the gap",
    "closing_vehicle_id": "vehicle whose passing ended the gap",
    "crossing_id": "the crossing the gap precedes: the pedestrian's next crossing starting at "
                   "or after the gap opened (null: none); numbered per session",
    "crossing_delay_s": "crossing start minus the gap's pass instant or zone entry (accepted "
                        "gaps: t_cross)",
    "evaluated_at": "gap_start: evaluated at the gap-start sample; zone_entry: the gap running "
                    "when the pedestrian entered the decision zone, evaluated at the entry",
    "crossings.crossing_id": "crossing number within the session, in order of start time",
    "start_s": "crossing start (onset of its first cross run)",
    "end_s": "crossing end (onset of the state after it)",
    "direction": "+1: crossing towards +y, -1: towards -y (crosswalk frame)",
    "crossings.wait_time_s": "crossing start minus the start of the wait before it",
    "sidewalk_speed_before_mps": "mean walking speed on the approach just before the crossing",
    "sidewalk_speed_after_mps": "mean walking speed on the walk-away just after the crossing",
    "crossing_speed_mps": "distance from road entry to road exit over the time between",
    "start_speed_mps": "displacement over the first 1 s of the crossing divided by 1 s",
    "accepted_gap_s": "road entry to the next vehicle passing the pedestrian's x",
    "gap_vehicle_id": "the vehicle that closes the accepted gap",
    "vehicle_stopped": "true: that vehicle stopped before passing",
    "road_entry_s": "time |y| passes the road edge inwards",
    "road_exit_s": "time |y| passes the road edge outwards",
    "origin_s": "prediction origin: the last observed time",
    "model": "predictor: hybrid (the paper's automaton) or cv (constant velocity)",
    "sample": "0: the most likely future; 1..K: sampled futures",
    "horizon_s": "time after the origin",
    "predictions.x_m": "predicted position along the road, crosswalk frame",
    "predictions.y_m": "predicted position across the road, crosswalk frame",
    "state": "predicted discrete state (approach, wait, cross, walkaway)",
    "origin_state": "discrete state at the origin",
    "true_x_m": "measured position along the road at origin + horizon (null: not observed)",
    "true_y_m": "measured position across the road at origin + horizon (null: not observed)",
}
# Units by column-name suffix (tables.py's convention); longest suffix first.
UNIT_SUFFIXES = (("_mps", "m/s"), ("_rad", "rad"), ("_ns", "ns"), ("_m", "m"), ("_s", "s"))


def column_doc(spec: TableSpec, column: str) -> str | None:
    """The one-line meaning of ``column`` in ``spec``'s table (None if undocumented)."""
    return COLUMN_DOCS.get(f"{spec.name}.{column}", COLUMN_DOCS.get(column))


def column_unit(column: str) -> str | None:
    """The unit a column's name declares (``_m``: m, ``_mps``: m/s, ...), None without one."""
    return next((unit for suffix, unit in UNIT_SUFFIXES if column.endswith(suffix)), None)


def empty(spec: TableSpec) -> pd.DataFrame:
    """An empty DataFrame with the table's columns and dtypes."""
    return spec.schema.empty_table().to_pandas()


def validate_arrow(df: pd.DataFrame, spec: TableSpec, path: str | Path | None = None) -> pa.Table:
    """Check ``df`` against ``spec`` and return it as an Arrow table with exactly its schema.

    Raises :class:`SchemaError` naming the file and the column for a missing column,
    a value that cannot be converted, or a null in a non-nullable column.
    """
    missing = [c for c in spec.required if c not in df.columns]
    if missing:
        raise SchemaError(
            f"{spec.name} table: missing column(s) {', '.join(missing)}; "
            f"expected {', '.join(spec.columns)}", path)
    try:
        table = to_arrow(df, spec)
    except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError) as exc:
        raise SchemaError(f"{spec.name} table: {exc}", path) from exc
    return check_arrow(table, spec, path)


def check_arrow(table: pa.Table, spec: TableSpec, path: str | Path | None = None) -> pa.Table:
    """Check an Arrow table already in ``spec``'s schema: no null in a non-nullable column,
    every value within its plausibility limit; return it. Raises :class:`SchemaError`."""
    for field in spec.schema:
        nulls = table.column(field.name).null_count
        if not field.nullable and nulls:
            raise SchemaError(
                f"{spec.name} table: column {field.name} has {nulls} empty value(s); "
                "expected none", path)
    check_plausible(table, spec.name, path)
    return table


def validate(df: pd.DataFrame, spec: TableSpec, path: str | Path | None = None) -> pd.DataFrame:
    """Like :func:`validate_arrow`, returning a DataFrame in the schema's column order."""
    return validate_arrow(df, spec, path).to_pandas()


def to_arrow(df: pd.DataFrame, spec: TableSpec) -> pa.Table:
    """Convert a (validated) DataFrame into an Arrow table with exactly the spec's schema.

    For open tables, extra columns follow the schema's columns in their own order.
    """
    extra = [c for c in df.columns if c not in spec.columns] if spec.open else []
    arrays = []
    fields = []
    for field in spec.schema:
        try:
            if field.name in df.columns:
                arr = pa.array(df[field.name], from_pandas=True)
            else:
                arr = pa.nulls(len(df))
            arrays.append(arr.cast(field.type) if arr.type != field.type else arr)
        except (pa.ArrowInvalid, pa.ArrowTypeError, pa.ArrowNotImplementedError) as exc:
            raise type(exc)(f"column {field.name}: {exc}") from exc  # say which column
        except OverflowError as exc:  # an integer cell of 10**400 in a CSV
            raise pa.ArrowInvalid(f"column {field.name}: {exc}") from exc
        fields.append(field)
    for name in extra:
        arr = pa.array(df[name], from_pandas=True)
        arrays.append(arr)
        fields.append(pa.field(name, arr.type))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))
