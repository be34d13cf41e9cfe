"""A train stage's known outputs follow its options: --no-ranking drops the ranking files,
--no-model the model file; a no-model stage needs no ``outputs`` list and stays up to date."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pedcli.pipeline import load_pipeline
from pedcli.pipeline.engine import plan
from pedcli.pipeline.outputs import command_outputs
from tests.gapmodel.conftest import synthetic_gaps
from tests.pipeline.test_cli_run import pedcli

REPO = Path(__file__).resolve().parents[2]
METRICS = ("classifier_metrics.json", "classifier_metrics.csv", "classifier_metrics.md",
           "reliability_diagram.png", "params.json")
RANKING = ("feature_ranking.csv", "feature_ranking.json")
MODEL = "gap_model.skops"
# the six train stages of the main job that write no model, and the one whose model is read
NO_MODEL_STAGES = ("sim-train", "vr-participant", "vr-crossing", "vr-random-causal",
                   "vr-participant-causal", "vr-crossing-causal")


@pytest.mark.parametrize(("options", "expected"), [
    ([], {*METRICS, *RANKING, MODEL}),
    (["--no-ranking"], {*METRICS, MODEL}),
    (["--no-model"], {*METRICS, *RANKING}),
    (["--no-ranking", "--no-model"], set(METRICS)),
    (["--no-model", "--models", "logreg", "--no-ranking"], set(METRICS)),
])
def test_train_outputs_follow_its_options(options: list[str], expected: set[str]) -> None:
    files = command_outputs(["train", "gaps.csv", "--out", "m", *options])
    assert files is not None and set(files) == expected and len(files) == len(expected)
    # the other commands are not affected by train's options
    assert MODEL not in (command_outputs(["predict", "t", "--no-model"]) or ())


def test_main_job_train_stages_and_their_dry_run(tmp_path: Path) -> None:
    """paper.yaml's no-model stages declare no outputs: pedcli's list has no model for them,
    vr-random (read by dut-predict) keeps its model; the dry run lists those files."""
    (tmp_path / "gaps.csv").write_text("x\n")
    (tmp_path / "dut").mkdir()
    (tmp_path / "dut" / "clip.csv").write_text("x\n")
    yaml = REPO / "pipelines" / "paper.yaml"
    assert "outputs:" not in yaml.read_text()
    p = load_pipeline(yaml, overrides=["vavi=gaps.csv", "dut=dut", "work=w"], root=tmp_path)
    rows = {r.stage: r for r in plan(p)}
    for name in NO_MODEL_STAGES:
        names = [o.name for o in p.stages[name].outputs]
        assert names == list(METRICS), name
        out = p.stages[name].out
        assert out is not None
        assert rows[name].outputs == [f"{out.relative_to(tmp_path)}/{f}" for f in METRICS]
    random = p.stages["vr-random"]
    assert {o.name for o in random.outputs} == {*METRICS, *RANKING, MODEL}
    assert random.out is not None and random.out / MODEL in p.stages["dut-predict"].file_deps


def _statuses(work: Path) -> dict[str, str]:
    record = json.loads((work / "pipeline_run.json").read_text())
    return {s["stage"]: s["status"] for s in record["stages"]}


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())
            if p.is_file() and not p.name.startswith(".")}


def test_no_model_stage_runs_once_then_is_up_to_date(tmp_path: Path) -> None:
    """A real no-model train stage without ``outputs``: it runs and writes no model; the next
    run runs nothing, and neither does one in a work folder made while its outputs were
    listed (as paper.yaml did)."""
    synthetic_gaps().to_csv(tmp_path / "gaps.csv", index=False)
    stage = ("work: w\nstages:\n  t:\n    command: train gaps.csv --out ${out}\n"
             "    out: ${work}/model\n    deps: [gaps.csv]\n"
             "    params: {models: logreg, no-ranking: true, no-model: true}\n")
    (tmp_path / "listed.yaml").write_text(
        stage.replace("work: w", "work: old") + f"    outputs: [{', '.join(METRICS)}]\n")
    (tmp_path / "p.yaml").write_text(stage)
    (tmp_path / "p-old.yaml").write_text(stage.replace("work: w", "work: old"))
    for first, then, work in (("p.yaml", "p.yaml", "w"), ("listed.yaml", "p-old.yaml", "old")):
        ran = pedcli("run", first, "--quiet", cwd=tmp_path)
        assert ran.returncode == 0, ran.stderr
        assert _statuses(tmp_path / work) == {"t": "ran"}
        model = tmp_path / work / "model"
        before = _files(model)
        assert set(before) == set(METRICS)
        dry = pedcli("run", then, "--dry-run", cwd=tmp_path)
        assert dry.returncode == 0 and "would run" not in dry.stdout, dry.stdout
        assert " model/ (5 files)" in dry.stdout and "up to date" in dry.stdout
        again = pedcli("run", then, "--quiet", cwd=tmp_path)
        assert again.returncode == 0, again.stderr
        assert _statuses(tmp_path / work) == {"t": "up to date"}
        assert _files(model) == before
