"""A pipeline's stages write only strictly inside its work folder (resolved: no ``..``, no
symlink out), and a work folder that is a file, or lies under one, is refused before any run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pedcli.errors import PipelineError
from pedcli.pipeline import parse_pipeline
from tests.reliability.conftest import call


def _parse(root: Path, work: str = "w", out: str = "${work}/s",
           command: str = "simulate --out ${out}") -> None:
    text = (f"work: {work}\nstages:\n  s:\n    command: '{command}'\n    out: '{out}'\n"
            "    outputs: [o]\n")
    parse_pipeline(text, Path("p.yaml"), root=root)


@pytest.mark.parametrize(("out", "command", "match"), [
    ("${work}/../../escaped", "simulate --out ${out}", "must be a folder inside 'work'"),
    ("${work}/../w2/s", "simulate --out ${out}", "must be a folder inside 'work'"),
    ("/tmp/elsewhere", "simulate --out ${out}", "must be a folder inside 'work'"),
    ("${work}", "simulate --out ${out}", "must be a folder inside 'work'"),
    ("${work}/s", "simulate --out ${work}/../x", "is not the stage's out folder"),
    ("${work}/s", "simulate --out=/tmp/x", "is not the stage's out folder"),
])
def test_stage_out_outside_work_is_refused(tmp_path: Path, out: str, command: str,
                                           match: str) -> None:
    with pytest.raises(PipelineError, match=match) as info:
        _parse(tmp_path, out=out, command=command)
    assert str(info.value).startswith("p.yaml: stages.s.")


def test_stage_without_out_cannot_write_outside_work(tmp_path: Path) -> None:
    text = "work: w\nstages:\n  s: {command: 'simulate --out ../x', outputs: [w/o]}\n"
    with pytest.raises(PipelineError, match="is not inside 'work'"):
        parse_pipeline(text, Path("p.yaml"), root=tmp_path)


def test_symlink_inside_work_pointing_out_is_refused(tmp_path: Path) -> None:
    (tmp_path / "w").mkdir()
    (tmp_path / "outside").mkdir()
    (tmp_path / "w" / "s").symlink_to(tmp_path / "outside")
    with pytest.raises(PipelineError, match="symlinks followed"):
        _parse(tmp_path)


def test_valid_stage_inside_work_parses(tmp_path: Path) -> None:
    _parse(tmp_path)  # the check refuses escapes, not ordinary pipelines


@pytest.mark.parametrize("work", ["w", "w/deeper"])
def test_work_that_is_a_file_or_under_a_file_is_refused(tmp_path: Path, work: str) -> None:
    (tmp_path / "w").write_text("not a folder\n")
    with pytest.raises(PipelineError, match=r"work: '.*' (is a file|lies under)"):
        _parse(tmp_path, work=work)


def test_escaping_pipeline_runs_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.yaml").write_text(
        "work: a/b/w\nstages:\n  s:\n    command: simulate -n 1 --out ${out}\n"
        "    out: ${work}/../../escaped\n    outputs: [study.json]\n")
    result = call(["run", "p.yaml", "--quiet"], capsys)
    assert result.code == 2
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and "stages.s.out" in lines[0] and "p.yaml" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.yaml"]


@pytest.mark.parametrize("work", ["../elsewhere", "{tmp}/elsewhere", "sub/../../elsewhere"])
def test_a_pipeline_file_pointing_work_outside_its_tree_is_refused(tmp_path: Path,
                                                                  work: str) -> None:
    """work must lie inside the folder pedcli run starts in or the pipeline file's folder,
    unless the user names it (--set work=..., or --set of a variable work is made of)."""
    root = tmp_path / "proj"
    (root / "pipes").mkdir(parents=True)
    pipe = root / "pipes" / "p.yaml"
    work = work.format(tmp=tmp_path)
    text = f"work: {work}\nstages:\n  s: {{command: version, outputs: [o]}}\n"
    with pytest.raises(PipelineError, match=r"work: .* lies outside the folder pedcli run is "
                                            r"started in .*--set work=") as info:
        parse_pipeline(text, pipe, root=root)
    assert str(info.value).startswith(f"{pipe}: work: ") and "\n" not in str(info.value)
    named = parse_pipeline(text, pipe, root=root, overrides=[f"work={work}"])
    assert named.work == Path(os.path.normpath(root / work))
    via_var = ("vars: {base: results}\nwork: ${base}/w\n"
               "stages:\n  s: {command: version, outputs: [o]}\n")
    parse_pipeline(via_var, pipe, root=root)  # inside the folder pedcli run starts in
    assert parse_pipeline(via_var, pipe, root=root, overrides=[f"base={tmp_path}/x"]).work \
        == tmp_path / "x" / "w"
    beside = f"work: {root / 'pipes' / 'w'}\nstages:\n  s: {{command: version, outputs: [o]}}\n"
    parse_pipeline(beside, pipe, root=tmp_path / "elsewhere")  # in the pipeline's folder


def test_a_symlink_taking_work_out_of_the_tree_is_refused(tmp_path: Path) -> None:
    root = tmp_path / "proj"
    root.mkdir()
    (tmp_path / "outside").mkdir()
    (root / "w").symlink_to(tmp_path / "outside")
    with pytest.raises(PipelineError, match="lies outside"):
        parse_pipeline("work: w\nstages:\n  s: {command: version, outputs: [o]}\n",
                       root / "p.yaml", root=root)


def test_run_with_work_outside_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "proj").mkdir()
    monkeypatch.chdir(tmp_path / "proj")
    (tmp_path / "proj" / "p.yaml").write_text(
        "work: ../out\nstages:\n  s:\n    command: simulate -n 1 --out ${out}\n"
        "    out: ${work}/sim\n")
    result = call(["run", "p.yaml", "--quiet"], capsys)
    assert result.code == 2 and len(result.err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proj"]


@pytest.mark.slow
def test_work_beside_the_pipeline_file_with_pipeline_dir(tmp_path: Path) -> None:
    """``work: ${pipeline_dir}/w`` places work beside the pipeline file, wherever run starts
    (round 6: was "unknown variable ${pipeline_dir}"); ``${work}`` in work is refused."""
    home = tmp_path / "project" / "pipelines"
    home.mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    text = ("work: ${pipeline_dir}/w\nstages:\n  s:\n    command: 'simulate --out ${out}'\n"
            "    out: '${work}/s'\n    outputs: [o]\n")
    pipe = parse_pipeline(text, home / "p.yaml", root=tmp_path / "elsewhere")
    assert pipe.work == home / "w"
    assert pipe.stages["s"].out == home / "w" / "s"
    with pytest.raises(PipelineError, match=r"\$\{work\} cannot be used in work itself"):
        parse_pipeline(text.replace("${pipeline_dir}/w", "${work}/w"), home / "p.yaml",
                       root=tmp_path / "elsewhere")
