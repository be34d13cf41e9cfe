"""Independent stages side by side (`jobs:` / `--jobs N`): same outputs as one at a time,
whole outputs, failures, the run record."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from pedcli.errors import PipelineError
from pedcli.pipeline import Pipeline, engine
from pedcli.pipeline.status import FAILED, NOT_RUN, RAN, UP_TO_DATE
from tests.benchmarks.scripts import load_script
from tests.pipeline.helpers import CHAIN, PROGRAM, calls, snapshot

ALL = ["ingest", "features", "train", "predict", "evaluate", "compare"]


def _rows(p: Pipeline, jobs: int, **kw: object) -> dict[str, engine.StageStatus]:
    rows = engine.run(p, program=PROGRAM, quiet=True, jobs=jobs, **kw)  # type: ignore[arg-type]
    return {r.stage: r for r in rows}


def test_two_jobs_run_train_and_compare_together_with_identical_outputs(
        project: Path, load: Callable[..., Pipeline], monkeypatch: pytest.MonkeyPatch) -> None:
    _rows(load(), jobs=1)
    one_at_a_time = snapshot(project / "w")
    calls(project)
    monkeypatch.setenv("FAKE_PEDCLI_SLEEP_TRAIN", "1")
    monkeypatch.setenv("FAKE_PEDCLI_SLEEP_COMPARE", "1")
    rows = _rows(load(), jobs=2, force=True)
    assert {n: r.status for n, r in rows.items()} == dict.fromkeys(ALL, RAN)
    assert snapshot(project / "w") == one_at_a_time
    train, compare = rows["train"], rows["compare"]
    assert train.start_s is not None and compare.start_s is not None
    assert train.end_s is not None and compare.end_s is not None
    assert compare.start_s < train.end_s and train.start_s < compare.end_s  # they overlapped
    for name, r in rows.items():  # every stage after the stages it reads
        for up in load().stages[name].upstream:
            assert rows[up].end_s is not None and r.start_s is not None
            assert rows[up].end_s <= r.start_s
    order = calls(project)
    assert order.index("features") < order.index("train") and order.index("train") < \
        order.index("predict") < order.index("evaluate")
    # up-to-date checks are those of one stage at a time
    assert {n: r.status for n, r in _rows(load(), jobs=2).items()} == \
        dict.fromkeys(ALL, UP_TO_DATE)
    status = {n: r.status for n, r in _rows(load("train.param=5"), jobs=2).items()}
    assert status == {"ingest": UP_TO_DATE, "features": UP_TO_DATE, "train": RAN,
                      "predict": RAN, "evaluate": RAN, "compare": UP_TO_DATE}


def test_a_failure_starts_nothing_new_and_lets_running_stages_finish(
        project: Path, load: Callable[..., Pipeline], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FAKE_PEDCLI_SLEEP_TRAIN", "1")
    monkeypatch.setenv("FAKE_PEDCLI_FAIL", "compare")
    with pytest.raises(engine.StageFailedError) as info:
        _rows(load(), jobs=2)
    assert str(info.value).endswith("stage 'compare' failed: exit 2: error: w/features: "
                                    "broken input")
    status = {r.stage: r.status for r in info.value.rows}
    assert status == {"ingest": RAN, "features": RAN, "train": RAN, "predict": NOT_RUN,
                      "evaluate": NOT_RUN, "compare": FAILED}
    assert "done train" in (project / "calls.log").read_text()
    calls(project)
    monkeypatch.delenv("FAKE_PEDCLI_FAIL")
    monkeypatch.delenv("FAKE_PEDCLI_SLEEP_TRAIN")
    status = {n: r.status for n, r in _rows(load(), jobs=2).items()}
    assert status == {"ingest": UP_TO_DATE, "features": UP_TO_DATE, "train": UP_TO_DATE,
                      "predict": RAN, "evaluate": RAN, "compare": RAN}


def test_each_stage_output_is_printed_whole(project: Path, load: Callable[..., Pipeline],
                                            monkeypatch: pytest.MonkeyPatch,
                                            capfd: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("FAKE_PEDCLI_CHATTER", "40")
    engine.run(load(), program=PROGRAM, jobs=2)
    out, err = capfd.readouterr()
    for text in (out, err):
        tags = [m.group(1) for m in re.finditer(r"^(\w+) \d+$", text, re.M)]
        assert sorted(set(tags)) == sorted(ALL)
        blocks = [t for i, t in enumerate(tags) if i == 0 or tags[i - 1] != t]
        assert len(blocks) == len(ALL), blocks  # one unbroken block per stage
    assert len(re.findall(r"^--- stage \w+: [\d.]+ s ---$", err, re.M)) == len(ALL)


def test_jobs_key_and_option(project: Path, load: Callable[..., Pipeline]) -> None:
    (project / "par.yaml").write_text(CHAIN.replace("work: w\n", "work: w\njobs: 2\n"))
    p = load(name="par.yaml")
    assert p.jobs == 2 and load().jobs == 1
    rows = engine.run(p, program=PROGRAM, quiet=True)
    record = json.loads(engine.write_run_record(p, rows).read_text())
    assert record["jobs"] == 2
    assert all(s["start_s"] is not None and s["end_s"] >= s["start_s"]
               for s in record["stages"])
    assert json.loads(engine.write_run_record(p, rows, jobs=1).read_text())["jobs"] == 1


@pytest.mark.parametrize("value", ["0", "two", "1.5", "true", "-1"])
def test_bad_jobs_value_is_one_error(project: Path, load: Callable[..., Pipeline],
                                     value: str) -> None:
    (project / "bad.yaml").write_text(CHAIN.replace("work: w\n", f"work: w\njobs: {value}\n"))
    with pytest.raises(PipelineError, match=r"'jobs' must be a whole number of stages"):
        load(name="bad.yaml")


def test_bench_pipeline_critical_path() -> None:
    bench = load_script("benchmarks/bench_pipeline.py")
    ups = {"a": (), "b": ("a",), "c": ("a",), "d": ("b", "c"), "e": ()}
    assert bench.critical_path(ups, {"a": 1, "b": 5, "c": 2, "d": 1, "e": 6}) == \
        (["a", "b", "d"], 7.0)
    assert bench.critical_path(ups, {"a": 1, "b": 1, "c": 2, "d": 1, "e": 6}) == (["e"], 6.0)
