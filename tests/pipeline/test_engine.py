"""The doit-backed engine: what reruns, what is skipped, failures, --force/--only/--dry-run."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from pedcli.errors import PipelineError
from pedcli.pipeline import Pipeline, engine
from pedcli.pipeline.status import FAILED, NOT_RUN, RAN, UP_TO_DATE, WOULD_RUN
from tests.pipeline.helpers import PROGRAM, calls, snapshot

ALL = ["ingest", "features", "train", "predict", "evaluate", "compare"]


def _run(p: Pipeline, **kw: object) -> dict[str, str]:
    rows = engine.run(p, program=PROGRAM, quiet=True, **kw)  # type: ignore[arg-type]
    return {r.stage: r.status for r in rows}


def test_first_run_runs_everything_in_order(project: Path, load: Callable[..., Pipeline]) -> None:
    status = _run(load())
    assert status == dict.fromkeys(ALL, RAN)
    order = calls(project)
    assert sorted(order) == sorted(ALL)
    assert order.index("ingest") < order.index("features") < order.index("train") \
        < order.index("predict") < order.index("evaluate")
    assert order.index("features") < order.index("compare")
    # predict really read the model's output
    assert "tag=train" in (project / "w/predictions/result.txt").read_text()


def test_second_run_skips_all_fast_and_leaves_outputs_identical(
        project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    before = snapshot(project / "w")
    t0 = time.perf_counter()
    status = _run(load())
    elapsed = time.perf_counter() - t0
    assert status == dict.fromkeys(ALL, UP_TO_DATE)
    assert calls(project) == []
    assert snapshot(project / "w") == before
    assert elapsed < 3.0


def test_changing_a_train_parameter_reruns_train_and_after_only(
        project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    before = snapshot(project / "w")
    status = _run(load("train.param=99"))
    assert calls(project) == ["train", "predict", "evaluate"]
    assert status == {"ingest": UP_TO_DATE, "features": UP_TO_DATE, "train": RAN,
                      "predict": RAN, "evaluate": RAN, "compare": UP_TO_DATE}
    after = snapshot(project / "w")
    for folder in ("tracks", "features", "comparison"):
        assert {k: v for k, v in after.items() if k.startswith(folder)} == \
            {k: v for k, v in before.items() if k.startswith(folder)}
    assert after["model/result.txt"] != before["model/result.txt"]
    # a variable override reaches the same parameter the same way; back to 7 reruns again
    assert _run(load("seed=99"))["train"] == UP_TO_DATE
    assert _run(load())["train"] == RAN


def test_input_content_not_timestamp_decides(project: Path,
                                             load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    log = project / "logs" / "s1.csv"
    st = log.stat()
    os.utime(log, (st.st_atime + 10, st.st_mtime + 10))  # touched, same content
    assert _run(load()) == dict.fromkeys(ALL, UP_TO_DATE)
    assert calls(project) == []
    log.write_text("t_s,x\n0,5\n", encoding="utf-8")  # same size, new content
    status = _run(load())
    assert status["ingest"] == RAN
    assert set(calls(project)) == set(ALL)


def test_upstream_rerun_with_identical_output_does_not_cascade(
        project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    # a stage rerun (forced) writes byte-identical outputs: later stages stay up to date
    status = _run(load(), only="features", force=True)
    assert status == {"features": RAN}
    assert _run(load()) == dict.fromkeys(ALL, UP_TO_DATE)
    assert calls(project) == ["features"]


def test_missing_output_reruns_its_stage(project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    (project / "w/model/params.json").unlink()
    status = _run(load())
    assert status["train"] == RAN
    assert calls(project) == ["train"]  # same bytes again: predict is not stale
    assert (project / "w/model/params.json").exists()


def test_pedcli_version_change_reruns(project: Path, load: Callable[..., Pipeline],
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    _run(load())
    calls(project)
    monkeypatch.setattr(engine, "__version__", "9.9.9")
    plan = {r.stage: r for r in engine.plan(load())}
    assert all(r.status == WOULD_RUN for r in plan.values())
    assert "pedcli version" in plan["ingest"].reason
    _run(load())
    assert set(calls(project)) == set(ALL)


def test_dry_run_lists_reasons_and_runs_nothing(project: Path,
                                                load: Callable[..., Pipeline]) -> None:
    rows = engine.plan(load())
    assert [r.status for r in rows] == [WOULD_RUN] * len(ALL)
    assert "never ran" in rows[0].reason
    assert calls(project) == [] and not (project / "w").exists()
    _run(load())
    calls(project)
    (project / "logs" / "s2.csv").write_text("t_s,x\n0,3\n", encoding="utf-8")
    plan = {r.stage: r for r in engine.plan(load())}
    assert plan["ingest"].status == WOULD_RUN and "logs/s2.csv" in plan["ingest"].reason
    assert plan["features"].status == WOULD_RUN and "after ingest" in plan["features"].reason
    assert calls(project) == []
    # alone, compare reads the features as they are now: nothing changed for it
    assert {r.stage: r.status for r in engine.plan(load(), only="compare")} == \
        {"compare": UP_TO_DATE}


def test_force_reruns_everything(project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    calls(project)
    assert _run(load(), force=True) == dict.fromkeys(ALL, RAN)
    assert len(calls(project)) == len(ALL)


def test_only_runs_one_stage(project: Path, load: Callable[..., Pipeline]) -> None:
    with pytest.raises(PipelineError, match="no such stage"):
        _run(load(), only="nope")
    with pytest.raises(PipelineError, match=r"--only train: its input w/features/result\.txt "
                       r"does not exist \(run the stages before it first: features\)"):
        _run(load(), only="train")
    _run(load())
    calls(project)
    assert _run(load("train.param=1"), only="train") == {"train": RAN}
    assert calls(project) == ["train"]
    assert _run(load("train.param=1")) ["predict"] == RAN


def test_stage_failure_names_the_stage_and_keeps_earlier_outputs(
        project: Path, load: Callable[..., Pipeline], monkeypatch: pytest.MonkeyPatch) -> None:
    _run(load())
    calls(project)
    before = snapshot(project / "w")
    monkeypatch.setenv("FAKE_PEDCLI_FAIL", "train")
    with pytest.raises(engine.StageFailedError) as info:
        _run(load("train.param=3"))
    err = info.value
    assert "stage 'train' failed" in str(err) and "broken input" in str(err)
    assert "exit 2" in str(err) and str(err).startswith(str(project / "chain.yaml"))
    rows = {r.stage: r.status for r in err.rows}
    assert rows["train"] == FAILED and rows["predict"] == NOT_RUN
    assert snapshot(project / "w") == before  # the failed stage left the old model
    monkeypatch.delenv("FAKE_PEDCLI_FAIL")
    calls(project)
    status = _run(load("train.param=3"))
    assert calls(project) == ["train", "predict", "evaluate"]
    assert status["ingest"] == UP_TO_DATE


def test_stage_that_does_not_write_its_outputs_fails(project: Path) -> None:
    text = (project / "chain.yaml").read_text().replace(
        "outputs: [result.txt]\n  evaluate", "outputs: [result.txt, missing.csv]\n  evaluate")
    (project / "bad.yaml").write_text(text)
    from pedcli.pipeline import load_pipeline
    with pytest.raises(engine.StageFailedError, match=r"stage 'predict'.*missing\.csv"):
        engine.run(load_pipeline("bad.yaml"), program=PROGRAM, quiet=True)


def test_corrupt_state_file_is_one_error(project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    (project / "w" / ".pedcli-state.json").write_text("{not json")
    with pytest.raises(PipelineError, match="state file"):
        _run(load())


def test_state_file_records_what_ran(project: Path, load: Callable[..., Pipeline]) -> None:
    _run(load())
    state = json.loads((project / "w" / ".pedcli-state.json").read_text())
    assert set(state) == set(ALL)
    assert str(project / "logs" / "s1.csv") in state["ingest"]["deps:"]


@pytest.mark.parametrize("keep_time", [False, True], ids=["edited", "edited, time kept"])
def test_an_output_edited_since_its_stage_ran_reruns_that_stage(
        keep_time: bool, project: Path, load: Callable[..., Pipeline]) -> None:
    """doit reran a stage whose output was missing, not one whose output had been edited or
    cut since: ingest stayed "up to date" and the stages after it read the edited file (a
    pipeline whose tracks lost half their rows gave features of half a session, exit 0, no
    word; reliability round 8). Now the outputs' size, time and MD5 are saved with the
    stage's success: the edited output's stage reruns (the plan shows the stages after it
    as running too), and what it writes again is what those stages read last, so they stay
    up to date."""
    _run(load())
    calls(project)
    before = snapshot(project / "w")
    target = project / "w" / "tracks" / "result.txt"
    st = target.stat()
    target.write_text(target.read_text(encoding="utf-8")[:5], encoding="utf-8")
    if keep_time:
        os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    rows = engine.plan(load())
    assert rows[0].status == WOULD_RUN
    assert rows[0].reason == "output changed since the stage wrote it: w/tracks/result.txt"
    status = _run(load())
    assert calls(project) == ["ingest"]
    assert status == {"ingest": RAN} | dict.fromkeys(ALL[1:], UP_TO_DATE)
    assert snapshot(project / "w") == before


def test_an_output_touched_but_unchanged_reruns_nothing(
        project: Path, load: Callable[..., Pipeline]) -> None:
    """Only content counts: a new modification time with the same bytes is up to date."""
    _run(load())
    calls(project)
    target = project / "w" / "features" / "result.txt"
    os.utime(target, (time.time() + 60, time.time() + 60))
    assert _run(load()) == dict.fromkeys(ALL, UP_TO_DATE)
    assert calls(project) == []
