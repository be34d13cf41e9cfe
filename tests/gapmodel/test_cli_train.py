"""`pedcli train` on the command line: outputs, tables, one-line errors with exit code 2."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest

from pedcli.cli import main
from tests.gapmodel.conftest import synthetic_gaps


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def _run(capsys):
    """Run ``pedcli train ARGS`` in-process with the CLI's error policy."""

    def run(*args: str) -> Result:
        code = 0
        try:
            main(["train", *args])
        except SystemExit as exc:
            code = int(exc.code or 0)
        out = capsys.readouterr()
        return Result(code, out.out, out.err)

    return run


def test_train_command_prints_tables_and_writes_outputs(tmp_path, _run):
    df = synthetic_gaps(40, participants=2, seed=1)
    df.to_csv(tmp_path / "g.csv", index=False)
    out = tmp_path / "model"
    r = _run(str(tmp_path / "g.csv"), "--out", str(out), "--seed", "3", "--models",
             "svm,logreg", "--features", "av_distance_m,av_speed_mps,cw_distance_m")
    assert r.returncode == 0, r.stderr
    assert "Table III" in r.stdout and "Table IV" in r.stdout
    assert "Protocol: random stratified 80%/20% split" in r.stdout
    m = json.loads((out / "classifier_metrics.json").read_text())
    assert m["protocol"]["seed"] == 3
    assert m["protocol"]["features"] == ["av_distance_m", "av_speed_mps", "cw_distance_m"]
    assert set(m["models"]) == {"svm", "logreg"}
    params = json.loads((out / "params.json").read_text())
    assert params["stage"] == "train" and len(params["input_sha256"]) == 64


def test_bad_inputs_are_one_line_errors(tmp_path, _run):
    synthetic_gaps(40).drop(columns=["av_speed_mps"]).to_csv(tmp_path / "g.csv", index=False)
    r = _run(str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--quiet")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0
    assert "g.csv" in r.stderr and "av_speed_mps" in r.stderr
    r = _run(str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--models", "svm,forest")
    assert r.returncode == 2 and "forest" in r.stderr
    assert not (tmp_path / "m").exists()


def test_huge_values_and_missing_causal_columns_are_one_line_errors(tmp_path, _run):
    df = synthetic_gaps(40)
    df.loc[2, "wait_time_s"] = 1e300
    df.to_csv(tmp_path / "g.csv", index=False)
    r = _run(str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--quiet")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "g.csv" in r.stderr and "wait_time_s" in r.stderr and "Traceback" not in r.stderr
    synthetic_gaps(40).to_csv(tmp_path / "g.csv", index=False)
    r = _run(str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--causal-wait")
    assert r.returncode == 2 and "--causal-wait" in r.stderr and "actual_gap_s" in r.stderr
    r = _run(str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--split", "crossing")
    assert r.returncode == 2 and "crossing_id" in r.stderr
    assert not (tmp_path / "m").exists()


def test_no_model_option_writes_no_model_file_and_says_so(tmp_path, _run):
    synthetic_gaps(40, participants=2, seed=1).to_csv(tmp_path / "g.csv", index=False)
    out = tmp_path / "model"
    r = _run(str(tmp_path / "g.csv"), "--out", str(out), "--models", "svm", "--no-ranking",
             "--no-model")
    assert r.returncode == 0, r.stderr
    assert not (out / "gap_model.skops").exists() and (out / "classifier_metrics.json").is_file()
    assert "no model file (--no-model)" in " ".join(r.stdout.split())
    assert json.loads((out / "params.json").read_text())["save_model"] is False
    r = _run(str(tmp_path / "g.csv"), "--out", str(out), "--models", "svm", "--no-ranking",
             "--no-model", "--json")
    assert r.returncode == 0 and "gap_model.skops" not in json.loads(r.stdout)["files"]


@pytest.mark.parametrize(("options", "imports_skops"), [([], True), (["--no-model"], False)])
def test_a_no_model_run_never_imports_skops(tmp_path, options, imports_skops):
    """skops.io costs a train stage ~1 CPU-s to import (it walks every scikit-learn
    estimator); a run that writes no model must not pay it (six stages of the main job)."""
    import subprocess
    import sys
    from pathlib import Path

    synthetic_gaps(40, participants=2, seed=1).to_csv(tmp_path / "g.csv", index=False)
    args = [str(tmp_path / "g.csv"), "--out", str(tmp_path / "m"), "--models", "svm",
            "--no-ranking", "--quiet", *options]
    code = ("import sys\nfrom pedcli.cli import main\n"
            f"main(['train', *{args!r}])\nprint('skops' in sys.modules)")
    repo = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code], cwd=repo, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-1] == str(imports_skops)
    assert (tmp_path / "m" / "gap_model.skops").exists() == imports_skops
