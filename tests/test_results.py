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


_ROW = {"model": "cv", "horizon_s": 1.0, "n": 10, "ade_m": 0.5, "fde_m": 0.9}


@pytest.mark.parametrize(("content", "match"), [
    ({"protocol": {}, "rows": [{**_ROW, "ade_m": -0.5}]}, r"rows\.0\.ade_m: -0\.5 is less"),
    ({"protocol": {}, "rows": [{**_ROW, "horizon_s": 0}]}, r"rows\.0\.horizon_s: 0 is less"),
    ({"protocol": {}, "rows": [{**_ROW, "n": -3}]}, r"rows\.0\.n: -3 is less"),
    ({"protocol": {"dt_s": True}, "rows": [_ROW]}, r"protocol\.dt_s: True is not of type"),
    ({"protocol": {"dt_s": -0.1}, "rows": [_ROW]}, r"protocol\.dt_s: -0\.1 is less"),
])
def test_a_trajectory_file_that_keeps_its_keys_but_not_their_meaning(
        tmp_path: Path, content: object, match: str) -> None:
    """A hand-edited metrics file (a negative error, a horizon at its origin, a boolean step)
    is refused by the schema, naming the key, before the report renders it."""
    path = tmp_path / TrajectoryMetrics.FILE
    path.write_text(json.dumps(content))
    with pytest.raises(SchemaError, match=match):
        TrajectoryMetrics.load(path)


@pytest.mark.parametrize(("metrics", "match"), [
    ({"f1": 1.2}, r"models\.svm\.f1: 1\.2 is greater than the maximum of 1"),
    ({"f1": 0.6, "f1_sd": -0.1}, r"models\.svm\.f1_sd: -0\.1 is less"),
    ({"roc_auc": -0.2}, r"models\.svm\.roc_auc: -0\.2 is less"),
])
def test_classifier_shares_lie_in_zero_one(tmp_path: Path, metrics: dict[str, float],
                                           match: str) -> None:
    base = {"accuracy": 0.8, "precision": 0.7, "recall": 0.6, "f1": 0.65, "n_test": 40}
    path = tmp_path / ClassifierMetrics.FILE
    path.write_text(json.dumps({"protocol": {"description": "x"},
                                "models": {"svm": {**base, **metrics}}}))
    with pytest.raises(SchemaError, match=match):
        ClassifierMetrics.load(path)
    ClassifierMetrics(protocol={"description": "x"},  # NaN (written as null) still passes
                      models={"svm": {**base, "roc_auc": math.nan}}).save(tmp_path / "ok")
