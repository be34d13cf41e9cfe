"""Convert the DUT crosswalk drone clips into CSV sessions of the log contract.

Input layout (``../shared/data/dut/``), per clip ``intersection_NN``:

- ``intersection_NN_traj_ped_filtered.csv``: ``id,frame,label,x_est,y_est,vx_est,vy_est``
- ``intersection_NN_traj_veh_filtered.csv``: ``id,frame,label,x_est,y_est,psi_est,vel_est``
- ``intersection_NN_ratio_pixel2meter.txt``: pixels per metre of the background image
- ``intersection_NN_background_GSOC.png``: the top view

Output: one CSV session folder ``dut-NN`` per clip (``scene.json``, ``pedestrian.csv``,
``vehicles.csv``; no gaze: the clips have no eye tracker) and ``convert_report.json``.

- Time: ``t_s = frame / 23.98`` (the recording's frame rate).
- Positions: the dataset's metres (``x_est, y_est``) as the world frame. The dataset's
  velocities (``vx_est, vy_est``) are not written: its Kalman smoother may use later samples.
- Every pedestrian keeps its own id (``ped-<id>``); vehicles are ``veh-<id>`` with
  ``speed_mps = vel_est`` (tiny negative values of the smoother, at standstill, set to 0 and
  counted). ``lane`` is left empty: the road has no lane markings and cars drive where the
  crowd lets them.
- Parked cars (a track that moves less than :data:`PARKED_MAX_TRAVEL_M` with median speed
  below :data:`PARKED_MAX_SPEED_MPS`) are left out of ``vehicles.csv`` by default (they are
  static obstacles, not traffic; counted and listed in the report); ``keep_parked=True``
  keeps them.
- Cross-street cars (moving, but never inside the crosswalk band between the kerbs: they
  drive along the cross street of the intersection, 8-10 m from the crosswalk, and never
  open or close a gap at it) are left out too, listed in the report;
  ``keep_cross_street=True`` keeps them.
- Scene: the crosswalk geometry of the clip from its background image and its trajectories
  (:mod:`pedcli.convert.combine`; how it was found and how well the two agree are the
  report's ``geometry_source``), or given per clip (``geometry``, a YAML file). The road
  carries traffic both ways (``one_way`` false), but within each clip all cars that pass
  the crosswalk drive the same way; the crosswalk frame's x (``road_heading_rad``) points in
  that direction (docs/design.md: x positive in the direction of vehicle travel), so that
  "approaching" means x_vehicle < x_pedestrian as the later stages assume. Cars against
  that direction would be counted in the report
  (``geometry_check.vehicles_at_crosswalk.against_heading``; none in clips 01-10);
  ``participant_id`` is the clip (its pedestrians are anonymous), ``condition`` is ``hdv``.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pedcli.convert.cells import number_column
from pedcli.convert.combine import find_geometry, override_geometry, read_overrides
from pedcli.convert.geometry import (
    LANES,
    ClipGeometry,
    check_clip,
    check_ratio,
    read_grey,
    read_px_per_m,
    traffic_direction,
)
from pedcli.errors import InputError, PedcliError, PedcliWarning, SceneError, SchemaError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.csv_reader import damage_note
from pedcli.io.files import check_regular, walk
from pedcli.io.jsonio import write_json
from pedcli.io.log_writer import SessionLog, write_csv_session
from pedcli.io.outdir import check_out
from pedcli.plausible import LIMITS
from pedcli.scene import Scene

FPS = 23.98
PARKED_MAX_TRAVEL_M = 1.0
PARKED_MAX_SPEED_MPS = 0.2
DECISION_ZONE_M = 3.0
CONDITION = "hdv"

PED_COLUMNS = ("id", "frame", "x_est", "y_est")
VEH_COLUMNS = ("id", "frame", "x_est", "y_est", "vel_est")
_CLIP_RE = re.compile(r"^(intersection_\d+)_(traj_ped_filtered\.csv|traj_veh_filtered\.csv|"
                      r"ratio_pixel2meter\.txt|background_GSOC\.png)$")
_SUFFIXES = ("traj_ped_filtered.csv", "traj_veh_filtered.csv", "ratio_pixel2meter.txt",
             "background_GSOC.png")


@dataclass(frozen=True)
class ClipFiles:
    """The four files of one clip."""

    clip: str
    ped_csv: Path
    veh_csv: Path
    ratio_txt: Path
    background_png: Path

    @property
    def session_id(self) -> str:
        return "dut-" + self.clip.rsplit("_", 1)[1]


@dataclass
class ClipResult:
    """One converted clip: the session, its geometry and its conversion report."""

    files: ClipFiles
    log: SessionLog
    geometry: ClipGeometry
    left_out: pd.DataFrame  # vehicle_id, x, y, kind (parked | cross_street), dataset frame
    report: dict[str, Any] = field(default_factory=dict)


def find_clips(src: str | Path,
               incomplete: list[dict[str, Any]] | None = None) -> list[ClipFiles]:
    """The clips of a DUT folder, sorted by name; every clip must have all four files.

    With ``incomplete`` (a list), a clip missing a file is appended there (``clip``,
    ``session_id``, ``reason``) instead of raising.
    """
    root = Path(src)
    if not root.exists():
        raise InputError("no such folder", root)
    if not root.is_dir():
        raise InputError("expected the DUT folder holding intersection_NN_* files", root)
    names = sorted({m.group(1) for p in root.iterdir() if (m := _CLIP_RE.match(p.name))})
    if not names:
        raise InputError("no DUT clips found (expected files named "
                         "intersection_NN_traj_ped_filtered.csv and the like)", root)
    clips = []
    for name in names:
        paths = [root / f"{name}_{suffix}" for suffix in _SUFFIXES]
        missing = [p for p in paths if not p.is_file()]
        if missing and incomplete is None:
            raise InputError(f"clip {name} is incomplete: missing {missing[0].name}", missing[0])
        if missing:
            assert incomplete is not None
            incomplete.append({"clip": name, "session_id": "dut-" + name.rsplit("_", 1)[1],
                               "reason": f"{missing[0]}: clip {name} is incomplete: missing "
                                         f"{missing[0].name}"})
            continue
        clips.append(ClipFiles(name, *paths))
    return clips


_CLIP_ANY_CASE = re.compile(_CLIP_RE.pattern, re.IGNORECASE)
_ARCHIVES = (".zip", ".tar", ".tgz", ".tar.gz", ".tar.xz", ".tar.bz2", ".tar.zst", ".7z",
             ".rar")


def unread_clip_files(src: str | Path) -> str | None:
    """One warning naming what in the DUT folder ``src`` looks like clip files but is not
    read (``find_clips`` reads the folder's own files, named exactly ``intersection_NN_*``):
    a clip's files in a subfolder or named in other case (one entry per clip), archives. A
    clip left out without a word makes a smaller study that looks whole."""
    root = Path(src)
    clips: dict[tuple[Path, str], int] = {}
    found = []
    for f in walk(root)[1]:
        if f.parent == root and _CLIP_RE.match(f.name):
            continue
        m = _CLIP_ANY_CASE.match(f.name)
        if m:
            key = (f.parent, m.group(1))
            if key not in clips:
                where = f.parent.relative_to(root)
                why = ("in a subfolder: convert dut reads the DUT folder's own files"
                       if f.parent != root else "named in other case than intersection_NN_*")
                found.append((key, f"{(where / m.group(1)).as_posix()}_* ({why})"))
            clips[key] = clips.get(key, 0) + 1
        elif f.name.lower().endswith(_ARCHIVES):
            found.append(((f.parent, f.name), f"{f.relative_to(root).as_posix()} (an archive: "
                                               "convert dut does not open archives; unpack it)"))
    if not found:
        return None
    shown = [text.replace("_* (", f"_* ({clips[key]} file(s), ", 1) if key in clips else text
             for key, text in found]
    more = f"; and {len(shown) - 5} more" if len(shown) > 5 else ""
    return (f"{root}: {len(shown)} clip(s) or archive(s) found here look like DUT clips but "
            f"are not read: {'; '.join(shown[:5])}{more}")


# positions (m) and speeds (m/s) of the trajectory files: beyond these no crosswalk scene
_LIMITS = {**{c: (LIMITS["x_m"], "m") for c in ("x_est", "y_est")},
           **{c: (LIMITS["speed_mps"], "m/s") for c in ("vx_est", "vy_est", "vel_est")}}


def read_track_csv(path: Path, columns: tuple[str, ...], label: str | None = None
                   ) -> pd.DataFrame:
    """Read a DUT trajectory CSV, checking columns, numbers and (id, frame) uniqueness.

    Returns the ``columns`` as int64 (``id``, ``frame``) and float64 (the rest), sorted by
    frame and id, with ``attrs["damage_note"]`` the warning for a file that looks cut short
    (None). Raises :class:`SchemaError` naming the file, line and column. ``label``: the
    one value the file's ``label`` column may hold (``ped``, ``veh``), when it has one.
    """
    check_regular(path)
    note = damage_note(path) if Path(path).is_file() else None
    try:
        raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise SchemaError(f"empty file; expected a header {','.join(columns)}", path) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise SchemaError(f"not a readable CSV file: {exc}", path) from exc
    missing = [c for c in columns if c not in raw.columns]
    if missing:
        found = ",".join(map(str, raw.columns))
        if len(found) > 200:  # a header run into the data (line breaks lost): not a list
            found = f"{found[:200]}... ({len(raw.columns)} columns, {len(found)} characters)"
        raise SchemaError(f"missing column(s) {', '.join(missing)}; expected "
                          f"{','.join(columns)}, found {found}", path)
    if label is not None and "label" in raw.columns:
        _check_label(raw["label"], label, path)
    out = {}
    for col in columns:
        limit, unit = _LIMITS.get(col, (None, ""))
        vals = number_column(raw, col, path, limit, unit)
        if col in ("id", "frame"):
            # 2**53: beyond it a float no longer holds every integer (1e308 overflowed int64)
            bad = (vals != np.round(vals)) | (np.abs(vals) >= 2.0**53)
            if np.any(bad):
                i = int(np.argmax(bad))
                raise SchemaError(f"line {i + 2}, column {col}: expected an integer below "
                                  f"2^53, found {raw[col].iloc[i]!r}", path)
            out[col] = vals.astype(np.int64)
        else:
            out[col] = vals
    df = pd.DataFrame(out)
    if (df["frame"] < 0).any():
        i = int(np.argmax(df["frame"].to_numpy() < 0))
        raise SchemaError(f"line {i + 2}, column frame: frame numbers must not be negative, "
                          f"found {df['frame'].iloc[i]}", path)
    dup = df.duplicated(["id", "frame"])
    if dup.any():
        i = int(np.argmax(dup.to_numpy()))
        raise SchemaError(f"line {i + 2}: id {df['id'].iloc[i]} appears twice in frame "
                          f"{df['frame'].iloc[i]} ({int(dup.sum())} duplicate row(s))", path)
    df = df.sort_values(["frame", "id"], kind="stable").reset_index(drop=True)
    df.attrs["damage_note"] = None if note is None else f"{path}: {note}"
    return df


def _check_label(labels: pd.Series, expected: str, path: Path) -> None:
    """Refuse rows of another label than the file's own (``ped`` in the pedestrian file):
    they would be read as the file's agents (a cyclist as a pedestrian) without a word."""
    other = labels.str.strip() != expected
    if other.any():
        i = int(np.argmax(other.to_numpy()))
        kinds = sorted(set(labels[other]))
        raise SchemaError(
            f"line {i + 2}, column label: {labels.iloc[i]!r} ({int(other.sum())} row(s) of "
            f"label(s) {', '.join(map(repr, kinds[:5]))}); this file holds label "
            f"{expected!r} only: other agents would be read as its own", path)


def _parked_ids(veh: pd.DataFrame) -> list[int]:
    ids = []
    for _, g in veh.groupby("id", sort=True):
        vid = int(g["id"].iloc[0])
        travel = np.hypot(g["x_est"] - g["x_est"].iloc[0], g["y_est"] - g["y_est"].iloc[0])
        if travel.max() < PARKED_MAX_TRAVEL_M and g["vel_est"].median() < PARKED_MAX_SPEED_MPS:
            ids.append(vid)
    return ids


def _round(obj: Any) -> Any:
    if isinstance(obj, float):
        return round(obj, 4) if math.isfinite(obj) else obj
    if isinstance(obj, dict):
        return {k: _round(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_round(v) for v in obj]
    return obj


def _check_units(px_per_m: float, shape: tuple[int, int], files: ClipFiles,
                 ped: pd.DataFrame, moving_xy: pd.DataFrame) -> None:
    """When the tracks of one file fall on the image at the clip's ratio and those of the
    other do not, the other file is in other units (centimetres, millimetres, pixels): an
    error naming it, not the ratio file (whose check would call the ratio inverted). Asked
    only once the whole clip's tracks do not fit."""
    def fits(x: Any, y: Any) -> bool:
        try:
            check_ratio(px_per_m, shape, np.asarray(x, float), np.asarray(y, float),
                        files.ratio_txt)
        except InputError:
            return False
        return True

    if not len(ped) or not len(moving_xy):
        return
    ped_ok, veh_ok = fits(ped["x_est"], ped["y_est"]), fits(moving_xy["x"], moving_xy["y"])
    if ped_ok == veh_ok:
        return
    bad, x, y = ((files.veh_csv, moving_xy["x"], moving_xy["y"]) if ped_ok else
                 (files.ped_csv, ped["x_est"], ped["y_est"]))
    other = files.ped_csv if ped_ok else files.veh_csv
    raise InputError(
        f"its positions span x {np.min(x):.1f}..{np.max(x):.1f}, "
        f"y {np.min(y):.1f}..{np.max(y):.1f} and fall off the background image at "
        f"{px_per_m:g} px/m ({files.ratio_txt.name}), where those of {other.name} lie on "
        "it: positions in other units than metres (centimetres, millimetres, pixels)?", bad)


def _clip_geometry(files: ClipFiles, ped: pd.DataFrame, moving_xy: pd.DataFrame,
                   px_per_m: float, override: dict[str, Any] | None,
                   ) -> tuple[ClipGeometry, dict[str, Any]]:
    """The clip's geometry and ``geometry_source``: the ``--geometry`` entry, else measured.

    Any failure of the measurement is a :class:`SceneError` naming the clip.
    """
    grey = read_grey(files.background_png)
    try:
        check_ratio(px_per_m, grey.shape, np.concatenate([ped["x_est"], moving_xy["x"]]),
                    np.concatenate([ped["y_est"], moving_xy["y"]]), files.ratio_txt)
    except InputError:
        _check_units(px_per_m, grey.shape, files, ped, moving_xy)  # one file to blame?
        raise
    peds_xy = pd.DataFrame({"pedestrian_id": ped["id"], "x": ped["x_est"], "y": ped["y_est"]})
    try:
        if override is not None:
            geom = override_geometry(files.clip, px_per_m, grey.shape, override)
            return geom, {"kerbs": "--geometry", "road_axis": "--geometry",
                          "crosswalk": "--geometry", "given": override}
        found = find_geometry(grey, px_per_m, files.clip, peds_xy, moving_xy,
                              files.background_png)
    except (ValueError, IndexError, ZeroDivisionError, FloatingPointError,
            np.linalg.LinAlgError) as exc:
        raise SceneError(f"clip {files.clip}: the geometry measurement failed "
                         f"({type(exc).__name__}: {exc}); give the clip's geometry with "
                         "--geometry", files.background_png) from exc
    except SceneError as exc:  # every length measured depends on the ratio: name it too
        raise SceneError(f"{exc.message} (at {px_per_m:g} px/m from "
                         f"{files.ratio_txt.name})", exc.path) from exc
    return found.geometry, found.source


@dataclass(frozen=True)
class _VehicleKinds:
    """Each vehicle sample's kind (boolean Series over the vehicle CSV's rows): ``parked``,
    ``cross`` (on the cross street: never through the crosswalk), else passing; ``passing``
    the ids of the vehicles through the crosswalk; which kinds are written as well."""

    vid: pd.Series
    parked: pd.Series
    cross: pd.Series
    passing: list[str]
    keep_parked: bool
    keep_cross_street: bool

    @property
    def keep(self) -> pd.Series:
        """The samples written to vehicles.csv."""
        keep = ~self.parked & ~self.cross
        if self.keep_parked:
            keep |= self.parked
        if self.keep_cross_street:
            keep |= self.cross
        return keep


def _session_log(files: ClipFiles, ped: pd.DataFrame, veh: pd.DataFrame, kinds: _VehicleKinds,
                 geom: ClipGeometry) -> SessionLog:
    """The clip as a CSV session of the log contract (speeds below 0 written as 0)."""
    keep = kinds.keep
    written = veh[keep]
    pedestrians = pd.DataFrame({
        "t_s": ped["frame"] / FPS,
        "pedestrian_id": "ped-" + ped["id"].astype(str),
        "x": ped["x_est"], "y": ped["y_est"],
    })
    vehicles = pd.DataFrame({
        "t_s": written["frame"] / FPS,
        "vehicle_id": kinds.vid[keep],
        "x": written["x_est"], "y": written["y_est"],
        "speed_mps": written["vel_est"].clip(lower=0.0),
    }).reset_index(drop=True)
    ox, oy = geom.origin_xy_m
    scene = Scene(
        session_id=files.session_id, participant_id=files.session_id, condition=CONDITION,
        origin_x_m=ox, origin_y_m=oy, road_heading_rad=geom.road_heading_rad,
        crosswalk_width_m=geom.crosswalk_width_m, lanes=LANES,
        lane_width_m=geom.lane_width_m, one_way=False, decision_zone_m=DECISION_ZONE_M,
    )
    return SessionLog(scene=scene, pedestrians=pedestrians, vehicles=vehicles, gaze=None)


def _clip_report(files: ClipFiles, ped: pd.DataFrame, veh: pd.DataFrame, kinds: _VehicleKinds,
                 geom: ClipGeometry, source: dict[str, Any], check: dict[str, Any]
                 ) -> dict[str, Any]:
    """The clip's entry in convert_report.json (before rounding)."""
    written = veh[kinds.keep]
    passing_speed = veh[~kinds.parked & ~kinds.cross]["vel_est"]

    def listed(mask: pd.Series, kept: bool) -> list[dict[str, Any]]:
        return [{"vehicle_id": f"veh-{i}", "x_m": float(g["x_est"].mean()),
                 "y_m": float(g["y_est"].mean()), "samples": len(g),
                 "median_speed_mps": float(g["vel_est"].median()), "written": kept}
                for i, g in veh[mask].groupby("id", sort=True)]

    return {
        "clip": files.clip,
        "session_id": files.session_id,
        "source_files": {k: str(getattr(files, k)) for k in
                         ("ped_csv", "veh_csv", "ratio_txt", "background_png")},
        "fps": FPS,
        "frames": [int(min(ped["frame"].min(), veh["frame"].min() if len(veh) else 10**9)),
                   int(max(ped["frame"].max(), veh["frame"].max() if len(veh) else 0))],
        "duration_s": float((ped["frame"].max() - ped["frame"].min()) / FPS),
        "pedestrians": int(ped["id"].nunique()),
        "pedestrian_samples": len(ped),
        "vehicles_written": int(written["id"].nunique()),
        "vehicle_samples_written": len(written),
        "crosswalk_vehicles": sorted(kinds.passing),
        "crosswalk_vehicle_speed_mps": {
            "median": float(passing_speed.median()) if len(passing_speed) else math.nan,
            "max": float(passing_speed.max()) if len(passing_speed) else math.nan,
        },
        "parked_vehicles": listed(kinds.parked, kinds.keep_parked),
        "cross_street_vehicles": listed(kinds.cross, kinds.keep_cross_street),
        "negative_speeds_set_to_zero": int((written["vel_est"] < 0).sum()),
        "geometry": geom.to_dict(),
        "geometry_source": source,
        "geometry_check": check,
    }


def convert_clip(files: ClipFiles, keep_parked: bool = False,
                 keep_cross_street: bool = False,
                 override: dict[str, Any] | None = None) -> ClipResult:
    """Read one clip, find its geometry and build its :class:`SessionLog`.

    ``override``: the clip's ``--geometry`` entry (:func:`pedcli.convert.combine.
    override_geometry`), replacing the measurement.
    """
    ped = read_track_csv(files.ped_csv, PED_COLUMNS, label="ped")
    if ped.empty:
        raise SchemaError("no pedestrian samples (only a header)", files.ped_csv)
    veh = read_track_csv(files.veh_csv, VEH_COLUMNS, label="veh")
    px_per_m = read_px_per_m(files.ratio_txt)

    vid = "veh-" + veh["id"].astype(str)
    is_parked = veh["id"].isin(_parked_ids(veh))
    moving_xy = pd.DataFrame({"vehicle_id": vid, "x": veh["x_est"],
                              "y": veh["y_est"]})[~is_parked]
    geom, source = _clip_geometry(files, ped, moving_xy, px_per_m, override)
    direction, passing = traffic_direction(geom, moving_xy)
    geom = replace(geom, direction=direction)
    kinds = _VehicleKinds(vid, is_parked, ~is_parked & ~vid.isin(list(passing)), list(passing),
                          keep_parked, keep_cross_street)
    log = _session_log(files, ped, veh, kinds, geom)
    to_xy = {"id": "pedestrian_id", "x_est": "x", "y_est": "y"}
    check = check_clip(geom, ped.rename(columns=to_xy), moving_xy)
    report = _clip_report(files, ped, veh, kinds, geom, source, check)
    left_out = pd.DataFrame({"vehicle_id": vid, "x": veh["x_est"], "y": veh["y_est"],
                             "kind": np.where(is_parked, "parked", "cross_street")})
    result = ClipResult(files, log, geom,
                        left_out[is_parked | kinds.cross].reset_index(drop=True), _round(report))
    # said once the clip is converted (a refused clip gets its one error line only)
    for note in (ped.attrs.get("damage_note"), veh.attrs.get("damage_note")):
        if note:
            warnings.warn(PedcliWarning(note), stacklevel=2)
    _warn_against_heading(files, check)
    return result


def _warn_against_heading(files: ClipFiles, check: dict[str, Any]) -> None:
    """One warning naming the vehicles file when cars pass the crosswalk against the clip's
    direction of travel: the later stages take every car to drive along x (docs/dut.md),
    so the gaps those cars open or close are not what they seem."""
    against = check["vehicles_at_crosswalk"].get("against_heading") or []
    if against:
        shown = ", ".join(against[:5]) + (", ..." if len(against) > 5 else "")
        warnings.warn(PedcliWarning(
            f"{files.veh_csv}: {len(against)} car(s) pass the crosswalk against the clip's "
            f"direction of travel ({shown}); gaps and predictions treat every car as driving "
            "along it (convert_report.json: geometry_check.vehicles_at_crosswalk."
            "against_heading)"), stacklevel=3)


@dataclass
class ConvertResult:
    """What :func:`convert_dut` wrote: the sessions' reports and the output folder."""

    out_dir: Path
    clips: list[dict[str, Any]]
    skipped: list[dict[str, Any]] = field(default_factory=list)


def _overrides_by_clip(path: str | Path | None,
                       clips: list[ClipFiles]) -> dict[str, dict[str, Any]]:
    """``--geometry`` entries keyed by clip name (the file may use clip or session ids)."""
    if path is None:
        return {}
    given = read_overrides(path)
    names = {c.clip: c.clip for c in clips} | {c.session_id: c.clip for c in clips}
    unknown = sorted(k for k in given if k not in names)
    if unknown:
        raise InputError(f"{unknown[0]}: names no clip of the source (clips: "
                         f"{', '.join(c.session_id for c in clips)})", path)
    return {names[k]: v for k, v in given.items()}


def convert_dut(src: str | Path, out: str | Path, *, keep_parked: bool = False,
                keep_cross_street: bool = False, overlays: bool = False,
                geometry: str | Path | None = None, skip_bad_clips: bool = False,
                on_done: Callable[[str], None] | None = None) -> ConvertResult:
    """Convert every clip of the DUT folder ``src`` into CSV sessions under ``out``.

    Writes ``out/dut-NN/{scene.json, pedestrian.csv, vehicles.csv}`` per clip,
    ``out/convert_report.json`` and, with ``overlays``, ``out/overlays/dut-NN.png``
    (trajectories and measured geometry on the background image). All outputs are staged
    and moved in only when every clip converted. ``geometry``: a YAML file of per-clip
    geometry replacing the measurement. A clip that cannot be converted is an error naming
    it; with ``skip_bad_clips`` it is left out and listed (``skipped_clips`` of the report)
    unless no clip converts. ``on_done(session_id)`` is called per clip.
    """
    check_out(out, "convert dut", inputs=[src])
    skipped: list[dict[str, Any]] = []
    clips = find_clips(src, skipped if skip_bad_clips else None)
    unread = unread_clip_files(src)
    if unread is not None:
        warnings.warn(PedcliWarning(unread), stacklevel=2)
    overrides = _overrides_by_clip(geometry, clips)
    reports: list[dict[str, Any]] = []
    with atomic_outputs(out, "convert dut") as stage:
        for files in clips:
            try:
                res = convert_clip(files, keep_parked=keep_parked,
                                   keep_cross_street=keep_cross_street,
                                   override=overrides.get(files.clip))
            except PedcliError as exc:
                if not skip_bad_clips:
                    raise
                skipped.append({"clip": files.clip, "session_id": files.session_id,
                                "reason": str(exc)})
                continue
            write_csv_session(res.log, stage / files.session_id)
            if overlays:
                from pedcli.convert.overlay import plot_overlay

                plot_overlay(files.background_png, res.geometry, res.log.pedestrians,
                             res.log.vehicles, res.left_out,
                             stage / "overlays" / f"{files.session_id}.png")
            reports.append(res.report)
            if on_done is not None:
                on_done(files.session_id)
        if not reports:
            raise InputError(f"no clip could be converted ({len(skipped)} skipped; first: "
                             f"{skipped[0]['reason'] if skipped else '-'})", src)
        write_json(stage / "convert_report.json", {
            "source": str(Path(src)),
            "converter": "pedcli convert dut",
            "fps": FPS,
            "keep_parked": keep_parked,
            "keep_cross_street": keep_cross_street,
            "parked_rule": {"max_travel_m": PARKED_MAX_TRAVEL_M,
                            "max_median_speed_mps": PARKED_MAX_SPEED_MPS},
            "geometry_file": None if geometry is None else str(geometry),
            "skip_bad_clips": skip_bad_clips,
            "skipped_clips": sorted(skipped, key=lambda d: d["clip"]),
            "clips": reports,
        })
    return ConvertResult(Path(out), reports, sorted(skipped, key=lambda d: d["clip"]))


SITE_FILE = Path(__file__).resolve().parents[1] / "data" / "dut_site.json"


def site_document(src: str | Path) -> dict[str, Any]:
    """The measured geometry of every clip of ``src`` with its check and how it was measured.

    This is ``pedcli/data/dut_site.json`` (regenerate with
    ``python -m pedcli.convert.dut ../shared/data/dut``); the converter measures each clip
    again and a test keeps the file equal to the measurement.
    """
    from pedcli.convert import geometry

    clips = {}
    for files in find_clips(src):
        res = convert_clip(files)
        rep = res.report
        clips[files.session_id] = {
            "clip": files.clip,
            "geometry": rep["geometry"],
            "geometry_check": rep["geometry_check"],
            "parked_vehicles": rep["parked_vehicles"],
        }
    return {
        "site": "Dalian University of Technology campus, unsignalized zebra crossing at an "
                "intersection (DUT dataset, Yang et al., IEEE IV 2019)",
        "frames": "image: column u right, row v down (px); dataset/world: x_est = u / "
                  "px_per_m, y_est = v / px_per_m (m), verified by overlays (docs/dut.md)",
        "crosswalk_frame": "origin on the crosswalk band's centre row at the road centre line; "
                           "x along the road in the direction of the clip's traffic past the "
                           "crosswalk: down the image (road_heading_rad about +pi/2, "
                           "southbound) or up it (about -pi/2, northbound; clips 04, 05, 10); "
                           "y = x rotated +90 degrees. one_way false: the road is two-way, "
                           "but in each clip all cars passing the crosswalk drive one way.",
        "road": f"kerb to kerb, {geometry.LANES} lanes of half the width each (no lane "
                "markings; parked cars occupy about 4 m at the right kerb)",
        "method": (geometry.__doc__ or "").strip(),
        "fps": FPS,
        "decision_zone_m": DECISION_ZONE_M,
        "clips": clips,
    }


if __name__ == "__main__":  # pragma: no cover - maintenance script
    import sys

    from pedcli.io.jsonio import write_json as _write

    _write(SITE_FILE, site_document(sys.argv[1]))
    print(f"wrote {SITE_FILE}")
