"""schemas/*.schema.json are generated from pedcli.io.log_schemas and match the Arrow tables."""

from __future__ import annotations

import json

import jsonschema
import pyarrow as pa
import pytest

from pedcli.io import log_schemas as ls
from tests.conftest import REPO

_JSON_TO_ARROW = {"number": pa.float64(), "integer": pa.int32(), "string": pa.string(),
                  "boolean": pa.bool_()}


@pytest.mark.parametrize("topic", ls.TOPICS)
def test_schema_files_equal_generated(topic: str) -> None:
    path = REPO / "schemas" / ls.schema_file_name(topic)
    assert path.read_text(encoding="utf-8") == ls.schema_text(topic), (
        f"{path} is stale: run python -m pedcli.io.log_schemas schemas")
    jsonschema.Draft202012Validator.check_schema(json.loads(path.read_text()))


def test_no_extra_schema_files() -> None:
    from pedcli.compare.result import SCHEMA_NAME as COMPARISON  # result files' schemas
    from pedcli.results import RESULT_TYPES, schema_file_name

    files = {p.name for p in (REPO / "schemas").glob("*.json")}
    assert files == {ls.schema_file_name(t) for t in ls.TOPICS} | {
        f"{COMPARISON}.schema.json", "pipeline.schema.json"} | {
        schema_file_name(cls) for cls in RESULT_TYPES}


@pytest.mark.parametrize("topic", sorted(ls.TOPIC_COLUMNS))
def test_json_schema_agrees_with_arrow_table(topic: str) -> None:
    spec, mapping = ls.TOPIC_COLUMNS[topic]
    schema = ls.schema_dict(topic)
    props, required = schema["properties"], set(schema["required"])
    assert set(mapping) == set(props), "every message field maps to a table column"
    for field, column in mapping.items():
        arrow_field = spec.schema.field(column)
        types = props[field]["type"]
        types = [types] if isinstance(types, str) else types
        base = [t for t in types if t != "null"]
        assert len(base) == 1 and _JSON_TO_ARROW[base[0]] == arrow_field.type, (topic, field)
        optional = field not in required or "null" in types
        assert optional == arrow_field.nullable, (topic, field)
    # the table's other columns come from the session and the record time
    others = set(spec.columns) - set(mapping.values())
    assert others <= {"session_id", "t_s"}


def test_scene_schema_accepts_the_design_example() -> None:
    example = {"session_id": "p07-aggressive", "participant_id": "p07",
               "condition": "aggressive",
               "crosswalk": {"origin_xy": [112.4, -30.0], "road_heading_rad": 0.5236,
                             "width_m": 3.0},
               "road": {"lanes": 2, "lane_width_m": 3.5, "one_way": True},
               "decision_zone_m": 3.0}
    jsonschema.validate(example, ls.schema_dict(ls.SCENE))
    bad = dict(example, road={"lanes": 0, "lane_width_m": 3.5})
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, ls.schema_dict(ls.SCENE))
