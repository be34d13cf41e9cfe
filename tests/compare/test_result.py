"""comparison.json as a typed result: the schema file, the dataclass, save / load."""

from __future__ import annotations

import dataclasses
import json

import pytest

from pedcli.compare import run_compare
from pedcli.compare.result import OPTIONAL, SCHEMA, ComparisonResult, schema_text
from pedcli.errors import InputError, PedcliWarning
from pedcli.provenance import file_sha256
from tests.compare.scripted import scripted_crossings
from tests.compare.test_stage import write_study
from tests.conftest import REPO


def test_schema_file_is_generated_from_the_code():
    assert (REPO / "schemas" / "comparison.schema.json").read_text() == schema_text()


def test_dataclass_fields_are_the_schema_properties():
    fields = {f.name for f in dataclasses.fields(ComparisonResult)}
    assert fields == set(SCHEMA["properties"]) == set(SCHEMA["required"]) | set(OPTIONAL)
    assert OPTIONAL == ("compared", "participant_unit")


def test_comparison_names_the_folders_and_files_compared(tmp_path):
    study = write_study(tmp_path / "f", scripted_crossings(n_participants=3, per_participant=4))
    other = write_study(tmp_path / "hdv", scripted_crossings(n_participants=2, per_participant=4))
    run_compare(study, tmp_path / "c", hdv=other, bootstrap=0)
    data = json.loads((tmp_path / "c" / "comparison.json").read_text())
    compared = data["compared"]
    assert compared["study"]["folder"] == str(tmp_path / "f")
    assert compared["hdv_study"]["folder"] == str(tmp_path / "hdv")
    assert set(compared["study"]["tables"]) == {"crossings", "gaps", "actions"}
    assert set(compared["hdv_study"]["tables"]) == {"crossings"}
    for name, entry in compared["study"]["tables"].items():
        assert entry == {"file": str(tmp_path / "f" / f"{name}.parquet"),
                         "sha256": file_sha256(tmp_path / "f" / f"{name}.parquet")}
    assert compared["hdv_study"]["tables"]["crossings"]["sha256"] == file_sha256(
        tmp_path / "hdv" / "crossings.parquet")
    # every earlier key is kept as it was
    assert data["inputs"]["crossings"]["file"] == "crossings.parquet"
    params = json.loads((tmp_path / "c" / "params.json").read_text())
    assert params["compared"] == compared
    run_compare(study, tmp_path / "c1", bootstrap=0)
    assert json.loads((tmp_path / "c1" / "comparison.json").read_text())["compared"][
        "hdv_study"] is None


def test_a_comparison_json_without_compared_still_loads(tmp_path):
    study = write_study(tmp_path / "f", scripted_crossings(n_participants=2, per_participant=2))
    run_compare(study, tmp_path / "c", bootstrap=0)
    path = tmp_path / "c" / "comparison.json"
    data = json.loads(path.read_text())
    data.pop("compared")
    path.write_text(json.dumps(data))
    assert ComparisonResult.load(path).compared is None
    data["compared"] = {"study": {"folder": 3, "tables": {}}, "hdv_study": None}
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match="compared/study/folder"):
        ComparisonResult.load(path)


def test_what_compare_writes_loads_and_saves_byte_identical(tmp_path):
    study = write_study(tmp_path / "f", scripted_crossings(n_participants=3, per_participant=4))
    with pytest.warns(PedcliWarning, match="compared with itself"):
        run_compare(study, tmp_path / "c", hdv=study, bootstrap=5)
    path = tmp_path / "c" / "comparison.json"
    res = ComparisonResult.load(path)
    assert res.hdv_study is not None and res.hdv_study["n_gaps"] == [12, 12]
    assert set(res.acceptance_curve) == {"study", "brewer2006"}
    res.save(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_load_names_the_file_and_the_field(tmp_path):
    study = write_study(tmp_path / "f", scripted_crossings(n_participants=2, per_participant=2))
    run_compare(study, tmp_path / "c", bootstrap=0)
    path = tmp_path / "c" / "comparison.json"
    data = json.loads(path.read_text())
    data["acceptance_curve"]["study"]["p50_gap_s"] = "four"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"comparison\.json: not a comparison result.*"
                                         r"acceptance_curve/study/p50_gap_s") as info:
        ComparisonResult.load(path)
    assert "\n" not in str(info.value)
    data.pop("hdv_study")
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match="hdv_study"):
        ComparisonResult.load(path)
    path.write_text("{")
    with pytest.raises(InputError, match=r"cannot read comparison\.json"):
        ComparisonResult.load(path)
