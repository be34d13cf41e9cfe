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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pedcli.errors import InputError, SchemaError
from pedcli.features.crossings import pedestrian_crossings
from pedcli.features.gaps import Gaze, Vehicles, passing_events, pedestrian_gaps
from pedcli.features.guards import code_names
from pedcli.features.params import FeatureParams
from pedcli.features.track import build_track
from pedcli.features.truth import truth_check
from pedcli.io.atomic import atomic_outputs
from pedcli.io.jsonio import write_json
from pedcli.io.parquet import find_table, read_table, write_table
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
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    missing = [c for c in spec.required if c not in schema.names]
    if missing:
        raise SchemaError(f"{spec.name} table: missing column(s) {', '.join(missing)}; "
                          f"expected {', '.join(spec.columns)}", path)
    cols = [c for c in used if c in schema.names]
    try:
        table = pq.read_table(path, columns=cols)
    except (OSError, pa.ArrowException) as exc:
        raise SchemaError(f"cannot read the {spec.name} table: {exc}", path) from exc
    arrays = {}
    for name in cols:
        field = spec.schema.field(name)
        col = table.column(name)
        try:
            col = col.cast(field.type) if col.type != field.type else col
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
            raise SchemaError(f"{spec.name} table: column {name}: {exc}", path) from exc
        if not field.nullable and col.null_count:
            raise SchemaError(f"{spec.name} table: column {name} has {col.null_count} empty "
                              "value(s); expected none", path)
        if pa.types.is_floating(field.type) and not field.nullable:
            nan = pc.sum(pc.is_nan(col).cast(pa.int64())).as_py() or 0
            if nan:
                raise SchemaError(f"{spec.name} table: column {name} has {nan} NaN value(s); "
                                  "expected finite numbers", path)
        arrays[name] = col
    return pa.table(arrays).to_pandas()


def _read_inputs(tracks: Path) -> tuple[dict[str, pd.DataFrame], dict[str, Path]]:
    if not tracks.exists():
        raise InputError("no such tracks folder; expected the output of `pedcli ingest`", tracks)
    if not tracks.is_dir():
        raise InputError("expected a folder holding the ingest tables", tracks)
    paths = {spec.name: find_table(tracks, spec) for spec in (PEDESTRIANS, VEHICLES, GAZE,
                                                               SESSIONS)}
    tables = {name: read_checked(path, spec) for (name, path), spec in zip(
        paths.items(), (PEDESTRIANS, VEHICLES, GAZE, SESSIONS), strict=True)}
    for spec in (TRUTH_ACTIONS, TRUTH_GAPS):
        p = tracks / f"{spec.name}.parquet"
        if p.exists():
            paths[spec.name] = p
            tables[spec.name] = read_table(p, spec)
    sess = tables["sessions"]
    dup = sess["session_id"][sess["session_id"].duplicated()]
    if len(dup):
        raise SchemaError(f"sessions table: session_id {dup.iloc[0]!r} appears twice",
                          paths["sessions"])
    known = set(sess["session_id"])
    for name in ("pedestrians", "vehicles", "gaze"):
        unknown = sorted(set(pd.unique(tables[name]["session_id"]).tolist()) - known)
        if unknown:
            raise SchemaError(f"{name} table: session_id {unknown[0]!r} is not in the sessions "
                              "table", paths[name])
    bad = sess[(sess["lanes"] < 1) | ~(sess["lane_width_m"] > 0) | ~(sess["decision_zone_m"] >= 0)]
    if len(bad):
        raise SchemaError(f"sessions table: session {bad['session_id'].iloc[0]!r} has an "
                          "impossible road (lanes >= 1, lane_width_m > 0, decision_zone_m >= 0)",
                          paths["sessions"])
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
    sessions = [o.report for o in outs]
    keys = [k for k, v in (sessions[0].items() if sessions else []) if isinstance(v, int)
            and not isinstance(v, bool)]
    report: dict[str, Any] = {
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
    tables, paths = _read_inputs(tracks)
    if on_start:
        on_start(len(tables["sessions"]))
    out, report = extract(tables, params, workers, dask_address, on_done)
    files = ["actions.parquet", "gaps.parquet", "crossings.parquet", "features_report.json",
             "params.json"]
    with atomic_outputs(out_dir) as stage:
        write_table(out["actions"], ACTIONS_TABLE, stage / "actions.parquet")
        write_table(out["gaps"], GAPS, stage / "gaps.parquet")
        write_table(out["crossings"], CROSSINGS, stage / "crossings.parquet")
        write_json(stage / "features_report.json", report)
        write_json(stage / "params.json", {
            "stage": "features",
            "params": params.to_dict(),
            "inputs": {name: {"file": p.name, "sha256": file_sha256(p)}
                       for name, p in sorted(paths.items())},
            "versions": library_versions(),
        })
    return FeaturesResult(Path(out_dir), report, files)
