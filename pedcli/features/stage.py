"""The ``features`` stage: ingest tables in, actions / gaps / crossings tables out.

:func:`run_features` reads ``pedestrians``, ``vehicles``, ``gaze`` and ``sessions`` from a
tracks folder (the output of ``pedcli ingest``), processes every session independently
(:func:`process_session`, per-session parallelism through :func:`pedcli.parallel.map_tasks`)
and writes, atomically, into the output folder:

- ``actions.parquet`` (:data:`pedcli.tables.ACTIONS_TABLE`), ``gaps.parquet``
  (:data:`pedcli.tables.GAPS`, plus the extra columns ``pass_time_s``, ``action_at_start``,
  ``next_vehicle_id``, ``ped_x_m``, ``ped_y_m``), ``crossings.parquet``
  (:data:`pedcli.tables.CROSSINGS`);
- ``features_report.json``: counts per session, the sessions without gaze, and, when the
  tracks hold simulator truth (``truth_actions`` / ``truth_gaps``), the agreement with it;
- ``params.json``: every parameter and threshold, the inputs' SHA-256 and library versions.

Outputs do not depend on the number of workers (results are gathered in session order).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pedcli.errors import InputError, PedcliError, SchemaError
from pedcli.features.crossings import pedestrian_crossings
from pedcli.features.gaps import Gaze, Vehicles, passing_events, pedestrian_gaps
from pedcli.features.guards import code_names
from pedcli.features.params import FeatureParams
from pedcli.features.track import build_track
from pedcli.features.truth import (
    add_label_counts,
    label_counts,
    match_gaps,
    truth_block,
    truth_check,
)
from pedcli.io.atomic import atomic_outputs, atomic_path
from pedcli.io.jsonio import write_json
from pedcli.io.parquet import dictionary_columns, find_table, read_table, write_parquet
from pedcli.parallel import map_tasks
from pedcli.provenance import file_sha256, library_versions
from pedcli.tables import (
    ACTIONS,
    ACTIONS_TABLE,
    CROSSINGS,
    GAPS,
    GAZE,
    PEDESTRIANS,
    SESSIONS,
    TRUTH_ACTIONS,
    TRUTH_GAPS,
    VEHICLES,
    TableSpec,
    empty,
    validate_arrow,
)

GAP_EXTRA = ("pass_time_s", "action_at_start", "next_vehicle_id", "ped_x_m", "ped_y_m")


@dataclass
class SessionTask:
    """Everything one session needs (picklable, for worker processes and Dask)."""

    session: dict[str, Any]
    pedestrians: pd.DataFrame
    vehicles: pd.DataFrame
    gaze: pd.DataFrame
    params: FeatureParams


@dataclass
class SessionOutput:
    actions: pd.DataFrame
    gaps: pd.DataFrame
    crossings: pd.DataFrame
    report: dict[str, Any]


@dataclass
class FeaturesResult:
    """What the stage wrote and its per-session counts (the run report)."""

    out_dir: Path
    report: dict[str, Any]
    files: list[str] = field(default_factory=list)

    @property
    def sessions(self) -> list[dict[str, Any]]:
        return list(self.report["sessions"])


def process_session(task: SessionTask) -> SessionOutput:
    """Labels, gaps and crossings of one session (pure function of its tables)."""
    s = task.session
    p = task.params
    half = float(s["lanes"]) * float(s["lane_width_m"]) / 2.0
    zone = float(s["decision_zone_m"])
    veh = Vehicles.from_frame(task.vehicles)
    gaze = Gaze.from_frame(task.gaze, p.gaps.gaze_min_confidence)
    actions, gaps, crossings = [], [], []
    n_pass = n_incomplete = n_no_next = 0
    peds = task.pedestrians
    for pid in sorted(pd.unique(peds["pedestrian_id"]).tolist()):
        rows = peds[peds["pedestrian_id"] == pid]
        tr = build_track(pid, rows["t_s"], rows["x_m"], rows["y_m"], half, p)
        actions.append(pd.DataFrame({
            "pedestrian_id": pid, "t_s": tr.t, "x_m": tr.x, "y_m": tr.y,
            "vx_mps": tr.vx, "vy_mps": tr.vy, "action": code_names(tr.label)}))
        _, vids, instants = passing_events(tr, veh, p.gaps.max_stale_s)
        order = np.argsort(instants, kind="stable")
        cr, inc = pedestrian_crossings(tr, veh, half, p, instants[order], vids[order])
        n_incomplete += inc
        if len(cr):
            c_start = cr["start_s"].to_numpy(np.float64)
            c_id = cr["crossing_id"].to_numpy(np.int64)
        else:
            c_start, c_id = np.zeros(0), np.zeros(0, np.int64)
        gp, npass, nonext = pedestrian_gaps(tr, veh, gaze, half, zone, p.gaps, c_start, c_id,
                                    np.ones(len(c_start), bool))
        n_pass += npass
        n_no_next += nonext
        crossings.append(cr)
        gaps.append(gp)
    ids = {"session_id": s["session_id"], "participant_id": s["participant_id"],
           "condition": s["condition"]}
    act = _with_ids(actions, {"session_id": s["session_id"]}, ACTIONS_TABLE)
    gap = _with_ids(gaps, ids, GAPS)
    cro = _with_ids(crossings, ids, CROSSINGS)
    counts = act["action"].value_counts()
    report = {
        **ids,
        "pedestrians": int(peds["pedestrian_id"].nunique()),
        "pedestrian_samples": len(peds),
        "vehicles": len(veh.ids),
        "vehicle_samples": len(task.vehicles),
        "gaze_samples": len(gaze.t),
        "gaze_untracked_samples": int(len(gaze.t) - gaze.valid.sum()),
        "gaze_missing": len(gaze.t) == 0,
        "action_samples": {a: int(counts.get(a, 0)) for a in ACTIONS},
        "passing_events": n_pass,
        "gaps_evaluated": len(gap),
        "gaps_accepted": int(gap["accepted"].sum()) if len(gap) else 0,
        "gaps_gaze_ratio_nan": int(gap["gaze_ratio"].isna().sum()) if len(gap) else 0,
        "gaps_without_next_vehicle": n_no_next,
        "crossings": len(cro),
        "crossings_incomplete": n_incomplete,
        "crossings_without_accepted_gap": int(
            len(cro) - (gap.loc[gap["accepted"], "crossing_id"].nunique() if len(gap) else 0)),
    }
    return SessionOutput(act, gap, cro, report)


def _with_ids(parts: list[pd.DataFrame], ids: dict[str, Any], spec: TableSpec) -> pd.DataFrame:
    parts = [d for d in parts if len(d)]
    if not parts:
        out = empty(spec)
        if spec is GAPS:
            for c in GAP_EXTRA:
                out[c] = pd.Series(dtype=object if c.endswith("_id") or c.startswith("action")
                                   else np.float64)
        return out
    df = pd.concat(parts, ignore_index=True)
    for k, v in reversed(list(ids.items())):
        df.insert(0, k, v)
    cols = [c for c in spec.columns if c in df.columns]
    extra = [c for c in df.columns if c not in spec.columns] if spec.open else []
    return df[cols + extra]


# the columns each input table is read for (the rest of the schema is checked, not loaded)
_USED = {
    "pedestrians": ("session_id", "pedestrian_id", "t_s", "x_m", "y_m"),
    "vehicles": ("session_id", "vehicle_id", "t_s", "x_m", "speed_mps"),
    "gaze": ("session_id", "t_s", "target_kind", "confidence"),
}


def read_checked(path: Path, spec: TableSpec) -> pd.DataFrame:
    """Read a Parquet table, check it against ``spec`` at the Arrow level and return the
    columns the stage uses (all columns for tables not in ``_USED``).

    Raises :class:`SchemaError` naming the file for an unreadable file, a missing column, a
    column whose type cannot be cast to the schema's, or nulls in a non-nullable column.
    """
    used = _USED.get(spec.name)
    if used is None or path.suffix.lower() != ".parquet":
        return read_table(path, spec)
    cols = _used_columns(path, spec)
    try:
        table = pq.read_table(path, columns=cols)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    return _check_columns(table, spec, path).to_pandas()


def _used_columns(path: Path, spec: TableSpec) -> list[str]:
    """The used columns present in the file; raises for an unreadable file or missing ones."""
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    missing = [c for c in spec.required if c not in schema.names]
    if missing:
        raise SchemaError(f"{spec.name} table: missing column(s) {', '.join(missing)}; "
                          f"expected {', '.join(spec.columns)}", path)
    return [c for c in _USED[spec.name] if c in schema.names]


def _check_columns(table: pa.Table, spec: TableSpec, path: Path | str,
                   where: str = "") -> pa.Table:
    """Cast every column to the schema's type; no nulls or NaN where the schema forbids."""
    arrays = {}
    for name in table.column_names:
        field = spec.schema.field(name)
        col = table.column(name)
        try:
            col = col.cast(field.type) if col.type != field.type else col
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            raise SchemaError(f"{spec.name} table: column {name}: {exc}", path) from exc
        if not field.nullable and col.null_count:
            raise SchemaError(f"{spec.name} table: column {name} has {col.null_count} empty "
                              f"value(s){where}; expected none", path)
        if pa.types.is_floating(field.type) and not field.nullable:
            nan = pc.sum(pc.is_nan(col).cast(pa.int64())).as_py() or 0
            if nan:
                raise SchemaError(f"{spec.name} table: column {name} has {nan} NaN "
                                  f"value(s){where}; expected finite numbers", path)
        arrays[name] = col
    return pa.table(arrays)


def _input_paths(tracks: Path) -> dict[str, Path]:
    """The four ingest tables of a tracks folder, by table name (InputError if missing)."""
    if not tracks.exists():
        raise InputError("no such tracks folder; expected the output of `pedcli ingest`", tracks)
    if not tracks.is_dir():
        raise InputError("expected a folder holding the ingest tables", tracks)
    return {spec.name: find_table(tracks, spec) for spec in (PEDESTRIANS, VEHICLES, GAZE,
                                                             SESSIONS)}


def _read_inputs(tracks: Path) -> tuple[dict[str, pd.DataFrame], dict[str, Path]]:
    paths = _input_paths(tracks)
    tables = {name: read_checked(path, spec) for (name, path), spec in zip(
        paths.items(), (PEDESTRIANS, VEHICLES, GAZE, SESSIONS), strict=True)}
    for spec in (TRUTH_ACTIONS, TRUTH_GAPS):
        p = tracks / f"{spec.name}.parquet"
        if p.exists():
            paths[spec.name] = p
            tables[spec.name] = read_table(p, spec)
    sess = tables["sessions"]
    _check_sessions(sess, paths["sessions"])
    known = set(sess["session_id"])
    for name in ("pedestrians", "vehicles", "gaze"):
        unknown = sorted(set(pd.unique(tables[name]["session_id"]).tolist()) - known)
        if unknown:
            raise SchemaError(f"{name} table: session_id {unknown[0]!r} is not in the sessions "
                              "table", paths[name])
    return tables, paths


def make_tasks(tables: dict[str, pd.DataFrame], params: FeatureParams) -> list[SessionTask]:
    """One task per session, in session_id order."""
    groups = {name: dict(tuple(tables[name].groupby("session_id", sort=True)))
              for name in ("pedestrians", "vehicles", "gaze")}
    tasks = []
    for row in tables["sessions"].sort_values("session_id").to_dict("records"):
        sid = row["session_id"]
        tasks.append(SessionTask(
            session={str(k): v for k, v in row.items()},
            pedestrians=groups["pedestrians"].get(sid, empty(PEDESTRIANS)),
            vehicles=groups["vehicles"].get(sid, empty(VEHICLES)),
            gaze=groups["gaze"].get(sid, empty(GAZE)),
            params=params))
    return tasks


def extract(tables: dict[str, pd.DataFrame], params: FeatureParams | None = None,
            workers: int = 1, dask_address: str | None = None,
            on_done: Callable[[int], None] | None = None
            ) -> tuple[dict[str, pd.DataFrame], dict[str, Any]]:
    """Run the stage on in-memory tables: ({"actions", "gaps", "crossings"}, report)."""
    params = (params or FeatureParams()).check()
    tasks = make_tasks(tables, params)
    outs = map_tasks(process_session, tasks, workers=workers, dask_address=dask_address,
                     on_done=on_done)
    out = {
        "actions": _concat([o.actions for o in outs], ACTIONS_TABLE),
        "gaps": _concat([o.gaps for o in outs], GAPS),
        "crossings": _concat([o.crossings for o in outs], CROSSINGS),
    }
    report = _report([o.report for o in outs])
    if "truth_actions" in tables or "truth_gaps" in tables:
        report["truth_check"] = truth_check(out["actions"], out["gaps"],
                                            tables.get("truth_actions"),
                                            tables.get("truth_gaps"))
    return out, report


def _concat(parts: list[pd.DataFrame], spec: TableSpec) -> pd.DataFrame:
    parts = [p for p in parts if len(p)]
    if not parts:
        return empty(spec)
    return pd.concat(parts, ignore_index=True)


# --- sessions read by their own task (run_features on ingest output) ------------------------

# file tasks read at most SLACK rows per row of the study, plus SLACK_ROWS (else: whole tables)
ROW_GROUP_SLACK = 3.0
ROW_GROUP_SLACK_ROWS = 3 * 65_536


@dataclass(frozen=True)
class SessionRows:
    """Where one session's rows of one input table are: these row groups of the Parquet
    file (filtered on ``session_id`` after reading)."""

    path: str
    row_groups: tuple[int, ...]
    columns: tuple[str, ...]


@dataclass
class FileTask:
    """One session of a tracks folder, read by the task itself (picklable, small)."""

    session: dict[str, Any]
    rows: dict[str, SessionRows]  # pedestrians / vehicles / gaze (absent: no rows)
    truth: dict[str, pd.DataFrame]  # the session's rows of truth_actions / truth_gaps
    params: FeatureParams


@dataclass
class SessionTables:
    """A session's outputs as Arrow tables (``None``: no rows), report and truth parts."""

    tables: dict[str, pa.Table | None]
    report: dict[str, Any]
    labels: dict[str, Any] | None = None
    pairs: pd.DataFrame | None = None
    error: PedcliError | None = None


_INPUT_SPECS = {"pedestrians": PEDESTRIANS, "vehicles": VEHICLES, "gaze": GAZE}
_OUTPUT_SPECS = {"actions": ACTIONS_TABLE, "gaps": GAPS, "crossings": CROSSINGS}


def _load_rows(rows: SessionRows | None, spec: TableSpec, sid: str) -> pd.DataFrame:
    if rows is None:
        return empty(spec)
    path = Path(rows.path)
    try:
        table = pq.ParquetFile(path).read_row_groups(list(rows.row_groups),
                                                     columns=list(rows.columns))
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    table = table.filter(pc.equal(table.column("session_id"), sid))
    return _check_columns(table, spec, path, f" in session {sid!r}").to_pandas()


def process_file_task(task: FileTask) -> SessionTables:
    """Read one session's rows, run :func:`process_session`, return Arrow tables.

    A :class:`PedcliError` is returned (not raised) so that the stage raises the error of
    the first session in session order, whatever the engine.
    """
    sid = str(task.session["session_id"])
    try:
        frames = {name: _load_rows(task.rows.get(name), spec, sid)
                  for name, spec in _INPUT_SPECS.items()}
        out = process_session(SessionTask(task.session, frames["pedestrians"],
                                          frames["vehicles"], frames["gaze"], task.params))
        tables = {name: validate_arrow(df, spec) if len(df) else None
                  for (name, spec), df in zip(_OUTPUT_SPECS.items(),
                                              (out.actions, out.gaps, out.crossings),
                                              strict=True)}
    except PedcliError as exc:
        return SessionTables({}, {}, error=exc)
    labels = pairs = None
    if "truth_actions" in task.truth:
        labels = label_counts(out.actions, task.truth["truth_actions"])
    if "truth_gaps" in task.truth:
        pairs = match_gaps(out.gaps, task.truth["truth_gaps"])
    return SessionTables(tables, out.report, labels, pairs)


def _session_row_groups(path: Path, spec: TableSpec, known: set[str]
                        ) -> tuple[dict[str, tuple[int, ...]], int, int]:
    """Per session, the row groups of ``path`` holding its rows; total rows; rows a task per
    session would read. Checks ``session_id`` (no nulls, every id in the sessions table)."""
    try:
        pf = pq.ParquetFile(path)
        by_stats = _groups_from_statistics(pf, known)
        if by_stats is not None:
            return by_stats, pf.metadata.num_rows, pf.metadata.num_rows
        sid = pf.read(columns=["session_id"]).column("session_id")
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    if sid.null_count:
        raise SchemaError(f"{spec.name} table: column session_id has {sid.null_count} empty "
                          "value(s); expected none", path)
    enc = pc.dictionary_encode(sid.cast(pa.string())).combine_chunks()
    names = [str(v) for v in enc.dictionary.to_pylist()]
    unknown = sorted(set(names) - known)
    if unknown:
        raise SchemaError(f"{spec.name} table: session_id {unknown[0]!r} is not in the sessions "
                          "table", path)
    rg_rows = np.array([pf.metadata.row_group(i).num_rows for i in range(pf.num_row_groups)],
                       dtype=np.int64)
    codes = enc.indices.to_numpy(zero_copy_only=False).astype(np.int64)
    rg = np.repeat(np.arange(len(rg_rows), dtype=np.int64), rg_rows)
    pairs = np.unique(codes * max(len(rg_rows), 1) + rg)  # sorted by (session code, group)
    code_of, rg_of = np.divmod(pairs, max(len(rg_rows), 1))
    out: dict[str, tuple[int, ...]] = {}
    cuts = np.flatnonzero(np.diff(code_of)) + 1
    for chunk_codes, chunk_rgs in zip(np.split(code_of, cuts), np.split(rg_of, cuts),
                                      strict=True):
        if len(chunk_codes):
            out[names[int(chunk_codes[0])]] = tuple(int(g) for g in chunk_rgs)
    read = int(sum(rg_rows[list(g)].sum() for g in out.values()))
    return out, int(rg_rows.sum()), read


def _groups_from_statistics(pf: pq.ParquetFile, known: set[str]
                            ) -> dict[str, tuple[int, ...]] | None:
    """Session -> row groups from the row-group statistics alone, when every row group holds
    one known session and no null ``session_id`` (as ingest writes them); else ``None``."""
    md = pf.metadata
    col = pf.schema_arrow.get_field_index("session_id")
    if col < 0:
        return None
    out: dict[str, list[int]] = {}
    for i in range(md.num_row_groups):
        st = md.row_group(i).column(col).statistics
        if st is None or not st.has_min_max or st.null_count != 0 or st.min != st.max:
            return None
        sid = st.min.decode() if isinstance(st.min, bytes) else str(st.min)
        if sid not in known:
            return None  # the column read names it
        out.setdefault(sid, []).append(i)
    return {k: tuple(v) for k, v in out.items()}


def plan_file_tasks(tracks: Path, params: FeatureParams
                    ) -> tuple[list[FileTask], dict[str, Path], dict[str, pd.DataFrame]] | None:
    """One :class:`FileTask` per session (session_id order), or ``None`` when the tables'
    row groups are so much bigger than sessions that tasks would read the study several
    times over (the tables are then read once, see :func:`_read_inputs`)."""
    paths = _input_paths(tracks)
    if any(paths[n].suffix.lower() != ".parquet" for n in _INPUT_SPECS):
        return None
    sess = read_checked(paths["sessions"], SESSIONS)
    _check_sessions(sess, paths["sessions"])
    known = set(sess["session_id"])
    columns = {name: tuple(_used_columns(paths[name], spec))
               for name, spec in _INPUT_SPECS.items()}
    groups: dict[str, dict[str, tuple[int, ...]]] = {}
    total = read = 0
    for name, spec in _INPUT_SPECS.items():
        groups[name], n, r = _session_row_groups(paths[name], spec, known)
        total, read = total + n, read + r
    if read > ROW_GROUP_SLACK * total + ROW_GROUP_SLACK_ROWS:
        return None
    truth: dict[str, pd.DataFrame] = {}
    for spec in (TRUTH_ACTIONS, TRUTH_GAPS):
        tp = tracks / f"{spec.name}.parquet"
        if tp.exists():
            paths[spec.name] = tp
            truth[spec.name] = read_table(tp, spec)
    by_truth = {name: dict(tuple(df.groupby("session_id", sort=True)))
                for name, df in truth.items()}
    tasks = []
    for row in sess.sort_values("session_id").to_dict("records"):
        sid = row["session_id"]
        rows = {name: SessionRows(str(paths[name]), groups[name][sid], columns[name])
                for name in _INPUT_SPECS if sid in groups[name]}
        t = {name: by_truth[name].get(sid, truth[name].iloc[0:0]) for name in truth}
        tasks.append(FileTask({str(k): v for k, v in row.items()}, rows, t, params))
    return tasks, paths, truth


def _check_sessions(sess: pd.DataFrame, path: Path) -> None:
    dup = sess["session_id"][sess["session_id"].duplicated()]
    if len(dup):
        raise SchemaError(f"sessions table: session_id {dup.iloc[0]!r} appears twice", path)
    bad = sess[(sess["lanes"] < 1) | ~(sess["lane_width_m"] > 0) | ~(sess["decision_zone_m"] >= 0)]
    if len(bad):
        raise SchemaError(f"sessions table: session {bad['session_id'].iloc[0]!r} has an "
                          "impossible road (lanes >= 1, lane_width_m > 0, decision_zone_m >= 0)",
                          path)


def extract_files(tasks: list[FileTask], truth: dict[str, pd.DataFrame], workers: int = 1,
                  dask_address: str | None = None,
                  on_done: Callable[[int], None] | None = None
                  ) -> tuple[dict[str, pa.Table | pd.DataFrame], dict[str, Any]]:
    """Run the file tasks; the output tables (Arrow, session order) and the report, equal
    to what :func:`extract` gives on the same tables."""
    outs = map_tasks(process_file_task, tasks, workers=workers, dask_address=dask_address,
                     on_done=on_done, costs=[_task_rows(t) for t in tasks])
    for o in outs:
        if o.error is not None:
            raise o.error
    tables: dict[str, pa.Table | pd.DataFrame] = {}
    for name, spec in _OUTPUT_SPECS.items():
        parts = [o.tables[name] for o in outs if o.tables.get(name) is not None]
        tables[name] = (pa.concat_tables(parts, promote_options="permissive")
                        if parts else empty(spec))  # as extract() gives
    sessions = [o.report for o in outs]
    report = _report(sessions)
    if truth:
        labels = (add_label_counts([o.labels for o in outs if o.labels is not None])
                  if "truth_actions" in truth else None)
        pairs = None
        if "truth_gaps" in truth:
            found = [o.pairs for o in outs if o.pairs is not None and len(o.pairs)]
            pairs = (pd.concat(found, ignore_index=True) if found
                     else match_gaps(empty(GAPS), truth["truth_gaps"].iloc[0:0]))
        report["truth_check"] = truth_block(
            labels, pairs, len(truth["truth_gaps"]) if "truth_gaps" in truth else 0,
            len(tables["gaps"]))
    return tables, report


def _task_rows(task: FileTask) -> float:
    return float(sum(len(r.row_groups) for r in task.rows.values()))


def _report(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    keys = [k for k, v in (sessions[0].items() if sessions else []) if isinstance(v, int)
            and not isinstance(v, bool)]
    return {
        "protocol": {
            "gap_start": "vehicle sample at which its x first reaches the pedestrian's x",
            "evaluated": "pedestrian in wait, or in approach with |x| < decision_zone_m",
            "features": "Table II at the gap start from samples at or before it",
        },
        "sessions": sessions,
        "totals": {k: int(sum(s[k] for s in sessions)) for k in keys},
        "sessions_without_gaze": [s["session_id"] for s in sessions if s["gaze_missing"]],
        "truth_check": None,
    }


def _write_output(data: pd.DataFrame | pa.Table, spec: TableSpec, path: Path) -> None:
    """Validate (DataFrames) and write one output table atomically, deterministically, with
    only its string columns dictionary-encoded (see :func:`dictionary_columns`)."""
    table = validate_arrow(data, spec, path) if isinstance(data, pd.DataFrame) else data
    if not spec.open and not table.schema.equals(spec.schema):
        table = validate_arrow(table.to_pandas(), spec, path)
    # one chunk per column whichever path made the table: Parquet page boundaries can follow
    # chunk boundaries, and the bytes must not depend on the path or the engine
    table = table.replace_schema_metadata(None).combine_chunks()
    with atomic_path(path) as tmp:
        write_parquet(table, tmp, spec, use_dictionary=dictionary_columns(table.schema))


def run_features(tracks_dir: str | Path, out_dir: str | Path,
                 params: FeatureParams | None = None, workers: int = 1,
                 dask_address: str | None = None,
                 on_start: Callable[[int], None] | None = None,
                 on_done: Callable[[int], None] | None = None) -> FeaturesResult:
    """Read the ingest tables in ``tracks_dir``, write the features outputs to ``out_dir``.

    ``on_start(n_sessions)`` and ``on_done(i)`` drive a progress bar. Raises
    :class:`pedcli.errors.PedcliError` (naming the file) for missing or malformed tables.
    """
    params = (params or FeatureParams()).check()
    tracks = Path(tracks_dir)
    # each task reads its own session from the ingest tables; over Dask (no shared file
    # system assumed) or on tables with huge row groups, the tables are read here once
    plan = None if dask_address else plan_file_tasks(tracks, params)
    out: dict[str, pd.DataFrame | pa.Table]
    if plan is not None:
        tasks, paths, truth = plan
        if on_start:
            on_start(len(tasks))
        out_arrow, report = extract_files(tasks, truth, workers, dask_address, on_done)
        out = dict(out_arrow)
    else:
        tables, paths = _read_inputs(tracks)
        if on_start:
            on_start(len(tables["sessions"]))
        out_pd, report = extract(tables, params, workers, dask_address, on_done)
        out = dict(out_pd)
    files = ["actions.parquet", "gaps.parquet", "crossings.parquet", "features_report.json",
             "params.json"]
    with atomic_outputs(out_dir) as stage:
        jobs = [(out[name], spec, stage / f"{name}.parquet")
                for name, spec in _OUTPUT_SPECS.items()]
        if workers > 1:  # Parquet encoding releases the GIL: one thread per table
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(lambda job: _write_output(*job), jobs))
        else:
            for job in jobs:
                _write_output(*job)
        write_json(stage / "features_report.json", report)
        write_json(stage / "params.json", {
            "stage": "features",
            "params": params.to_dict(),
            "inputs": {name: {"file": p.name, "sha256": file_sha256(p)}
                       for name, p in sorted(paths.items())},
            "versions": library_versions(),
        })
    return FeaturesResult(Path(out_dir), report, files)
