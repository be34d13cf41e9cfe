"""Typed result files: schemas generated into schemas/, save/load round trips, bad files named."""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import pytest

from pedcli.errors import SchemaError
from pedcli.results import (
    RESULT_TYPES,
    ClassifierMetrics,
    FeatureRanking,
    ResultFile,
    TrajectoryMetrics,
    schema_file_name,
    schema_text,
)
from tests.conftest import REPO


@pytest.mark.parametrize("cls", RESULT_TYPES, ids=lambda c: c.FILE)
def test_schema_files_equal_generated(cls: type[ResultFile]) -> None:
    path = REPO / "schemas" / schema_file_name(cls)
    assert path.read_text(encoding="utf-8") == schema_text(cls), (
        f"{path} is stale: run python -m pedcli.results schemas")
    jsonschema.Draft202012Validator.check_schema(json.loads(path.read_text()))


def test_save_load_round_trip_keeps_extra_keys(tmp_path: Path) -> None:
    cm = ClassifierMetrics(
        protocol={"description": "random 80/20", "seed": 1},
        models={"svm": {"accuracy": 0.8, "precision": 0.7, "recall": math.nan, "f1": 0.6,
                        "n_test": 40}},
        extra={"per_evaluation": {"svm": []}})
    path = cm.save(tmp_path)
    assert path.name == "classifier_metrics.json"
    data = json.loads(path.read_text())
    assert data["models"]["svm"]["recall"] is None and data["per_evaluation"] == {"svm": []}
    back = ClassifierMetrics.load(path)
    assert back.models["svm"]["f1"] == 0.6 and back.extra == {"per_evaluation": {"svm": []}}
    back.save(tmp_path / "again")
    assert (tmp_path / "again" / cm.FILE).read_bytes() == path.read_bytes()


@pytest.mark.parametrize(("cls", "content", "match"), [
    (TrajectoryMetrics, {"protocol": {}, "rows": [{"model": "cv", "horizon_s": 1.0}]},
     r"rows\.0: 'n' is a required property"),
    (FeatureRanking, {"protocol": {}, "rows": []}, "'features' is a required property"),
    (ClassifierMetrics, {"protocol": {"description": "x"},
                         "models": {"svm": {"accuracy": "high"}}}, r"models\.svm"),
])
def test_bad_file_names_file_and_key(tmp_path: Path, cls: type[ResultFile], content: object,
                                     match: str) -> None:
    path = tmp_path / cls.FILE
    path.write_text(json.dumps(content))
    with pytest.raises(SchemaError, match=match) as info:
        cls.load(path)
    assert cls.FILE in str(info.value)


@pytest.mark.parametrize("text", ['{"protocol": {}, "protocol": {}, "rows": []}',
                                  '{"protocol": {"x": Infinity}, "rows": []}'])
def test_a_key_twice_or_a_non_finite_number_is_refused(tmp_path: Path, text: str) -> None:
    from pedcli.errors import InputError

    path = tmp_path / TrajectoryMetrics.FILE
    path.write_text(text)
    with pytest.raises(InputError, match="not a readable JSON result file") as info:
        TrajectoryMetrics.load(path)
    assert TrajectoryMetrics.FILE in str(info.value)


def test_an_absent_optional_block_is_left_out_of_the_file(tmp_path: Path) -> None:
    from pedcli.results import DutBreakdown

    b = DutBreakdown(protocol={"horizon_s": 5.0}, by_transition=[], gap_model={},
                     observed={"pedestrians": 3}, goal={"metric": "ADE", "at_s": 3.0,
                                                        "no_worse_at": True,
                                                        "better_beyond": {"4": False},
                                                        "met": False})
    data = json.loads(b.save(tmp_path).read_text())
    assert "held_out" not in data and "by_horizon" not in data and data["goal"]["met"] is False
    back = DutBreakdown.load(tmp_path / DutBreakdown.FILE)
    assert back.held_out is None and back.goal == b.goal and back.observed == {"pedestrians": 3}
