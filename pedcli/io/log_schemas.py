"""The log contract's message schemas (docs/design.md "The log contract"), defined once, here.

One JSON Schema (draft 2020-12) per MCAP topic. ``schemas/*.schema.json`` in the repository
is generated from this module (``python -m pedcli.io.log_schemas schemas``) and a test checks
that the files equal :func:`schema_text` and agree with the Arrow schemas of
:mod:`pedcli.tables` (see :data:`TOPIC_COLUMNS`). The MCAP writer embeds :func:`schema_text`
in every file, so the schemas are available after ``pip install`` without the repository.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from pedcli.io import jsonio
from pedcli.io.jsonio import dumps
from pedcli.tables import (
    ACTIONS,
    GAZE,
    GAZE_TARGET_KINDS,
    PEDESTRIANS,
    TRUTH_ACTIONS,
    TRUTH_GAPS,
    VEHICLES,
    TableSpec,
)

SCENE = "/scene"
PEDESTRIAN_STATE = "/pedestrian/state"
VEHICLE_STATE = "/vehicle/state"
GAZE_TOPIC = "/gaze"
TRUTH_ACTION = "/truth/action"
TRUTH_GAP = "/truth/gap"
TOPICS = (SCENE, PEDESTRIAN_STATE, VEHICLE_STATE, GAZE_TOPIC, TRUTH_ACTION, TRUTH_GAP)

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
_DRAFT = "https://json-schema.org/draft/2020-12/schema"

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}
_STR = {"type": "string"}
_STR_OR_NULL = {"type": ["string", "null"]}

_TRUTH_GAP_LATENT = (
    "p_accept", "av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio",
    "curb_distance_m", "cw_distance_m", "ped_speed_mps",
)


def _obj(title: str, name: str, description: str, properties: dict[str, Any],
         required: list[str]) -> dict[str, Any]:
    return {
        "$schema": _DRAFT,
        "$id": f"https://pedcli.invalid/schemas/{name}.schema.json",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": True,
    }


_SCHEMAS: dict[str, dict[str, Any]] = {
    SCENE: _obj(
        "pedcli.Scene", "scene",
        "One per session, the first message; its log_time is session time zero. "
        "Positions in the world frame, metres; headings in radians.",
        {
            "session_id": {"type": "string", "minLength": 1},
            "participant_id": {"type": "string", "minLength": 1},
            "condition": {"type": "string", "minLength": 1},
            "crosswalk": {
                "type": "object",
                "properties": {
                    "origin_xy": {"type": "array", "items": _NUM, "minItems": 2,
                                  "maxItems": 2,
                                  "description": "crosswalk centre on the road centre line, "
                                                 "world frame (m)"},
                    "road_heading_rad": {"type": "number",
                                         "description": "direction of vehicle travel in the "
                                                        "world frame (rad)"},
                    "width_m": {"type": "number", "exclusiveMinimum": 0},
                },
                "required": ["origin_xy", "road_heading_rad", "width_m"],
            },
            "road": {
                "type": "object",
                "properties": {
                    "lanes": {"type": "integer", "minimum": 1},
                    "lane_width_m": {"type": "number", "exclusiveMinimum": 0},
                    "one_way": {"type": "boolean"},
                },
                "required": ["lanes", "lane_width_m"],
            },
            "decision_zone_m": {"type": "number", "minimum": 0},
        },
        ["session_id", "participant_id", "condition", "crosswalk", "road"],
    ),
    PEDESTRIAN_STATE: _obj(
        "pedcli.PedestrianState", "pedestrian_state",
        "A tracked pedestrian position, world frame (m), at the record's log_time.",
        {"pedestrian_id": _STR, "x": _NUM, "y": _NUM},
        ["pedestrian_id", "x", "y"],
    ),
    VEHICLE_STATE: _obj(
        "pedcli.VehicleState", "vehicle_state",
        "A vehicle position, world frame (m), and speed (m/s); lane index optional.",
        {"vehicle_id": _STR, "x": _NUM, "y": _NUM, "speed_mps": _NUM,
         "lane": {"type": ["integer", "null"]}},
        ["vehicle_id", "x", "y", "speed_mps"],
    ),
    GAZE_TOPIC: _obj(
        "pedcli.Gaze", "gaze",
        "What the participant looks at; target_id names the vehicle when target_kind is "
        "'vehicle'. confidence in [0, 1], optional.",
        {"target_kind": {"type": "string", "enum": list(GAZE_TARGET_KINDS)},
         "target_id": _STR_OR_NULL, "confidence": _NUM_OR_NULL},
        ["target_kind"],
    ),
    TRUTH_ACTION: _obj(
        "pedcli.TruthAction", "truth_action",
        "Simulator only: the pedestrian's true action from the record's log_time on.",
        {"pedestrian_id": _STR, "action": {"type": "string", "enum": list(ACTIONS)}},
        ["pedestrian_id", "action"],
    ),
    TRUTH_GAP: _obj(
        "pedcli.TruthGap", "truth_gap",
        "Simulator only: a gap the pedestrian evaluated, its start (session time, s), the "
        "decision and the latent decision inputs.",
        {"pedestrian_id": _STR, "gap_start_s": _NUM, "accepted": {"type": "boolean"},
         "vehicle_id": _STR_OR_NULL,
         **{name: _NUM_OR_NULL for name in _TRUTH_GAP_LATENT}},
        ["pedestrian_id", "gap_start_s", "accepted"],
    ),
}

# topic -> (ingest table, {message field: table column}); the table's other columns
# (session_id, t_s) come from the session and the record's log_time.
TOPIC_COLUMNS: dict[str, tuple[TableSpec, dict[str, str]]] = {
    PEDESTRIAN_STATE: (PEDESTRIANS, {"pedestrian_id": "pedestrian_id", "x": "x_m", "y": "y_m"}),
    VEHICLE_STATE: (VEHICLES, {"vehicle_id": "vehicle_id", "x": "x_m", "y": "y_m",
                               "speed_mps": "speed_mps", "lane": "lane"}),
    GAZE_TOPIC: (GAZE, {"target_kind": "target_kind", "target_id": "target_id",
                        "confidence": "confidence"}),
    TRUTH_ACTION: (TRUTH_ACTIONS, {"pedestrian_id": "pedestrian_id", "action": "action"}),
    TRUTH_GAP: (TRUTH_GAPS, {"pedestrian_id": "pedestrian_id", "gap_start_s": "gap_start_s",
                             "accepted": "accepted", "vehicle_id": "vehicle_id",
                             **{n: n for n in _TRUTH_GAP_LATENT}}),
}


def schema_file_name(topic: str) -> str:
    """``/pedestrian/state`` -> ``pedestrian_state.schema.json``."""
    return topic.strip("/").replace("/", "_") + ".schema.json"


def schema_name(topic: str) -> str:
    """The MCAP schema name of a topic (the JSON Schema's title)."""
    return str(_SCHEMAS[topic]["title"])


def schema_dict(topic: str) -> dict[str, Any]:
    """A copy of the JSON Schema of ``topic``."""
    return json.loads(json.dumps(_SCHEMAS[topic]))  # type: ignore[no-any-return]


def schema_text(topic: str) -> str:
    """The canonical text of the JSON Schema of ``topic`` (the file content under schemas/)."""
    return dumps(_SCHEMAS[topic])


def write_schema_files(folder: str | Path) -> list[Path]:
    """(Re)generate ``schemas/*.schema.json`` from this module."""
    return jsonio.write_schema_files(folder, {schema_file_name(t): _SCHEMAS[t] for t in TOPICS})


if __name__ == "__main__":  # pragma: no cover
    for path in write_schema_files(sys.argv[1] if len(sys.argv) > 1 else "schemas"):
        print(path)
