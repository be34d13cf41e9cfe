"""The ``features`` stage: ingest tables in, actions / gaps / crossings tables out.

:func:`run_features` reads ``pedestrians``, ``vehicles``, ``gaze`` and ``sessions`` from a
tracks folder (the output of ``pedcli ingest``), processes every session independently
(:func:`process_file_task`: one task per session reads its own rows and runs
:func:`process_session`, on a :class:`pedcli.parallel.TaskPool`) and writes, atomically,
into the output folder:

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

import dataclasses
import tempfile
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
from pedcli.features.crossings import number_in_session, pedestrian_crossings
from pedcli.features.gaps import Crossings, Gaze, Road, Vehicles, passing_events, pedestrian_gaps
from pedcli.features.guards import code_names
from pedcli.features.inputs import check_samples, check_sessions, session_counts
from pedcli.features.params import FeatureParams
from pedcli.features.track import build_track
from pedcli.features.truth import (
    add_label_counts,
    label_counts,
    match_gaps,
    truth_block,
)
from pedcli.io.atomic import atomic_outputs, atomic_path
from pedcli.io.files import check_unchanged, fingerprint
from pedcli.io.jsonio import write_json
from pedcli.io.outdir import check_out
from pedcli.io.parquet import (
    VERIFY,
    dictionary_columns,
    find_table,
    read_table,
    write_parquet,
    write_table,
)
from pedcli.parallel import TaskPool
from pedcli.plausible import check_plausible
from pedcli.provenance import file_sha256, library_versions
from pedcli.results import FeaturesReport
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
    veh = Vehicles.from_frame(task.vehicles, p.gaps.heading_window_s)
    gaze = Gaze.from_frame(task.gaze, p.gaps.gaze_min_confidence)
    road = Road(half, zone)
    actions, gaps, crossings = [], [], []
    n_pass = n_incomplete = n_no_next = n_no_traffic = n_single = 0
    peds = task.pedestrians
    for pid in sorted(pd.unique(peds["pedestrian_id"]).tolist()):
        rows = peds[peds["pedestrian_id"] == pid]
        tr = build_track(pid, rows["t_s"], rows["x_m"], rows["y_m"], half, p)
        actions.append(pd.DataFrame({
            "pedestrian_id": pid, "t_s": tr.t, "x_m": tr.x, "y_m": tr.y,
            "vx_mps": tr.vx, "vy_mps": tr.vy, "action": code_names(tr.label)}))
        if len(tr.t) < 2:
            # one sample has no velocity: its speed, wait and crossing would be made up
            n_single += 1
            continue
        _, vids, instants = passing_events(tr, veh, p.gaps.max_stale_s)
        order = np.argsort(instants, kind="stable")
        cr, inc = pedestrian_crossings(tr, veh, half, p, instants[order], vids[order])
        n_incomplete += inc
        c_start = cr["start_s"].to_numpy(np.float64) if len(cr) else np.zeros(0)
        c_id = cr["crossing_id"].to_numpy(np.int64) if len(cr) else np.zeros(0, np.int64)
        gp, gc = pedestrian_gaps(tr, veh, gaze, road, p.gaps,
                                 Crossings(c_start, c_id, np.ones(len(c_start), bool)))
        n_pass += gc.passing_events
        n_no_next += gc.without_next_vehicle
        n_no_traffic += gc.entries_without_traffic
        crossings.append(cr)
        gaps.append(gp)
    cr_all, gp_all = number_in_session(_cat(crossings), _cat(gaps))
    ids = {"session_id": s["session_id"], "participant_id": s["participant_id"],
           "condition": s["condition"]}
    act = _with_ids(actions, {"session_id": s["session_id"]}, ACTIONS_TABLE)
    gap = _with_ids([gp_all], ids, GAPS)
    cro = _with_ids([cr_all], ids, CROSSINGS)
    counts = act["action"].value_counts()
    entry = gap["evaluated_at"] == "zone_entry" if len(gap) else pd.Series(dtype=bool)
    report = {
        **ids,
        "pedestrians": int(peds["pedestrian_id"].nunique()),
        "pedestrians_single_sample": n_single,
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
        "gaps_evaluated_at_zone_entry": int(entry.sum()),
        "gaps_accepted_at_zone_entry": int((entry & gap["accepted"]).sum()) if len(gap) else 0,
        "gaps_gaze_ratio_nan": int(gap["gaze_ratio"].isna().sum()) if len(gap) else 0,
        "gaps_without_next_vehicle": n_no_next,
        "zone_entries_without_traffic": n_no_traffic,
        "crossings": len(cro),
        "crossings_incomplete": n_incomplete,
        "crossings_without_accepted_gap": int(
            len(cro) - (gap.loc[gap["accepted"], "crossing_id"].nunique() if len(gap) else 0)),
    }
    return SessionOutput(act, gap, cro, report)


def _cat(parts: list[pd.DataFrame]) -> pd.DataFrame:
    parts = [d for d in parts if len(d)]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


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
    "vehicles": ("session_id", "vehicle_id", "t_s", "x_m", "y_m", "speed_mps"),  # y_m: units
    "gaze": ("session_id", "t_s", "target_kind", "confidence"),
}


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
    table = pa.table(arrays)
    check_plausible(table, spec.name, path)
    return table


def _input_paths(tracks: Path) -> dict[str, Path]:
    """The four ingest tables of a tracks folder, by table name (InputError if missing)."""
    if not tracks.exists():
        raise InputError("no such tracks folder; expected the output of `pedcli ingest`", tracks)
    if not tracks.is_dir():
        raise InputError("expected a folder holding the ingest tables", tracks)
    return {spec.name: find_table(tracks, spec) for spec in (PEDESTRIANS, VEHICLES, GAZE,
                                                             SESSIONS)}


def extract(tables: dict[str, pd.DataFrame], params: FeatureParams | None = None,
            workers: int = 1, dask_address: str | None = None,
            on_done: Callable[[int], None] | None = None
            ) -> tuple[dict[str, pd.DataFrame], dict[str, Any]]:
    """The stage on in-memory ingest tables (``pedestrians``, ``vehicles``, ``gaze``,
    ``sessions``, optionally ``truth_actions`` / ``truth_gaps``): ({"actions", "gaps",
    "crossings"}, report). The tables are written to a temporary tracks folder and go
    through the stage's one path, so the results are those of :func:`run_features`."""
    params = (params or FeatureParams()).check()
    specs = {**_INPUT_SPECS, "sessions": SESSIONS, "truth_actions": TRUTH_ACTIONS,
             "truth_gaps": TRUTH_GAPS}
    with tempfile.TemporaryDirectory(prefix="pedcli-features-") as tmp:
        for name, df in tables.items():
            write_table(df, specs[name], Path(tmp) / f"{name}.parquet")
        tasks, _, truth = plan_tasks(Path(tmp), params)
        out, report = _run_tasks(tasks, truth, TaskPool(workers, dask_address), on_done)
    frames = {name: t if isinstance(t, pd.DataFrame) else t.to_pandas()
              for name, t in out.items()}
    return frames, report


@dataclass(frozen=True)
class SessionRows:
    """Where one session's rows of one input table are: the rows of this Parquet file whose
    ``session_id`` is the session's (read with ``filters=``, row groups skipped by their
    statistics), these columns; ``n_rows`` counted from the whole ``session_id`` column, so a
    read that skipped a row group is caught."""

    path: str
    columns: tuple[str, ...]
    n_rows: int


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


def _load_rows(rows: SessionRows | None, spec: TableSpec, sid: str,
               warned: list[str] | None = None) -> pd.DataFrame:
    if rows is None:
        return empty(spec)
    path = Path(rows.path)
    try:
        table = pq.read_table(path, columns=list(rows.columns),
                              filters=[("session_id", "==", sid)], **VERIFY)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    if table.num_rows != rows.n_rows:  # row groups skipped by damaged footer statistics
        raise SchemaError(f"{spec.name} table: the read of session {sid!r} gave "
                          f"{table.num_rows} row(s) of the {rows.n_rows} its session_id column "
                          "holds (damaged row-group statistics in the footer?)", path)
    df = _check_columns(table, spec, path, f" in session {sid!r}").to_pandas()
    found = check_samples(df, spec.name, path)
    if warned is not None:
        warned += found
    return df


def process_file_task(task: FileTask) -> SessionTables:
    """Read one session's rows, run :func:`process_session`, return Arrow tables.

    A :class:`PedcliError` is returned (not raised) so that the stage raises the error of
    the first session in session order, whatever the engine.
    """
    sid = str(task.session["session_id"])
    warned: list[str] = []
    try:
        frames = {name: _load_rows(task.rows.get(name), spec, sid, warned)
                  for name, spec in _INPUT_SPECS.items()}
        out = process_session(SessionTask(task.session, frames["pedestrians"],
                                          frames["vehicles"], frames["gaze"], task.params))
        tables = {name: validate_arrow(df, spec) if len(df) else None
                  for (name, spec), df in zip(_OUTPUT_SPECS.items(),
                                              (out.actions, out.gaps, out.crossings),
                                              strict=True)}
    except PedcliError as exc:
        return SessionTables({}, {}, error=exc)
    if warned:  # a string: the session counts' schema takes counts, text, flags
        out.report["unit_warning"] = "; ".join(warned)
    labels = pairs = None
    if "truth_actions" in task.truth:
        labels = label_counts(out.actions, task.truth["truth_actions"])
    if "truth_gaps" in task.truth:
        pairs = match_gaps(out.gaps, task.truth["truth_gaps"])
    return SessionTables(tables, out.report, labels, pairs)


def _read_truth(tracks: Path, paths: dict[str, Path]) -> dict[str, pd.DataFrame]:
    """The simulator truth tables present in ``tracks`` (small: read whole), adding their
    paths to ``paths``."""
    truth: dict[str, pd.DataFrame] = {}
    for spec in (TRUTH_ACTIONS, TRUTH_GAPS):
        tp = tracks / f"{spec.name}.parquet"
        if tp.exists():
            paths[spec.name] = tp
            truth[spec.name] = read_table(tp, spec)
    return truth


def plan_tasks(tracks: Path, params: FeatureParams
               ) -> tuple[list[FileTask], dict[str, Path], dict[str, pd.DataFrame]]:
    """One :class:`FileTask` per session (session_id order), the input paths by table name
    and the truth tables. Checks every table's schema and session ids first."""
    paths = _input_paths(tracks)
    sess = read_table(paths["sessions"], SESSIONS)
    check_sessions(sess, paths["sessions"])
    known = set(sess["session_id"])
    columns = {name: tuple(_used_columns(paths[name], spec))
               for name, spec in _INPUT_SPECS.items()}
    counts = {name: session_counts(paths[name], spec, known)
              for name, spec in _INPUT_SPECS.items()}
    truth = _read_truth(tracks, paths)
    by_truth = {name: dict(tuple(df.groupby("session_id", sort=True)))
                for name, df in truth.items()}
    tasks = []
    for row in sess.sort_values("session_id").to_dict("records"):
        sid = row["session_id"]
        rows = {name: SessionRows(str(paths[name]), columns[name], counts[name][sid])
                for name in _INPUT_SPECS if sid in counts[name]}
        t = {name: by_truth[name].get(sid, truth[name].iloc[0:0]) for name in truth}
        tasks.append(FileTask({str(k): v for k, v in row.items()}, rows, t, params))
    return tasks, paths, truth


def _run_tasks(tasks: list[FileTask], truth: dict[str, pd.DataFrame], pool: TaskPool,
               on_done: Callable[[int], None] | None = None
               ) -> tuple[dict[str, pa.Table | pd.DataFrame], dict[str, Any]]:
    """Run the session tasks on ``pool``: the output tables (Arrow, session order; an empty
    DataFrame for a table without rows) and the report."""
    with pool:
        outs = pool.map(process_file_task, tasks, on_done=on_done,
                        costs=[float(sum(r.n_rows for r in t.rows.values())) for t in tasks])
    for o in outs:
        if o.error is not None:
            raise o.error
    tables: dict[str, pa.Table | pd.DataFrame] = {}
    for name, spec in _OUTPUT_SPECS.items():
        parts = [o.tables[name] for o in outs if o.tables.get(name) is not None]
        tables[name] = (pa.concat_tables(parts, promote_options="permissive")
                        if parts else empty(spec))
    report = _report([o.report for o in outs])
    if truth:
        report["truth_check"] = _truth_check(outs, truth, len(tables["gaps"]))
    return tables, report


def _truth_check(outs: list[SessionTables], truth: dict[str, pd.DataFrame],
                 n_gaps: int) -> dict[str, Any]:
    """Agreement of the sessions' labels and gaps with the simulator truth."""
    labels = (add_label_counts([o.labels for o in outs if o.labels is not None])
              if "truth_actions" in truth else None)
    pairs = None
    if "truth_gaps" in truth:
        found = [o.pairs for o in outs if o.pairs is not None and len(o.pairs)]
        pairs = (pd.concat(found, ignore_index=True) if found
                 else match_gaps(empty(GAPS), truth["truth_gaps"].iloc[0:0]))
    return truth_block(labels, pairs, len(truth["truth_gaps"]) if "truth_gaps" in truth else 0,
                       n_gaps)


def _report(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    keys = [k for k, v in (sessions[0].items() if sessions else []) if isinstance(v, int)
            and not isinstance(v, bool)]
    return {
        "protocol": {
            "gap_start": "vehicle sample at which its x first reaches the pedestrian's x",
            "evaluated": "pedestrian in wait, or in approach with |x| < decision_zone_m",
            "zone_entry": "a gap whose start was not evaluated is evaluated at the first entry "
                          "into those states while it runs (evaluated_at = zone_entry): from "
                          "outside the zone, or before the pedestrian's first crossing",
            "features": "Table II at the evaluation instant from samples at or before it "
                        "(docs/features.md)",
        },
        "sessions": sessions,
        "totals": {k: int(sum(s[k] for s in sessions)) for k in keys},
        "sessions_without_gaze": [s["session_id"] for s in sessions if s["gaze_missing"]],
        # listed in sessions.parquet without rows in pedestrians / vehicles.parquet: no
        # crossing or gap can come from them (said, not left to be noticed by their absence)
        "sessions_without_pedestrians": [s["session_id"] for s in sessions
                                         if not s["pedestrian_samples"]],
        "sessions_without_vehicles": [s["session_id"] for s in sessions
                                      if not s["vehicle_samples"]],
        # speeds no person walks at (times in milliseconds?): said once per session
        "unit_warnings": {s["session_id"]: s["unit_warning"] for s in sessions
                          if s.get("unit_warning")},
        "truth_check": None,
    }


def _write_output(data: pd.DataFrame | pa.Table, spec: TableSpec, path: Path) -> None:
    """Validate (DataFrames) and write one output table atomically, deterministically, with
    only its string columns dictionary-encoded (see :func:`dictionary_columns`)."""
    table = validate_arrow(data, spec, path) if isinstance(data, pd.DataFrame) else data
    if not spec.open and not table.schema.equals(spec.schema):
        table = validate_arrow(table.to_pandas(), spec, path)
    # one chunk per column: Parquet page boundaries can follow chunk boundaries, and the
    # bytes must not depend on how many sessions (tasks) made the table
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
    check_out(out_dir, "features", inputs=[Path(tracks_dir)])
    read = fingerprint(sorted(Path(tracks_dir).glob("*.parquet")))  # the versions read
    tasks, paths, truth = plan_tasks(Path(tracks_dir), params)
    if on_start:
        on_start(len(tasks))
    out, report = _run_tasks(tasks, truth, TaskPool(workers, dask_address), on_done)
    files = ["actions.parquet", "gaps.parquet", "crossings.parquet", "features_report.json",
             "params.json"]
    with atomic_outputs(out_dir, "features") as stage:
        jobs = [(out[name], spec, stage / f"{name}.parquet")
                for name, spec in _OUTPUT_SPECS.items()]
        if workers > 1:  # Parquet encoding releases the GIL: one thread per table
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(lambda job: _write_output(*job), jobs))
        else:
            for job in jobs:
                _write_output(*job)
        declared = {f.name for f in dataclasses.fields(FeaturesReport)} - {"extra"}
        FeaturesReport(**{k: v for k, v in report.items() if k in declared},
                       extra={k: v for k, v in report.items() if k not in declared}).save(stage)
        write_json(stage / "params.json", {
            "stage": "features",
            "params": params.to_dict(),
            "inputs": {name: {"file": p.name, "sha256": file_sha256(p)}
                       for name, p in sorted(paths.items())},
            "versions": library_versions(),
        })
        check_unchanged(read)  # the hashes name the versions the tables came from
    return FeaturesResult(Path(out_dir), report, files)
