"""Topic maps (``pedcli ingest --topics MAP.yaml``): which topics of any MCAP log feed which
streams of the log contract, and where each contract field is found in their messages.

The format is documented in ``docs/design.md`` ("Logs of other systems"). In short::

    scene:
      file: "{stem}.scene.json"      # a side file beside each MCAP file ({stem}: its name
                                     # without .mcap), or an absolute path; or instead
      # topic: /my/scene             # a JSON message holding the scene object
    streams:                         # pedestrians, vehicles, gaze, truth_actions, truth_gaps
      pedestrians:
        - topic: /ped1/pose          # e.g. geometry_msgs/msg/PoseStamped (ROS 2, CDR)
          time: header.stamp         # log_time (default), publish_time, a Time field
                                     # (sec + nanosec), or {field: t, unit: s|ms|us|ns}
          fields:                    # contract field -> where it is
            pedestrian_id: {value: ped1}    # a constant
            x: pose.position.x              # a field path (a.b[0].c)
            y: pose.position.y
      vehicles:
        - topic: /av/odom            # nav_msgs/msg/Odometry
          fields:
            vehicle_id: {value: av}
            x: pose.pose.position.x
            y: pose.pose.position.y
            speed_mps: {norm: [twist.twist.linear.x, twist.twist.linear.y]}

A field may also be ``{field: PATH, map: {raw: value, ...}}`` (e.g. a lab's gaze codes to
``target_kind``). Positions are world coordinates, mapped to the crosswalk frame with the
scene like any other log. The file is checked with a JSON Schema (jsonschema) and against the
contract's fields; every problem raises :class:`pedcli.errors.InputError` naming the file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pedcli.errors import InputError
from pedcli.ingest.decode import TOPIC_FIELDS
from pedcli.io import log_schemas as ls
from pedcli.io.files import check_regular, read_text
from pedcli.io.yamlio import load_yaml, yaml_problem

# stream name -> the contract topic whose fields it carries
STREAM_TOPICS = {"pedestrians": ls.PEDESTRIAN_STATE, "vehicles": ls.VEHICLE_STATE,
                 "gaze": ls.GAZE_TOPIC, "truth_actions": ls.TRUTH_ACTION,
                 "truth_gaps": ls.TRUTH_GAP}
# fields a mapping must give (ids, positions, speeds: what a sample cannot do without)
REQUIRED_FIELDS = {"pedestrians": ("pedestrian_id", "x", "y"),
                   "vehicles": ("vehicle_id", "x", "y", "speed_mps"),
                   "gaze": ("target_kind",), "truth_actions": ("pedestrian_id", "action"),
                   "truth_gaps": ("pedestrian_id", "gap_start_s", "accepted")}
TIME_UNITS_NS = {"s": 1_000_000_000, "ms": 1_000_000, "us": 1_000, "ns": 1}

_PATH = {"type": "string", "pattern": r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*"
                                      r"(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$"}
_SCALAR = {"type": ["string", "number", "boolean", "null"]}
_VALUE = {"oneOf": [
    _PATH, {"type": ["number", "boolean"]},
    {"type": "object", "properties": {"value": _SCALAR}, "required": ["value"],
     "additionalProperties": False},
    {"type": "object", "properties": {"field": _PATH, "map": {"type": "object"}},
     "required": ["field"], "additionalProperties": False},
    {"type": "object", "properties": {"norm": {"type": "array", "items": _PATH, "minItems": 1}},
     "required": ["norm"], "additionalProperties": False},
]}
_TIME = {"oneOf": [
    {"enum": ["log_time", "publish_time"]}, _PATH,
    {"type": "object", "properties": {"field": _PATH, "unit": {"enum": list(TIME_UNITS_NS)}},
     "required": ["field", "unit"], "additionalProperties": False},
]}
_RULE = {"type": "object", "required": ["topic", "fields"], "additionalProperties": False,
         "properties": {"topic": {"type": "string", "minLength": 1}, "time": _TIME,
                        "fields": {"type": "object", "additionalProperties": _VALUE}}}
SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "pedcli topic map",
    "type": "object",
    "required": ["scene", "streams"],
    "additionalProperties": False,
    "properties": {
        "scene": {"type": "object", "additionalProperties": False, "minProperties": 1,
                  "maxProperties": 1,
                  "properties": {"file": {"type": "string", "minLength": 1},
                                 "topic": {"type": "string", "minLength": 1}}},
        "streams": {"type": "object", "minProperties": 1, "additionalProperties": False,
                    "properties": {name: {"oneOf": [_RULE, {"type": "array", "items": _RULE,
                                                            "minItems": 1}]}
                                   for name in STREAM_TOPICS}},
    },
}

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Value:
    """Where one contract field comes from: a constant, a field path (with an optional
    value map), or the Euclidean norm of several numeric fields."""

    constant: Any = None
    path: Path_ | None = None
    mapping: tuple[tuple[Any, Any], ...] | None = None
    norm: tuple[Path_, ...] | None = None


@dataclass(frozen=True)
class Rule:
    """One topic feeding one stream."""

    stream: str
    topic: str
    time: str | Path_  # "log_time", "publish_time" or the path of a Time field
    time_unit_ns: int | None  # for a numeric time field: ns per unit; None for Time messages
    fields: tuple[tuple[str, Value], ...]


@dataclass(frozen=True)
class TopicMap:
    """A parsed topic map: the scene's source and the rules, in file order."""

    source: str
    scene_file: str | None
    scene_topic: str | None
    rules: tuple[Rule, ...]

    @property
    def topics(self) -> frozenset[str]:
        return frozenset(r.topic for r in self.rules)

    def scene_path(self, mcap: Path) -> Path:
        """The scene side file of ``mcap`` (``{stem}`` replaced; relative to its folder)."""
        assert self.scene_file is not None
        name = Path(self.scene_file.replace("{stem}", mcap.stem))
        return name if name.is_absolute() else mcap.parent / name


def parse_path(text: str) -> Path_:
    """``"poses[0].position.x"`` -> ``("poses", 0, "position", "x")``."""
    out: list[str | int] = []
    for part in text.split("."):
        name, *idx = re.split(r"\[", part)
        out.append(name)
        out += [int(i.rstrip("]")) for i in idx]
    return tuple(out)


def _value(raw: Any) -> Value:
    if isinstance(raw, str):
        return Value(path=parse_path(raw))
    if not isinstance(raw, dict):
        return Value(constant=raw)
    if "value" in raw:
        return Value(constant=raw["value"])
    if "norm" in raw:
        return Value(norm=tuple(parse_path(p) for p in raw["norm"]))
    mapping = raw.get("map")
    return Value(path=parse_path(raw["field"]),
                 mapping=tuple(mapping.items()) if mapping is not None else None)


def _rule(stream: str, raw: dict[str, Any], where: str, source: Path) -> Rule:
    allowed = TOPIC_FIELDS[STREAM_TOPICS[stream]].schema.names
    fields = raw["fields"]
    unknown = [f for f in fields if f not in allowed]
    if unknown:
        raise InputError(f"{where}: {', '.join(unknown)} is not a field of the {stream} stream "
                         f"(fields: {', '.join(allowed)})", source)
    missing = [f for f in REQUIRED_FIELDS[stream] if f not in fields]
    if missing:
        raise InputError(f"{where}: no mapping for {', '.join(missing)}; the {stream} stream "
                         "needs it", source)
    time = raw.get("time", "log_time")
    unit = None
    if isinstance(time, dict):
        unit = TIME_UNITS_NS[time["unit"]]
        time = time["field"]
    return Rule(stream, raw["topic"],
                time if time in ("log_time", "publish_time") else parse_path(time), unit,
                tuple((name, _value(v)) for name, v in fields.items()))


def load_topic_map(path: str | Path) -> TopicMap:
    """Read and check a topic map file (YAML)."""
    import jsonschema

    p = Path(path)
    check_regular(p)
    if not p.is_file():
        raise InputError("no such topic map file; expected a YAML file (see docs/design.md)", p)
    try:
        raw = load_yaml(read_text(p))
    except RecursionError:
        raise InputError("not a readable YAML topic map: nested too deeply", p) from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise InputError(f"not a readable YAML topic map: {yaml_problem(exc)}", p) from exc
    validator = jsonschema.Draft202012Validator(SCHEMA)
    errors = sorted(validator.iter_errors(raw), key=lambda e: list(e.absolute_path))
    if errors:
        err = min(errors, key=lambda e: -len(e.absolute_path))
        where = ".".join(str(k) for k in err.absolute_path) or "the top level"
        raise InputError(f"topic map: {where}: {_short(err)}", p)
    rules: list[Rule] = []
    for stream, entries in raw["streams"].items():
        for i, entry in enumerate(entries if isinstance(entries, list) else [entries]):
            rules.append(_rule(stream, entry, f"topic map: streams.{stream}[{i}]", p))
    topics = [r.topic for r in rules]
    twice = sorted({t for t in topics if topics.count(t) > 1})
    if twice:
        raise InputError(f"topic map: topic {twice[0]} is mapped twice; map each topic once", p)
    scene = raw["scene"]
    if scene.get("topic") in topics:
        raise InputError(f"topic map: the scene topic {scene['topic']} is also mapped to a "
                         "stream", p)
    return TopicMap(str(p), scene.get("file"), scene.get("topic"), tuple(rules))


def _short(err: Any) -> str:
    """A jsonschema error in one line (the long ``oneOf`` dumps are cut)."""
    if err.validator == "oneOf":
        return f"{err.instance!r} is not a valid entry here (see docs/design.md)"
    return str(err.message).splitlines()[0]
