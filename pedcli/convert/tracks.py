"""`pedcli convert tracks SPEC.yaml --out LOGS`: any CSV trajectory dataset -> CSV sessions.

The spec (YAML, validated against ``pedcli/data/convert_tracks_spec.schema.json``; written
up in docs/convert-tracks.md) lists sessions; each session has sources (CSV files, given by
glob patterns, one file per clip or one per agent) and a scene. Per source: which columns
hold time (seconds) or frame (with ``fps``), id, x, y and optionally speed and heading; whether
its rows are pedestrians, vehicles, or either by a label column; a unit scale (x, y and speed
times ``unit_scale`` are metres and m/s). Vehicles without a speed column get the speed of
their positions (central differences). The scene is either given (crosswalk centre, road
heading, lanes and lane width, crosswalk width) or, where there are no kerbs, the road is the
vehicles' path (``road_from_vehicles``: the principal axis of all vehicle samples, with a
stated width; its direction that of the vehicles' travel; the crosswalk centre where the
pedestrians cross it unless given).

Output per session ``LOGS/<id>/{scene.json, pedestrian.csv, vehicles.csv}`` and
``LOGS/convert_report.json``; written atomically, nothing when any input is bad.
"""

from __future__ import annotations

import glob
import json
import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from pedcli.convert.cells import number_column
from pedcli.convert.geometry import axis_crossings_x
from pedcli.errors import InputError, PedcliWarning, SceneError, SchemaError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.csv_reader import damage_note
from pedcli.io.files import check_regular, read_text
from pedcli.io.jsonio import write_json
from pedcli.io.log_writer import SessionLog, write_csv_session
from pedcli.io.motion import (
    SPEED_RATIO,
    UNIT_HINT,
    agent_problem,
    moving_speeds,
    speed_column_outliers,
    speed_column_ratio,
    speed_outlier_message,
    unit_problem,
)
from pedcli.io.outdir import check_out
from pedcli.io.yamlio import load_yaml
from pedcli.plausible import LIMITS
from pedcli.scene import Scene, parse_scene

SCHEMA_RESOURCE = "convert_tracks_spec.schema.json"
DEFAULT_CONDITION = "unknown"
COLUMN_KEYS = ("id", "x", "y", "time", "frame", "speed", "heading", "label")
SCENE_KEYS = ("crosswalk_centre_m", "road_heading_rad", "lanes", "lane_width_m")


def _schema() -> dict[str, Any]:
    text = (resources.files("pedcli") / "data" / SCHEMA_RESOURCE).read_text(encoding="utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


def _key_path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def load_spec(path: str | Path) -> dict[str, Any]:
    """Read and validate a spec; :class:`InputError` naming the key on the first problem."""
    import jsonschema

    p = Path(path)
    check_regular(p)
    if not p.is_file():
        raise InputError("no such spec file", p)
    try:
        spec = load_yaml(read_text(p))
    except RecursionError:
        raise InputError("not a readable YAML spec: nested too deeply", p) from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise InputError(f"{where}not a readable YAML spec: "
                         f"{getattr(exc, 'problem', None) or str(exc).splitlines()[0]}",
                         p) from None
    if not isinstance(spec, dict):
        raise InputError("expected a mapping with a 'sessions' list at the top level", p)
    validator = jsonschema.Draft202012Validator(_schema())
    err = jsonschema.exceptions.best_match(validator.iter_errors(spec))
    if err is not None:
        key = _key_path(err.absolute_path)
        if err.validator == "additionalProperties":
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            raise InputError(f"{key}: unknown key(s) {', '.join(map(repr, extra))}", p)
        raise InputError(f"{key}: {err.message}", p)
    for i, sess in enumerate(spec["sessions"]):
        for j, src in enumerate(sess["sources"]):
            _check_source(spec, src, f"sessions[{i}].sources[{j}]", p)
        _check_scene(_scene_config(spec, sess), f"sessions[{i}].scene", p)
    return spec


def _columns(spec: dict[str, Any], src: dict[str, Any]) -> dict[str, str]:
    return {**spec.get("columns", {}), **src.get("columns", {})}


def _check_source(spec: dict[str, Any], src: dict[str, Any], key: str, p: Path) -> None:
    cols = _columns(spec, src)
    for need in ("x", "y"):
        if need not in cols:
            raise InputError(f"{key}.columns.{need}: missing (the column holding {need})", p)
    if "time" not in cols and "frame" not in cols:
        raise InputError(f"{key}.columns: give 'time' (seconds) or 'frame' (with fps)", p)
    if "time" not in cols and "fps" not in src and "fps" not in spec:
        raise InputError(f"{key}.fps: missing (frames need a frame rate)", p)
    if src.get("id_from", "column") == "column" and "id" not in cols:
        raise InputError(f"{key}.columns.id: missing (or id_from: file for a file per agent)",
                         p)
    if isinstance(src["agent"], dict) and "label" not in cols:
        raise InputError(f"{key}.columns.label: missing (agent types are given by label)", p)


def _scene_config(spec: dict[str, Any], sess: dict[str, Any]) -> dict[str, Any]:
    return {**spec.get("scene", {}), **sess.get("scene", {})}


def _check_scene(cfg: dict[str, Any], key: str, p: Path) -> None:
    if "crosswalk_width_m" not in cfg:
        raise InputError(f"{key}.crosswalk_width_m: missing", p)
    if "road_from_vehicles" in cfg:
        return
    for k in SCENE_KEYS:
        if k not in cfg:
            raise InputError(f"{key}.{k}: missing (or road_from_vehicles with a width_m)", p)


@dataclass
class Agents:
    """One session's samples: ``t_s, id, x, y`` (+ ``speed`` for vehicles), metres."""

    pedestrians: pd.DataFrame
    vehicles: pd.DataFrame
    negative_speeds: int = 0
    time_offset_s: float = 0.0


def _read_file(path: Path, cols: dict[str, str], need: list[str]) -> pd.DataFrame:
    check_regular(path)
    try:
        raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise SchemaError("empty file; expected a header row", path) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise SchemaError(f"not a readable CSV file: {exc}", path) from exc
    missing = [cols[k] for k in need if cols[k] not in raw.columns]
    if missing:
        raise SchemaError(f"missing column(s) {', '.join(missing)}; found "
                          f"{','.join(map(str, raw.columns))}", path)
    return raw


def _source_rows(spec: dict[str, Any], src: dict[str, Any], root: Path,
                 key: str, spec_path: Path) -> list[tuple[str, pd.DataFrame]]:
    """(agent kind, rows ``t_s, id, x, y, speed?``) of one source's files."""
    cols = _columns(spec, src)
    fps = src.get("fps", spec.get("fps"))
    scale = float(src.get("unit_scale", spec.get("unit_scale", 1.0)))
    for name, value in (("fps", fps), ("unit_scale", scale)):
        # YAML's .nan and .inf pass the schema's "greater than 0"
        if value is not None and not math.isfinite(float(value)):
            raise InputError(f"{key}: {name} must be a finite number, found {value}", spec_path)
    patterns = [src["files"]] if isinstance(src["files"], str) else src["files"]
    files: list[Path] = []
    for pat in patterns:
        hits = sorted(Path(h) for h in glob.glob(str(root / pat)))
        if not hits:
            raise InputError(f"{key}.files: {pat!r} matches no file under {root}", spec_path)
        files += hits
    by_label = isinstance(src["agent"], dict)
    need: list[str] = [k for k in ("x", "y", "time" if "time" in cols else "frame", "speed",
                                   "label") if k in cols and (k != "label" or by_label)]
    if src.get("id_from", "column") == "column":
        need.append("id")
    out: list[tuple[str, pd.DataFrame]] = []
    excluded = {str(v) for v in src.get("exclude_ids", [])}
    seen_ids: set[str] = set()
    for f in files:
        raw = _read_file(f, cols, need)
        t = (number_column(raw, cols["time"], f) if "time" in cols
             else number_column(raw, cols["frame"], f) / float(fps or 1.0))
        if src.get("id_from") == "file":
            ids = np.full(len(raw), f.stem, dtype=object)
        else:
            text = raw[cols["id"]].str.strip()
            if (text == "").any():
                i = int(np.argmax((text == "").to_numpy()))
                raise SchemaError(f"line {i + 2}, column {cols['id']}: no id "
                                  f"({int((text == '').sum())} such cell(s))", f)
            ids = text.to_numpy(dtype=object)
        df = pd.DataFrame({"t_s": t, "id": ids,
                           "x": number_column(raw, cols["x"], f) * scale,
                           "y": number_column(raw, cols["y"], f) * scale,
                           "file": str(f)})
        if "speed" in cols:
            df["speed"] = number_column(raw, cols["speed"], f) * scale
        kinds = _kinds(src["agent"], raw, cols, f)
        if isinstance(src["agent"], dict):
            _one_kind_per_id(df["id"], kinds, raw[cols["label"]], cols["label"], f)
        note = damage_note(f)  # a file cut inside its last line still parses: said once read
        if note:
            warnings.warn(PedcliWarning(f"{f}: {note}"), stacklevel=2)
        seen_ids.update(df["id"].astype(str).unique().tolist())
        kinds = np.where(df["id"].astype(str).isin(excluded), "ignore", kinds)
        for kind in ("pedestrian", "vehicle"):
            part = df[kinds == kind]
            if len(part):
                out.append((kind, part))
    absent = sorted(excluded - seen_ids, key=_id_key)
    if absent:  # a typo, or ids written otherwise ("3.0"): the agents meant would stay in
        there = ", ".join(sorted(seen_ids, key=_id_key)[:8]) + (", ..." if len(seen_ids) > 8
                                                                 else "")
        names = ", ".join(f.name for f in files[:4]) + (", ..." if len(files) > 4 else "")
        raise InputError(f"{key}.exclude_ids: {', '.join(absent)} "
                         f"{'matches' if len(absent) == 1 else 'match'} no id of its files "
                         f"({names}; ids there: {there}); the agents meant would be kept",
                         spec_path)
    return out


def _id_key(text: str) -> tuple[int, float, str]:
    """Ids in order: numbers by value, then text."""
    try:
        return (0, float(text), text)
    except ValueError:
        return (1, 0.0, text)


def _one_kind_per_id(ids: pd.Series, kinds: np.ndarray, labels: pd.Series, column: str,
                     path: Path) -> None:
    """An id whose rows carry labels of two kinds (a tracker's class flickering between
    ``ped`` and ``bike``): split into two agents, or partly ignored, it would change the
    data without a word, so it is refused naming both lines."""
    frame = pd.DataFrame({"id": ids.astype(str).to_numpy(), "kind": kinds})
    mixed = frame.groupby("id", sort=False)["kind"].nunique()
    mixed = mixed[mixed > 1]
    if mixed.empty:
        return
    first = str(mixed.index[0])
    rows = np.flatnonzero((frame["id"] == first).to_numpy())
    k0 = kinds[rows[0]]
    other = rows[kinds[rows] != k0][0]
    raise SchemaError(
        f"line {other + 2}, column {column}: id {first} is labelled {labels.iloc[other].strip()!r} "
        f"({kinds[other]}) here and {labels.iloc[rows[0]].strip()!r} ({k0}) on line "
        f"{rows[0] + 2} ({len(mixed)} id(s) with labels of more than one kind); an agent has "
        "one kind: give each of its rows the same label", path)


def _kinds(agent: Any, raw: pd.DataFrame, cols: dict[str, str], path: Path) -> np.ndarray:
    """Agent kind per row: the source's, or by the label column."""
    if isinstance(agent, str):
        return np.full(len(raw), agent, dtype=object)
    labels = raw[cols["label"]].str.strip()
    ped = {str(v) for v in agent["pedestrian"]}
    veh = {str(v) for v in agent["vehicle"]}
    ign = {str(v) for v in agent.get("ignore", [])}
    unknown = ~labels.isin(ped | veh | ign)
    if unknown.any():
        i = int(np.argmax(unknown.to_numpy()))
        raise SchemaError(f"line {i + 2}, column {cols['label']}: label {labels.iloc[i]!r} is "
                          f"listed neither as pedestrian nor as vehicle (nor ignore)", path)
    return np.where(labels.isin(ped), "pedestrian",
                    np.where(labels.isin(veh), "vehicle", "ignore")).astype(object)


def _sorted(df: pd.DataFrame) -> pd.DataFrame:
    """By time, then the id as read (numerically when every one is a number)."""
    num = pd.to_numeric(df["sort_id"], errors="coerce")
    key = num if num.notna().all() else df["sort_id"].astype(str)
    return (df.assign(sort_id=key.to_numpy()).sort_values(["t_s", "sort_id"], kind="stable")
            .drop(columns="sort_id").reset_index(drop=True))


def _positions_speed(v: pd.DataFrame) -> np.ndarray:
    """Speed (m/s) of each vehicle sample from its positions (central differences)."""
    out = np.zeros(len(v))
    for _, g in v.groupby("id", sort=False):
        g = g.sort_values("t_s", kind="stable")
        if len(g) < 2:
            continue
        t = g["t_s"].to_numpy()
        with np.errstate(all="ignore"):  # checked below: non-finite speeds are refused
            vx = np.gradient(g["x"].to_numpy(), t)
            vy = np.gradient(g["y"].to_numpy(), t)
            out[v.index.get_indexer(g.index)] = np.hypot(vx, vy)
    return out


def read_session(spec: dict[str, Any], sess: dict[str, Any], root: Path,
                 key: str, spec_path: Path) -> Agents:
    """All samples of one session, pedestrians and vehicles apart."""
    peds: list[pd.DataFrame] = []
    vehs: list[pd.DataFrame] = []
    for j, src in enumerate(sess["sources"]):
        for kind, df in _source_rows(spec, src, root, f"{key}.sources[{j}]", spec_path):
            df = df.assign(sort_id=df["id"], id=src.get("id_prefix", "") + df["id"].astype(str))
            (peds if kind == "pedestrian" else vehs).append(df)
    if not peds:
        names = ", ".join(p.name for p in _input_files({"sessions": [sess]}, root))
        raise InputError(f"{key}: no pedestrian samples in its sources ({names})", spec_path)
    ped = _sorted(pd.concat(peds, ignore_index=True))
    veh = (_sorted(pd.concat(vehs, ignore_index=True)) if vehs
           else pd.DataFrame({"t_s": [], "id": [], "x": [], "y": [], "file": []}))
    for kind, df in (("pedestrian", ped), ("vehicle", veh)):
        _warn_ids_in_several_files(df, kind, key, spec_path)
        _warn_long_absences(df, kind, key, spec_path)
        dup = df.duplicated(["id", "t_s"])
        if dup.any():  # a speed from them divides by zero; a track goes back and forth
            i = int(np.argmax(dup.to_numpy()))
            raise InputError(f"{key}: {kind} {df['id'].iloc[i]} has two samples at t = "
                             f"{df['t_s'].iloc[i]} s ({int(dup.sum())} duplicate(s); session "
                             f"of {spec_path})", df["file"].iloc[i])
    offset = _time_offset(ped, veh, key, spec_path)
    if offset:
        ped["t_s"] -= offset
        veh["t_s"] -= offset
    est = pd.Series(_positions_speed(veh), index=veh.index)
    veh["speed_given"] = veh["speed"] if "speed" in veh.columns else np.nan
    if "speed" not in veh.columns or veh["speed"].isna().any():
        # a source without a speed column: the speed of the positions
        veh["speed"] = veh["speed"].fillna(est) if "speed" in veh.columns else est
    negative = int((veh["speed"] < 0).sum())
    veh["speed"] = veh["speed"].clip(lower=0.0)
    return Agents(ped, veh, negative, offset)


def _warn_ids_in_several_files(df: pd.DataFrame, kind: str, key: str,
                               spec_path: Path) -> None:
    """An id found in more than one file of a session is read as one agent: right for a
    recording split into parts, wrong for files that each number their agents from 1 (one
    file per scene or clip); said, since nothing else would tell."""
    if df.empty:
        return
    files = df.groupby("id", sort=False)["file"].unique()
    shared = files[files.map(len) > 1]
    if shared.empty:
        return
    ids = sorted(map(str, shared.index), key=_id_key)
    names = sorted({Path(f).name for fs in shared for f in fs})
    warnings.warn(PedcliWarning(
        f"{spec_path}: {key}: {kind} id(s) {', '.join(ids[:8])}{', ...' if len(ids) > 8 else ''}"
        f" appear in more than one file ({', '.join(names[:4])}"
        f"{', ...' if len(names) > 4 else ''}): each read as one {kind}; if the files number "
        "their agents apart, give each file its own source with an id_prefix"), stacklevel=2)


ABSENT_S = 5.0  # an id not seen this long inside one file may be a tracker's reused id


def _warn_long_absences(df: pd.DataFrame, kind: str, key: str, spec_path: Path) -> None:
    """An id of one file not seen for :data:`ABSENT_S` or longer, then seen again, is read
    as one agent: right for a person the tracker lost behind a bus, wrong for a tracker
    that gives a lost id to a new agent (16.7 s later, at a walking pace from where the
    first one left: nothing in the file tells the two apart); said, so that it is checked."""
    if len(df) < 2:
        return
    d = df.sort_values(["file", "id", "t_s"], kind="stable")
    same = (d["file"].to_numpy() == np.roll(d["file"].to_numpy(), 1)) & (
        d["id"].to_numpy() == np.roll(d["id"].to_numpy(), 1))
    same[0] = False
    t = d["t_s"].to_numpy(np.float64)
    gap = np.where(same, t - np.roll(t, 1), 0.0)
    long = np.flatnonzero(gap >= ABSENT_S)
    if not len(long):
        return
    ids = list(dict.fromkeys(str(d["id"].iloc[i]) for i in long))
    worst = int(long[np.argmax(gap[long])])
    before, after = d.iloc[worst - 1], d.iloc[worst]
    moved = float(np.hypot(after["x"] - before["x"], after["y"] - before["y"]))
    warnings.warn(PedcliWarning(
        f"{spec_path}: {key}: {kind} id(s) {', '.join(ids[:8])}{', ...' if len(ids) > 8 else ''}"
        f" are not seen for {ABSENT_S:g} s or longer inside one file, then seen again "
        f"({kind} {after['id']} of {Path(str(after['file'])).name}: not seen from t = "
        f"{before['t_s']:.3f} s to {after['t_s']:.3f} s, then {moved:.1f} m away): each read "
        f"as one {kind}; if the tracker gives a lost id to a new agent, give the later rows "
        "other ids"), stacklevel=2)


def _time_offset(ped: pd.DataFrame, veh: pd.DataFrame, key: str, spec_path: Path) -> float:
    """The whole seconds to take off a session's times that lie beyond pedcli's session
    times (``|t| <= LIMITS["t_s"]``: e.g. Unix time stamps) but span less: the session then
    starts at its first sample, with a warning; 0 otherwise."""
    t = np.concatenate([ped["t_s"].to_numpy(np.float64), veh["t_s"].to_numpy(np.float64)])
    limit = LIMITS["t_s"]
    if not len(t) or float(np.max(np.abs(t))) <= limit:
        return 0.0
    lo, hi = float(t.min()), float(t.max())
    first = ped["file"].iloc[int(np.argmin(ped["t_s"].to_numpy()))]
    if hi - lo > limit:
        # named: the file of the time farthest from the session's median (the odd one out)
        files = np.concatenate([ped["file"].to_numpy(object), veh["file"].to_numpy(object)])
        odd = files[int(np.argmax(np.abs(t - np.median(t))))]
        raise SchemaError(f"{key}: times span {lo:.6g} .. {hi:.6g} s, more than a session "
                          f"holds ({limit:g} s): times in other units than seconds? (session "
                          f"of {spec_path})", odd)
    offset = float(math.floor(lo))
    when = ""
    for scale, unit in ((1.0, ""), (1e3, " in milliseconds"), (1e6, " in microseconds")):
        if 1e8 < lo / scale < 4.2e9:  # a plausible Unix time stamp: say which date
            import datetime as dt
            day = dt.datetime.fromtimestamp(lo / scale, dt.UTC)
            when = f" (Unix time{unit}: {day:%Y-%m-%d %H:%M} UTC?)"
            break
    warnings.warn(PedcliWarning(
        f"{first}: {key}: times start at {lo:.6f} s{when}, beyond pedcli's session times "
        f"(|t| <= {limit:g} s): written as seconds since {offset:.0f} "
        "(time_offset_s in convert_report.json)"), stacklevel=2)
    return offset


def _check_units(agents: Agents, key: str, spec_path: Path) -> None:
    """Per track file: people moving faster than anyone runs (error) or slower than anyone
    walks (warning), vehicles beyond any road speed, a speed column that is not the speed
    of the positions (pedcli.io.motion)."""
    hint = f"{UNIT_HINT} (check unit_scale and fps of {spec_path})"
    veh = agents.vehicles
    for kind, df in (("pedestrian", agents.pedestrians), ("vehicle", veh)):
        for f, part in df.groupby("file", sort=True):
            speeds = moving_speeds(part["t_s"].to_numpy(), part["id"].to_numpy(dtype=object),
                                   part["x"].to_numpy(), part["y"].to_numpy())
            found = unit_problem(kind, speeds)
            if found is None:  # every agent, not only the median one (pedcli.io.motion)
                one = agent_problem(kind, speeds, list(pd.unique(part["id"])))
                found = None if one is None else ("error", one)
            if found is None:
                continue
            level, what = found
            if level == "error":
                raise SchemaError(f"{key}: {what}: {hint}", str(f))
            warnings.warn(PedcliWarning(f"{f}: {key}: {what}: {hint}"), stacklevel=2)
    if "speed_given" in veh.columns:
        given = veh["speed_given"].notna()
        for f, part in veh[given].groupby("file", sort=True):
            ratio = speed_column_ratio(part["t_s"].to_numpy(),
                                       part["id"].to_numpy(dtype=object),
                                       part["x"].to_numpy(), part["y"].to_numpy(),
                                       part["speed_given"].to_numpy())
            if ratio is not None and not 1 / SPEED_RATIO <= ratio <= SPEED_RATIO:
                raise SchemaError(f"{key}: the speed column is {ratio:.3g} times the speed of "
                                  "the positions (median over moving samples; km/h read as "
                                  f"m/s give 3.6, mph 2.24): speed in other units than "
                                  f"position units per second? (session of {spec_path})", str(f))
            odd = speed_column_outliers(part["t_s"].to_numpy(),
                                        part["id"].to_numpy(dtype=object),
                                        part["x"].to_numpy(), part["y"].to_numpy(),
                                        part["speed_given"].to_numpy(),
                                        list(pd.unique(part["id"])))
            if odd is not None:
                raise SchemaError(f"{key}: {speed_outlier_message(*odd)} (session of "
                                  f"{spec_path})", str(f))


def road_from_vehicles(vehicles: pd.DataFrame) -> tuple[tuple[float, float], float]:
    """The vehicles' path: a point on it and its heading (rad) in their direction of travel.

    The principal axis of all vehicle samples through their mean; the heading points the way
    the vehicles' displacement along the axis adds up to (first sample to last, per vehicle).
    """
    xy = vehicles[["x", "y"]].to_numpy(np.float64)
    centre = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    axis = vt[0]
    travel = 0.0
    for _, g in vehicles.groupby("id", sort=False):
        d = g[["x", "y"]].to_numpy()[-1] - g[["x", "y"]].to_numpy()[0]
        travel += float(d @ axis)
    if travel < 0:
        axis = -axis
    return (float(centre[0]), float(centre[1])), math.atan2(axis[1], axis[0])


def _crossing_centre(peds: pd.DataFrame, point: tuple[float, float], heading: float,
                     ) -> float | None:
    """Median along-road position (m from ``point``) where pedestrians cross the road axis."""
    xs = axis_crossings_x(peds, "id", point, heading)
    return float(np.median(xs)) if len(xs) else None


def build_scene(cfg: dict[str, Any], agents: Agents, ids: tuple[str, str, str],
                key: str, spec_path: Path) -> tuple[Scene, str]:
    """The session's :class:`Scene` and how it was found. ``ids``: session, participant, cond."""
    sid, pid, cond = ids
    lanes = int(cfg.get("lanes", 1))
    if "road_from_vehicles" in cfg:
        if agents.vehicles.empty:
            raise SceneError(f"{key}.road_from_vehicles: the session has no vehicle samples",
                             spec_path)
        point, heading = road_from_vehicles(agents.vehicles)
        heading = float(cfg.get("road_heading_rad", heading))
        width = float(cfg["road_from_vehicles"]["width_m"])
        lane_width = width / lanes
        if "crosswalk_centre_m" in cfg:
            cx, cy = (float(v) for v in cfg["crosswalk_centre_m"])
            how = "road axis from the vehicles' path; crosswalk centre given"
        else:
            along = _crossing_centre(agents.pedestrians, point, heading)
            if along is None:
                raise SceneError(f"{key}.scene: no pedestrian crosses the vehicles' path; give "
                                 "crosswalk_centre_m", spec_path)
            cx = point[0] + along * math.cos(heading)
            cy = point[1] + along * math.sin(heading)
            how = ("road axis from the vehicles' path; crosswalk centre where the pedestrians "
                   "cross it (median)")
    else:
        cx, cy = (float(v) for v in cfg["crosswalk_centre_m"])
        heading = float(cfg["road_heading_rad"])
        lane_width = float(cfg["lane_width_m"])
        how = "given"
    scene = Scene(session_id=sid, participant_id=pid, condition=cond, origin_x_m=cx,
                  origin_y_m=cy, road_heading_rad=heading,
                  crosswalk_width_m=float(cfg["crosswalk_width_m"]), lanes=lanes,
                  lane_width_m=lane_width, one_way=bool(cfg.get("one_way", True)),
                  decision_zone_m=float(cfg.get("decision_zone_m", 3.0)))
    try:  # the checks ingest applies to every scene: a NaN width, 10**21 lanes
        return parse_scene(scene.to_dict()), how
    except SceneError as exc:
        raise SceneError(f"{key}: {exc.message}", spec_path) from exc


def _check_near(agents: Agents, scene: Scene, key: str, spec_path: Path) -> None:
    """Every sample within pedcli.plausible's distance of the crosswalk centre: a wrong
    unit_scale (1e300, millimetres read as kilometres) would write samples ingest drops."""
    limit = LIMITS["x_m"]
    for kind, df in (("pedestrian", agents.pedestrians), ("vehicle", agents.vehicles)):
        if df.empty:
            continue
        d = np.hypot(df["x"].to_numpy(float) - scene.origin_x_m,
                     df["y"].to_numpy(float) - scene.origin_y_m)
        far = ~(d <= limit)
        if far.any():
            i = int(np.argmax(far))
            raise SchemaError(f"{key}: {int(far.sum())} {kind} sample(s) lie more than "
                              f"{limit:g} m from the crosswalk centre (first {kind} "
                              f"{df['id'].iloc[i]} at ({df['x'].iloc[i]:g}, "
                              f"{df['y'].iloc[i]:g}) m): check unit_scale and the scene of "
                              f"{spec_path}", df["file"].iloc[i] if "file" in df else spec_path)


def _input_files(spec: dict[str, Any], root: Path) -> list[Path]:
    """Every file the spec's sources match (``--out`` must not be or hold one)."""
    found: list[Path] = []
    for sess in spec["sessions"]:
        for src in sess["sources"]:
            pats = [src["files"]] if isinstance(src["files"], str) else src["files"]
            for pat in pats:
                found += [Path(h) for h in glob.glob(str(root / pat))]
    return sorted(set(found))


def _kept_labels(src: dict[str, Any]) -> set[str] | None:
    """The labels a by-label source keeps (as pedestrians or vehicles); None for a source
    of one kind (it keeps every row)."""
    agent = src["agent"]
    if not isinstance(agent, dict):
        return None
    return {str(v) for kind in ("pedestrian", "vehicle") for v in agent.get(kind, [])}


def _reads_twice(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two sources reading one file certainly read some of its rows both: one of
    them keeps every row (one kind, no ``exclude_ids``), or both select by label without
    ``exclude_ids`` and keep a label in common. (Sources told apart by ``exclude_ids`` may
    split a file's agents between them: not decided here.)"""
    def every_row(s: dict[str, Any]) -> bool:
        return _kept_labels(s) is None and not s.get("exclude_ids")
    if every_row(a) or every_row(b):
        return True
    la, lb = _kept_labels(a), _kept_labels(b)
    return (la is not None and lb is not None and not a.get("exclude_ids")
            and not b.get("exclude_ids") and bool(la & lb))


def _check_files_read_once(spec: dict[str, Any], root: Path, p: Path) -> None:
    """Refuse a file that two sources (of one session or of two) both read rows of: its
    agents would be written twice, as pedestrians and vehicles or in two sessions (a copy
    and paste in the spec; on main 01da8d8 converted without a word)."""
    readers: dict[Path, list[tuple[str, dict[str, Any]]]] = {}
    for i, sess in enumerate(spec["sessions"]):
        for j, src in enumerate(sess["sources"]):
            pats = [src["files"]] if isinstance(src["files"], str) else src["files"]
            hits = {Path(h).resolve() for pat in pats for h in glob.glob(str(root / pat))}
            for f in sorted(hits):
                for key, other in readers.get(f, []):
                    if _reads_twice(other, src):
                        raise InputError(
                            f"sessions[{i}].sources[{j}].files: {f.name} is also read by "
                            f"{key}: rows of it would be converted twice (as "
                            f"{_as(other)} there, as {_as(src)} here); give each file to "
                            "one source (agents by label, or by exclude_ids)", p)
                readers.setdefault(f, []).append((f"sessions[{i}].sources[{j}]", src))


def _as(src: dict[str, Any]) -> str:
    agent = src["agent"]
    return f"{agent}s" if isinstance(agent, str) else "agents by label"


def convert_tracks(spec_path: str | Path, out: str | Path) -> dict[str, Any]:
    """Convert the dataset described by ``spec_path`` into CSV sessions under ``out``.

    Returns the report written to ``out/convert_report.json``.
    """
    p = Path(spec_path)
    spec = load_spec(p)
    root = (p.parent / spec.get("root", ".")).resolve()
    if not root.is_dir():
        raise InputError(f"root: no such folder {root}", p)
    seen: set[str] = set()
    reports: list[dict[str, Any]] = []
    check_out(out, "convert tracks", inputs=[p, *_input_files(spec, root)])
    _check_files_read_once(spec, root, p)
    with atomic_outputs(out, "convert tracks") as stage:
        for i, sess in enumerate(spec["sessions"]):
            key = f"sessions[{i}]"
            sid = sess["id"]
            if sid in seen:
                raise InputError(f"{key}.id: session {sid!r} appears twice", p)
            seen.add(sid)
            agents = read_session(spec, sess, root, key, p)
            ids = (sid, sess.get("participant_id", sid),
                   sess.get("condition", spec.get("condition", DEFAULT_CONDITION)))
            scene, how = build_scene(_scene_config(spec, sess), agents, ids, f"{key}.scene", p)
            _check_near(agents, scene, key, p)
            _check_units(agents, key, p)
            log = SessionLog(scene=scene, pedestrians=pd.DataFrame({
                "t_s": agents.pedestrians["t_s"], "pedestrian_id": agents.pedestrians["id"],
                "x": agents.pedestrians["x"], "y": agents.pedestrians["y"]}),
                vehicles=pd.DataFrame({
                    "t_s": agents.vehicles["t_s"], "vehicle_id": agents.vehicles["id"],
                    "x": agents.vehicles["x"], "y": agents.vehicles["y"],
                    "speed_mps": agents.vehicles["speed"]}))
            write_csv_session(log, stage / sid)
            reports.append({
                "session_id": sid, "scene": scene.to_dict(), "scene_source": how,
                "pedestrians": int(agents.pedestrians["id"].nunique()),
                "pedestrian_samples": len(agents.pedestrians),
                "vehicles": int(agents.vehicles["id"].nunique()),
                "vehicle_samples": len(agents.vehicles),
                "negative_speeds_set_to_zero": agents.negative_speeds,
                "time_offset_s": agents.time_offset_s,
            })
        report = {"spec": str(p), "root": str(root), "converter": "pedcli convert tracks",
                  "sessions": reports}
        write_json(stage / "convert_report.json", report)
    return report
