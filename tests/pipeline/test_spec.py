"""The pipeline file format: variables, overrides, dependencies and every kind of mistake."""

from __future__ import annotations

from pathlib import Path

import pytest

from pedcli.errors import PipelineError
from pedcli.pipeline import load_pipeline, parse_pipeline

BASE = """\
work: w
vars:
  seed: 7
  logs: logs
  tag: "${logs}-x"
stages:
  ingest:
    command: ingest ${logs} --out ${out}
    out: ${work}/tracks
    deps: [logs]
    outputs: [pedestrians.parquet, params.json]
  train:
    command: train ${work}/tracks/pedestrians.parquet --out ${out}
    out: ${work}/model
    deps: ["${work}/tracks/pedestrians.parquet"]
    params:
      seed: ${seed}
      test_size: 0.2
      models: [svm, logreg]
      strict: true
      verbose: false
    outputs: [gap_model.skops]
"""


@pytest.fixture
def root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "a.csv").write_text("x\n")
    (tmp_path / "logs" / ".hidden").write_text("x\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def parse(text: str, *sets: str, commands: tuple[str, ...] | None = None):  # type: ignore[no-untyped-def]
    return parse_pipeline(text, Path("p.yaml"), overrides=sets, commands=commands)


def test_parses_commands_params_deps_and_order(root: Path) -> None:
    p = parse(BASE, commands=("ingest", "train"))
    assert list(p.stages) == ["ingest", "train"]
    ing, tr = p.stages["ingest"], p.stages["train"]
    assert ing.argv == ("ingest", "logs", "--out", "w/tracks")
    assert ing.file_deps == (root / "logs" / "a.csv",)  # hidden files are not inputs
    assert ing.outputs == (root / "w/tracks/pedestrians.parquet", root / "w/tracks/params.json")
    assert tr.argv == ("train", "w/tracks/pedestrians.parquet", "--out", "w/model",
                       "--seed", "7", "--test-size", "0.2", "--models", "svm",
                       "--models", "logreg", "--strict")
    assert tr.upstream == ("ingest",)
    assert p.variables == {"seed": "7", "logs": "logs", "tag": "logs-x"}
    assert p.state_file == root / "w" / ".pedcli-state.json"


def test_stage_order_follows_dependencies_not_file_order(root: Path) -> None:
    text = BASE.replace("stages:\n", "stages:\n  late:\n    command: report ${work}/model\n"
                        "    deps: [\"${work}/model\"]\n    outputs: [w/r/report.md]\n")
    p = parse(text)
    assert list(p.stages) == ["ingest", "train", "late"]
    assert p.stages["late"].upstream == ("train",)
    assert p.stages["late"].file_deps == (root / "w/model/gap_model.skops",)
    assert p.downstream("ingest") == ["train", "late"]


def test_set_overrides_variables_and_params(root: Path) -> None:
    p = parse(BASE, "seed=11", "train.test_size=0.3", "train.repeats=5", "logs=logs")
    argv = p.stages["train"].argv
    assert argv[argv.index("--seed") + 1] == "11"
    assert argv[argv.index("--test-size") + 1] == "0.3"
    assert argv[-2:] == ("--repeats", "5")
    assert parse(BASE, "work=elsewhere").work == root / "elsewhere"


@pytest.mark.parametrize(("sets", "match"), [
    (["nope=1"], "--set nope: no such variable"),
    (["x.y=1"], "no stage named 'x'"),
    (["seed"], "expected key=value"),
    (["a.b.c=1"], "variable name or stage.param"),
    (["=3"], "expected key=value"),
])
def test_bad_overrides(root: Path, sets: list[str], match: str) -> None:
    with pytest.raises(PipelineError, match=match):
        parse(BASE, *sets)


@pytest.mark.parametrize(("text", "match"), [
    ("", "expected a mapping"),
    ("- a\n- b\n", "expected a mapping"),
    ("work: w\n", "missing required key 'stages'"),
    ("stages: {a: {command: x, outputs: [o]}}\n", "missing required key 'work'"),
    ("work: w\nstages: {}\nextra: 1\n", "unknown key 'extra' in the pipeline"),
    ("work: w\nstages: {}\n", "non-empty mapping"),
    ("work: w\nstages:\n  a: {command: x, outputs: [o], outptus: [p]}\n",
     "unknown key 'outptus' in stage 'a'"),
    ("work: w\nstages:\n  a: {outputs: [o]}\n", "stages.a: missing required key 'command'"),
    ("work: w\nstages:\n  a: {command: x}\n", "missing required key 'outputs'"),
    ("work: w\nstages:\n  a: {command: x, outputs: []}\n", "at least one file"),
    ("work: w\nstages:\n  a: {command: '', outputs: [o]}\n", "empty command"),
    ("work: w\nstages:\n  a: {command: '--x', outputs: [o]}\n", "must start with"),
    ("work: w\nstages:\n  a: {command: run p.yaml, outputs: [o]}\n", "cannot run 'pedcli run'"),
    ("work: w\nstages:\n  a: {command: 'x \"unclosed', outputs: [o]}\n", "stages.a.command"),
    ("work: w\nstages:\n  a: {command: x, outputs: [o]}\n  a: {command: y, outputs: [p]}\n",
     "duplicated key 'a'"),
    # aliases repeating aliases (10^9 values): refused before anything walks the document
    ("a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi",
                                                                    strict=True))
     + "work: w\nstages: {s: {command: x, outputs: [o]}}\n", "aliases expand it"),
    ("work: w\nstages:\n  1a: {command: x, outputs: [o]}\n", "not a valid stage name"),
    ("work: w\nstages:\n  a: {command: 'x ${nope}', outputs: [o]}\n",
     r"unknown variable \$\{nope\}"),
    ("work: w\nstages:\n  a: {command: 'x ${out}', outputs: [o]}\n", "only defined in a stage"),
    ("work: w\nstages:\n  a: {command: 'x ${bad', outputs: [o]}\n", "unclosed"),
    ("work: w\nvars: {a: '${b}', b: '${a}'}\nstages:\n  s: {command: 'x ${a}', outputs: [o]}\n",
     "cycle: a -> b -> a"),
    ("work: w\nvars: {work: x}\nstages:\n  s: {command: x, outputs: [o]}\n", "built in"),
    ("work: w\nvars: {v: [1, 2]}\nstages:\n  s: {command: x, outputs: [o]}\n",
     "vars.v: expected a text or number"),
    ("work: w\nvars: {v: null}\nstages:\n  s: {command: x, outputs: [o]}\n",
     "vars.v: no value; give one with --set v=VALUE"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o], params: {p: {a: 1}}}\n",
     "stages.s.params.p"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o], params: [1]}\n", "stages.s.params"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o], deps: [missing]}\n",
     "'missing' does not exist and no stage writes it"),
    ("work: w\nstages:\n  s: {command: x, out: w/s, outputs: [../o]}\n", "inside the stage's out"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o, o]}\n", "listed twice"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o]}\n  t: {command: y, outputs: [o]}\n",
     "also an output of stage 's'"),
    ("work: w\nstages:\n  s: {command: x, out: w/a, outputs: [o]}\n"
     "  t: {command: y, out: w/a/b, outputs: [o]}\n", "overlaps"),
    ("work: w\nstages:\n  s: {command: x, out: w/a, outputs: [o]}\n"
     "  t: {command: y, deps: [w/a/p], outputs: [q]}\n", "not one of its declared outputs"),
    ("work: w\nstages:\n  s: {command: x, out: w/a, outputs: [o]}\n"
     "  t: {command: y, deps: [w], outputs: [q]}\n", "contains outputs of stage 's'"),
    ("work: w\nstages:\n  s: {command: x, deps: [w/.pedcli-state.json], outputs: [o]}\n",
     "state file"),
    ("work: w\nstages:\n  s: {command: x, out: '.', outputs: [o]}\n", "inside 'work'"),
    ("work: [w\n", "not valid YAML at line"),
    ("work: w\nstages:\n  s: {command: x, deps: [${work}/a], outputs: [o]}\n", "quote values"),
    ("work: 2001-02-30\nstages: {}\n", "not valid YAML"),
    ("work: w\nstages:\n  s: {command: x, outputs: [o]}\ndescription: [1]\n", "description"),
])
def test_malformed_pipelines_name_the_key(root: Path, text: str, match: str) -> None:
    with pytest.raises(PipelineError, match=match) as info:
        parse(text)
    assert str(info.value).startswith("p.yaml: ")


def test_cycles_are_named(root: Path) -> None:
    text = """\
work: w
stages:
  a: {command: x, out: w/a, deps: [w/c], outputs: [o]}
  b: {command: x, out: w/b, deps: [w/a], outputs: [o]}
  c: {command: x, out: w/c, deps: [w/b/o], outputs: [o]}
"""
    with pytest.raises(PipelineError, match="dependency cycle a -> c -> b -> a"):
        parse(text)
    with pytest.raises(PipelineError, match="dependency cycle s -> s"):
        parse("work: w\nstages:\n  s: {command: x, deps: [o], outputs: [o]}\n")


def test_required_variable_given_with_set(root: Path) -> None:
    text = "work: w\nvars: {gaps: null}\nstages:\n  s: {command: 'train ${gaps}', outputs: [o]}\n"
    assert parse(text, "gaps=logs/a.csv").stages["s"].argv == ("train", "logs/a.csv")


def test_unknown_pedcli_command(root: Path) -> None:
    with pytest.raises(PipelineError, match="unknown pedcli command 'ingest'"):
        parse(BASE, commands=("train",))
    assert parse(BASE.replace("command: ingest", "command: pedcli ingest"),
                 commands=("ingest", "train")).stages["ingest"].argv[0] == "ingest"


def test_escapes_and_list_commands(root: Path) -> None:
    text = "work: w\nstages:\n  s: {command: [x, 'a b', '$${lit}', 3], outputs: [o]}\n"
    assert parse(text).stages["s"].argv == ("x", "a b", "${lit}", "3")
    assert parse(text).stages["s"].command == "x 'a b' '${lit}' 3"


def test_load_pipeline_file_errors(root: Path) -> None:
    with pytest.raises(PipelineError, match="no such pipeline file"):
        load_pipeline(root / "none.yaml")
    (root / "pipelines").mkdir()
    with pytest.raises(PipelineError, match="pipelines: a folder, not a pipeline file"):
        load_pipeline(root / "pipelines")
    (root / "bin.yaml").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(PipelineError, match="cannot read"):
        load_pipeline(root / "bin.yaml")


def test_shipped_pipelines_parse(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parents[2]
    files = [f for f in sorted((repo / "pipelines").rglob("*.yaml"))
             if f.name in ("paper.yaml", "gaps-table.yaml", "smoke.yaml")]
    assert len(files) == 3
    (tmp_path / "sample_logs").mkdir()  # stand-ins for the inputs of a fresh clone
    (tmp_path / "sample_logs" / "s.mcap").write_bytes(b"x")
    (tmp_path / "gaps.csv").write_text("x\n")
    (tmp_path / "dut").mkdir()
    (tmp_path / "dut" / "clip.csv").write_text("x\n")
    for f in files:
        text = f.read_text()
        sets = ["gaps=gaps.csv"] if "gaps: null" in text else []
        # the main job's real data (../shared/data in a checkout) replaced by stand-ins
        sets += ["vavi=gaps.csv", "dut=dut"] if "\n  vavi:" in text else []
        p = load_pipeline(f, overrides=sets, root=tmp_path)
        assert "report" in p.stages
        assert list(p.stages)[-1] == "report"
        report = p.stages["report"]
        # the report reads every other stage's results (directly or through its inputs)
        upstream_closure = set(report.upstream)
        for name in reversed(list(p.stages)):
            if name in upstream_closure:
                upstream_closure |= set(p.stages[name].upstream)
        assert upstream_closure == set(p.stages) - {"report"}


def test_outputs_known_by_the_command(root: Path) -> None:
    text = """\
work: w
stages:
  ingest: {command: 'ingest logs --out ${out}', out: w/tracks, deps: [logs]}
  train:
    command: train ${work}/tracks/gaps.parquet --out ${out}
    out: w/model
    params: {no-ranking: true}
  dut: {command: 'convert dut logs --out ${out}', out: w/c}
  parts: {command: 'convert dut-breakdown w --out ${out}', out: w/b}
  tracks: {command: 'convert tracks logs --out ${out}', out: w/t}
  other: {command: version}
"""
    with pytest.raises(PipelineError, match=r"stages\.other: missing required key 'outputs'"):
        parse(text)
    p = parse(text.replace("version}", "version, outputs: [v.txt]}"))
    assert root / "w/tracks/sessions.parquet" in p.stages["ingest"].outputs
    train = {o.name for o in p.stages["train"].outputs}
    assert "gap_model.skops" in train and "feature_ranking.json" not in train
    assert p.stages["dut"].outputs == (root / "w/c/convert_report.json",)
    assert {o.name for o in p.stages["parts"].outputs} == {
        "dut_breakdown.json", "dut_breakdown.csv", "dut_breakdown.md"}
    assert p.stages["tracks"].outputs == (root / "w/t/convert_report.json",)
    assert p.stages["other"].outputs == (root / "v.txt",)


def test_schema_file_equals_generated() -> None:
    import json

    import jsonschema

    from pedcli.pipeline.format import schema_text
    file = Path(__file__).resolve().parents[2] / "schemas" / "pipeline.schema.json"
    assert file.read_text(encoding="utf-8") == schema_text(), (
        f"{file} is stale: run python -m pedcli.pipeline.format schemas")
    jsonschema.Draft202012Validator.check_schema(json.loads(file.read_text()))
