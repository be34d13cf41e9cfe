"""The scene of a session (docs/design.md "Scene"): parsing and geometry checks."""

from __future__ import annotations

import difflib
import json
import math
import unicodedata
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pedcli.errors import SceneError
from pedcli.io.jsonio import loads_strict

# Upper ends of a scene's sizes: far beyond any real road, they stop a typo or a unit error
# (a width in millimetres, 10**30 lanes) from reaching the stages as a road no data fits.
MAX_LANES = 100
MAX_WIDTH_M = 1000.0  # lane_width_m and crosswalk.width_m
MAX_DECISION_ZONE_M = 1e5
# A road's heading is one direction, given once per scene: any writer can state it within
# one turn (the log contract's examples and pedcli's own writers use (-pi, pi]). Beyond
# 2 pi either way the only known source is degrees read as radians (a road along y, 90,
# turns the frame by 76 degrees); the frame then turns every distance features measure,
# so the scene is refused rather than warned (a warning leaves every table wrong).
MAX_HEADING_RAD = 2 * math.pi

# The keys of the log contract's scene object (docs/design.md "Scene"), by object; other
# keys are allowed by its JSON Schema but pedcli does not read them (warned: a typo such as
# "decision_zone" would otherwise leave the default in place without a word).
SCENE_KEYS = ("session_id", "participant_id", "condition", "crosswalk", "road",
              "decision_zone_m")
CROSSWALK_KEYS = ("origin_xy", "road_heading_rad", "width_m")
ROAD_KEYS = ("lanes", "lane_width_m", "one_way")
# optional keys and the default a scene without them takes
DEFAULTS = {"decision_zone_m": (3.0, "3 m"), "road.one_way": (True, "true (a one-way road)")}


@dataclass(frozen=True)
class Scene:
    """One session's scene: ids, crosswalk pose in the world frame and road layout (metres)."""

    session_id: str
    participant_id: str
    condition: str
    origin_x_m: float
    origin_y_m: float
    road_heading_rad: float
    crosswalk_width_m: float
    lanes: int
    lane_width_m: float
    one_way: bool = True
    decision_zone_m: float = 3.0
    # what parse_scene noticed and read anyway (unknown keys, defaults taken): the readers
    # warn with these, naming the file (not part of the scene: not compared, not written)
    notes: tuple[str, ...] = field(default=(), compare=False, repr=False)

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        return (self.origin_x_m, self.origin_y_m)

    @property
    def road_half_width_m(self) -> float:
        """Distance from the road centre line to each kerb (m)."""
        return self.lanes * self.lane_width_m / 2.0

    def to_dict(self) -> dict[str, Any]:
        """The scene as the JSON object of the log contract."""
        return {
            "session_id": self.session_id,
            "participant_id": self.participant_id,
            "condition": self.condition,
            "crosswalk": {
                "origin_xy": [self.origin_x_m, self.origin_y_m],
                "road_heading_rad": self.road_heading_rad,
                "width_m": self.crosswalk_width_m,
            },
            "road": {"lanes": self.lanes, "lane_width_m": self.lane_width_m,
                     "one_way": self.one_way},
            "decision_zone_m": self.decision_zone_m,
        }


def _num(obj: dict[str, Any], key: str, where: str, source: str | Path | None) -> float:
    if key not in obj:
        raise SceneError(f"scene: missing {where}{key}", source)
    val = obj[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise SceneError(f"scene: {where}{key} must be a finite number, found {val!r}", source)
    return float(val)


def scene_notes(obj: dict[str, Any], extra_keys: Collection[str] = ()) -> tuple[str, ...]:
    """What a valid scene object says that pedcli does not read, one line each: keys the
    log contract does not have (``extra_keys`` are known to the caller, e.g. a side file's
    ``start_time_ns``), and optional keys absent, with the default taken."""
    notes = []
    for where, given, known in (("", obj, (*SCENE_KEYS, *extra_keys)),
                                ("crosswalk.", obj["crosswalk"], CROSSWALK_KEYS),
                                ("road.", obj["road"], ROAD_KEYS)):
        for key in given:
            if key in known:
                continue
            near = difflib.get_close_matches(str(key), [str(k) for k in known], n=1)
            hint = f"; did you mean {where}{near[0]}?" if near else ""
            notes.append(f"scene: unknown key {where}{key} ignored (the scene's "
                         f"{where.rstrip('.') or 'top-level'} keys are {', '.join(known)})"
                         f"{hint}")
    for key, (_value, text) in DEFAULTS.items():
        parent, _, name = key.rpartition(".")
        if name not in (obj[parent] if parent else obj):
            notes.append(f"scene: no {key}; the default {text} is used")
    return tuple(notes)


def id_problem(value: str) -> str | None:
    """Why an id (session, participant, condition, agent) cannot be used, or None: a
    control character (a newline, a tab, an escape code). Ids are table keys, folder names
    and words in one-line messages; one with a newline splits a CSV row or a message in
    two, and a cleaned copy could collide with another id, so such ids are refused, never
    rewritten."""
    bad = next((c for c in value if unicodedata.category(c) in _CONTROL), None)
    if bad is None:
        return None
    return f"holds the control character {bad!r} (U+{ord(bad):04X}); ids are one-line text"


_CONTROL = {"Cc", "Zl", "Zp"}  # controls, line and paragraph separators


def parse_scene(obj: Any, source: str | Path | None = None,
                extra_keys: Collection[str] = ()) -> Scene:
    """Validate a decoded scene object and return a :class:`Scene`.

    Raises :class:`SceneError` naming ``source`` for missing fields and impossible
    geometry (no lanes, non-positive widths, a negative decision zone). Unknown keys (other
    than ``extra_keys``) and absent optional ones are read (the log contract allows more
    keys) and listed in the scene's ``notes`` (:func:`scene_notes`) for the reader to warn.
    """
    if not isinstance(obj, dict):
        raise SceneError(f"scene: expected a JSON object, found {type(obj).__name__}", source)
    for key in ("session_id", "participant_id", "condition"):
        if not isinstance(obj.get(key), str) or not obj.get(key):
            raise SceneError(f"scene: {key} must be a non-empty string, found {obj.get(key)!r}",
                             source)
        if (why := id_problem(obj[key])) is not None:
            raise SceneError(f"scene: {key} {obj[key]!r} {why}", source)
    cw = obj.get("crosswalk")
    road = obj.get("road")
    if not isinstance(cw, dict):
        raise SceneError("scene: missing crosswalk object", source)
    if not isinstance(road, dict):
        raise SceneError("scene: missing road object", source)
    origin = cw.get("origin_xy")
    if (not isinstance(origin, list) or len(origin) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in origin)):
        raise SceneError(f"scene: crosswalk.origin_xy must be two finite numbers, found {origin!r}",
                         source)
    heading = _num(cw, "road_heading_rad", "crosswalk.", source)
    if abs(heading) > MAX_HEADING_RAD + 1e-9:
        raise SceneError(f"scene: crosswalk.road_heading_rad is {heading:g}, beyond one turn "
                         f"(|heading| <= 2 pi = 6.283): degrees read as radians? ({heading:g} "
                         f"degrees are {math.radians(heading):.4g} rad)", source)
    width = _num(cw, "width_m", "crosswalk.", source)
    lanes_raw = road.get("lanes")
    if isinstance(lanes_raw, bool) or not isinstance(lanes_raw, int):
        raise SceneError(f"scene: road.lanes must be an integer, found {lanes_raw!r}", source)
    lane_width = _num(road, "lane_width_m", "road.", source)
    one_way = road.get("one_way", DEFAULTS["road.one_way"][0])
    if not isinstance(one_way, bool):
        raise SceneError(f"scene: road.one_way must be true or false, found {one_way!r}", source)
    dz = obj.get("decision_zone_m", DEFAULTS["decision_zone_m"][0])
    if isinstance(dz, bool) or not isinstance(dz, (int, float)) or not math.isfinite(dz):
        raise SceneError(f"scene: decision_zone_m must be a finite number, found {dz!r}", source)
    if lanes_raw < 1:
        raise SceneError(f"scene: road.lanes must be at least 1, found {lanes_raw}", source)
    if lanes_raw > MAX_LANES:
        raise SceneError(f"scene: road.lanes must be at most {MAX_LANES}, found {lanes_raw}",
                         source)
    if lane_width <= 0:
        raise SceneError(f"scene: road.lane_width_m must be positive, found {lane_width}", source)
    if width <= 0:
        raise SceneError(f"scene: crosswalk.width_m must be positive, found {width}", source)
    for key, val in (("road.lane_width_m", lane_width), ("crosswalk.width_m", width)):
        if val > MAX_WIDTH_M:
            raise SceneError(f"scene: {key} must be at most {MAX_WIDTH_M:g} m, found {val:g}",
                             source)
    if dz < 0:
        raise SceneError(f"scene: decision_zone_m must not be negative, found {dz}", source)
    if dz > MAX_DECISION_ZONE_M:
        raise SceneError(f"scene: decision_zone_m must be at most {MAX_DECISION_ZONE_M:g} m, "
                         f"found {dz:g}", source)
    return Scene(
        session_id=obj["session_id"], participant_id=obj["participant_id"],
        condition=obj["condition"], origin_x_m=float(origin[0]), origin_y_m=float(origin[1]),
        road_heading_rad=heading, crosswalk_width_m=width, lanes=lanes_raw,
        lane_width_m=lane_width, one_way=one_way, decision_zone_m=float(dz),
        notes=scene_notes(obj, extra_keys),
    )


def load_scene_json(path: str | Path) -> Scene:
    """Read and validate a ``scene.json`` file."""
    p = Path(path)
    if not p.exists():
        raise SceneError("no scene.json; every CSV session needs one", p)
    try:
        obj = loads_strict(p.read_text(encoding="utf-8-sig"))  # a BOM some editors write
    except UnicodeDecodeError as exc:
        raise SceneError(f"scene.json is not UTF-8 text: {exc}", p) from exc
    except json.JSONDecodeError as exc:
        raise SceneError(f"not valid JSON (line {exc.lineno}, column {exc.colno}): {exc.msg}",
                         p) from exc
    except ValueError as exc:  # a key given twice, NaN or Infinity (loads_strict)
        raise SceneError(f"not a scene: {exc}", p) from exc
    except RecursionError as exc:
        raise SceneError("not a scene: JSON nested too deeply to read", p) from exc
    return parse_scene(obj, p)
