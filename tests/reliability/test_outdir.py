"""Every stage's --out is checked before any work (pedcli.io.outdir.check_out), and a run's
outputs replace the previous run's as a whole (the manifest written by atomic_outputs)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from pedcli.errors import ParameterError
from pedcli.io.outdir import MANIFEST, check_out
from tests.gapmodel.conftest import synthetic_gaps
from tests.reliability.conftest import call

# the command line of each stage, reading INPUT (an existing folder or file under tmp)
Stage = Callable[[Path], list[str]]
STAGES: dict[str, Stage] = {
    "ingest": lambda i: ["ingest", str(i)],
    "features": lambda i: ["features", str(i)],
    "train": lambda i: ["train", str(i / "gaps.csv"), "--no-ranking"],
    "predict": lambda i: ["predict", str(i), "--models", "cv"],
    "evaluate": lambda i: ["evaluate", str(i / "predictions.parquet")],
    "compare": lambda i: ["compare", str(i), "--bootstrap", "0"],
    "report": lambda i: ["report", str(i)],
    "convert dut": lambda i: ["convert", "dut", str(i)],
    "convert dut-breakdown": lambda i: ["convert", "dut-breakdown", str(i)],
    "simulate": lambda i: ["simulate", "-n", "1", "--params", str(i / "params.json")],
}


ROOTS = ("report", "convert dut-breakdown")  # search a results folder that may hold --out
FILE_INPUT = ("train", "evaluate", "simulate")  # read a file of the input folder


def _input(tmp: Path) -> Path:
    """An input folder holding one file of every kind the stages above name."""
    folder = tmp / "input folder é"
    folder.mkdir()
    for name in ("gaps.csv", "predictions.parquet", "params.json", "pedestrians.parquet"):
        (folder / name).write_text("stands for an input\n")
    return folder


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _refused(argv: list[str], out: str, needle: str, tmp: Path,
             capsys: pytest.CaptureFixture[str]) -> None:
    before = _listing(tmp)
    result = call([*argv, "--out", out, "--quiet"], capsys)
    lines = [ln for ln in result.err.splitlines() if ln.strip()]
    assert result.code == 2, result.err
    assert len(lines) == 1 and lines[0].startswith("pedcli: error: "), result.err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in result.err
    assert _listing(tmp) == before  # nothing written, nothing removed, no staging left
    assert not [p for p in tmp.rglob("*.partial")]


OUT_CASES: dict[str, tuple[Callable[[Path, Path], str], str]] = {
    "out is an existing file": (lambda t, i: str(_file(t)), "is a file, not a folder"),
    "out lies under a file": (lambda t, i: str(_file(t) / "sub"), "which is a file"),
    "out is the input": (lambda t, i: str(i), "--out is the input"),
    "out holds the input": (lambda t, i: str(t), "holds the"),
    "out inside the input folder": (lambda t, i: str(i / "out"), "inside"),
    "out is a symlink to the input": (lambda t, i: str(_link(t, i)), "--out is the input"),
    # round 6: pedcli made the folder a dangling link points at (outside what was named)
    "out is a dangling symlink": (lambda t, i: str(_dangling(t)), "which does not exist"),
    "out lies under a dangling symlink": (lambda t, i: str(_dangling(t) / "sub"),
                                          "which does not exist"),
}


def _file(tmp: Path) -> Path:
    p = tmp / "a file.txt"
    if not p.exists():
        p.write_text("not a folder\n")
    return p


def _dangling(tmp: Path) -> Path:
    link = tmp / "dangling link"
    if not link.is_symlink():
        link.symlink_to(tmp / "made elsewhere", target_is_directory=True)
    return link


def _link(tmp: Path, target: Path) -> Path:
    link = tmp / "link to input"
    link.symlink_to(target, target_is_directory=True)
    return link


@pytest.mark.parametrize("stage", sorted(STAGES))
@pytest.mark.parametrize("case", sorted(OUT_CASES))
def test_bad_out_is_refused_before_any_work(stage: str, case: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    if case == "out inside the input folder" and stage in (*ROOTS, *FILE_INPUT):
        pytest.skip("allowed: beside an input file, or in a results folder it searches")
    inp = _input(tmp_path)
    make_out, needle = OUT_CASES[case]
    out = make_out(tmp_path, inp)
    if needle == "--out is the input":  # the folder given as the input, or holding it
        needle = ("results folder" if stage in ROOTS
                  else "holds the input" if stage in FILE_INPUT else needle)
    _refused(STAGES[stage](inp), out, needle, tmp_path, capsys)


def _manifest(folder: Path, stage: str, files: list[str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for f in files:
        (folder / f).write_text("an earlier output\n")
    (folder / MANIFEST).write_text(json.dumps({"stage": stage, "files": files}))


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_out_holding_another_stages_outputs_is_refused(stage: str, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    inp = _input(tmp_path)
    other = "features" if stage != "features" else "ingest"
    _manifest(tmp_path / "theirs", other, ["params.json"])
    _refused(STAGES[stage](inp), str(tmp_path / "theirs"), f"outputs of `pedcli {other}`",
             tmp_path, capsys)
    # nor inside another stage's output folder
    _refused(STAGES[stage](inp), str(tmp_path / "theirs" / "mine"), "output folder of",
             tmp_path, capsys)


def test_compare_out_equal_to_its_features_folder_keeps_params_json(
        valid: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The reported data loss: `compare F --out F` overwrote the features stage's params.json."""
    features = tmp_path / "features"
    features.mkdir()
    for p in valid["features"].iterdir():
        (features / p.name).write_bytes(p.read_bytes())
    _refused(["compare", str(features), "--bootstrap", "0"], str(features), "--out is the input",
             tmp_path, capsys)


def test_unwritable_out_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    parent = tmp_path / "read-only"
    parent.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: (Path(p) != parent
                                                       and real_access(p, mode)))
    with pytest.raises(ParameterError, match="permission denied"):
        check_out(parent / "out", "train")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in a read-only folder")
def test_read_only_out_is_one_line_exit_2(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    inp = _input(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        _refused(STAGES["simulate"](inp), str(ro / "out"), "permission denied", tmp_path, capsys)
    finally:
        ro.chmod(0o755)


# --------------------------------------------------------------------------- stale outputs

def test_simulate_fewer_participants_removes_the_earlier_sessions(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "logs"
    args = ["simulate", "--conditions", "normal", "--crossings", "1", "--out", str(out),
            "--quiet"]
    assert call([*args, "-n", "2"], capsys).code == 0
    assert (out / "p02-normal.mcap").is_file()
    assert call([*args, "-n", "1"], capsys).code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST, "p01-normal.mcap", "params.json", "simulation.json"]
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest == {"stage": "simulate",
                        "files": ["p01-normal.mcap", "params.json", "simulation.json"]}


def test_train_without_ranking_removes_the_earlier_ranking(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    synthetic_gaps(80, seed=1).to_csv(a, index=False)
    synthetic_gaps(80, seed=2).to_csv(b, index=False)
    out = tmp_path / "model"
    base = ["train", "--models", "logreg", "--out", str(out), "--quiet"]
    assert call([base[0], str(a), *base[1:]], capsys).code == 0
    assert (out / "feature_ranking.json").is_file()
    assert call([base[0], str(b), *base[1:], "--no-ranking"], capsys).code == 0
    assert not (out / "feature_ranking.json").exists()
    assert not (out / "feature_ranking.csv").exists()
    params = json.loads((out / "params.json").read_text())
    assert "b.csv" in json.dumps(params)


def test_files_pedcli_did_not_write_are_kept_with_a_warning(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "logs"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    result = call(["simulate", "-n", "1", "--conditions", "normal", "--crossings", "1",
                   "--out", str(out), "--quiet"], capsys)
    assert result.code == 0
    assert "kept 1 file(s)" in result.err and "notes.txt" in result.err
    assert (out / "notes.txt").read_text() == "mine\n"
    assert "notes.txt" not in json.loads((out / MANIFEST).read_text())["files"]


def test_unicode_and_spaces_in_paths(valid: dict[str, Path], tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "données d'entrée" / "p01 normal"
    src.parent.mkdir()
    os.symlink(valid["csv_session"], src, target_is_directory=True)
    out = tmp_path / "sortie à espaces"
    result = call(["ingest", str(src), "--out", str(out), "--quiet"], capsys)
    assert result.code == 0, result.err
    assert (out / "pedestrians.parquet").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("stage", sorted(STAGES))
def test_a_dangling_out_link_makes_no_folder_where_it_points(
        stage: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Round 6: ``--out`` a symlink to a folder that does not exist: before, every stage made
    that folder (wherever the link points) and wrote there; now refused, nothing made."""
    inp = _input(tmp_path)
    link = _dangling(tmp_path)
    result = call([*STAGES[stage](inp), "--out", str(link), "--quiet"], capsys)
    assert result.code == 2 and "which does not exist" in result.err, result.err
    assert not (tmp_path / "made elsewhere").exists()
