"""Fuzzing the pipeline parser: whatever the file says, only PipelineError escapes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pedcli.errors import PedcliError, PipelineError
from pedcli.pipeline import parse_pipeline
from pedcli.pipeline.format import STAGE_KEYS, TOP_KEYS

FUZZ = settings(max_examples=300, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    r = tmp_path_factory.mktemp("fuzzroot")
    (r / "logs").mkdir()
    (r / "logs" / "a.csv").write_text("x\n")
    return r


def _parse(text: str, root: Path, sets: list[str] | None = None) -> None:
    try:
        parse_pipeline(text, Path("fuzz.yaml"), overrides=sets or [], root=root,
                       commands=("ingest", "train", "x"))
    except PipelineError as exc:
        assert str(exc).startswith("fuzz.yaml: ")
        assert "\n" not in str(exc)


scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True),
                    st.text(max_size=12),
                    st.sampled_from(["${work}", "${out}", "${seed}", "${a}", "$${x}", "${",
                                     "logs", "w/a", "w/a/o", "../o", "o", "ingest logs",
                                     "train ${out}", "run", "-x", "x --out ${out}"]))
keys = st.one_of(st.sampled_from([*TOP_KEYS, *STAGE_KEYS, "a", "b", "seed", "1x", "run"]),
                 st.text(max_size=6), st.integers(-2, 2))
values: st.SearchStrategy[Any] = st.recursive(
    scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                     st.dictionaries(keys, inner, max_size=4)), max_leaves=20)
stage = st.fixed_dictionaries({}, optional={k: values for k in STAGE_KEYS})
documents = st.fixed_dictionaries(
    {}, optional={"work": st.one_of(st.just("w"), values),
                  "vars": st.one_of(st.dictionaries(st.sampled_from(["a", "seed", "b"]), scalars,
                                                    max_size=3), values),
                  "stages": st.one_of(st.dictionaries(st.sampled_from(["a", "b", "c", "1x"]),
                                                      stage, max_size=4), values),
                  "description": values})


@FUZZ
@given(st.text(max_size=400))
def test_arbitrary_text(root: Path, text: str) -> None:
    _parse(text, root)


@FUZZ
@given(documents, st.lists(st.text(max_size=15), max_size=3))
def test_structured_documents_and_overrides(root: Path, doc: dict[str, Any],
                                            sets: list[str]) -> None:
    _parse(yaml.safe_dump(doc, allow_unicode=True), root, sets)


@FUZZ
@given(st.binary(max_size=200))
def test_arbitrary_bytes_as_text(root: Path, data: bytes) -> None:
    _parse(data.decode("utf-8", errors="replace"), root)


def test_yaml_bombs_and_tags(root: Path) -> None:
    for text in ["!!python/object:os.system {}\n", "a: &a [*a]\n", "[" * 5000,
                 "work: !!binary aGVsbG8=\nstages: {}\n", "? [a]\n: b\n",
                 "work: w\nstages:\n  s: {command: x, outputs: [o], params: {p: 1.0e+400}}\n"]:
        with pytest.raises(PedcliError):
            parse_pipeline(text, Path("fuzz.yaml"), root=root)
