"""The simulator parameter file is range-checked against its JSON Schema at load."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pedcli.errors import ParameterError
from pedcli.simulate.decision import load_params
from pedcli.simulate.params_schema import schema_path, schema_text
from tests.conftest import REPO


def _write(tmp_path: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    params = load_params()
    edit(params)
    p = tmp_path / "params.json"
    p.write_text(json.dumps(params))
    return p


def test_the_packaged_parameters_pass_and_the_schema_file_is_current():
    assert load_params()["task"]["crossings"] == 6
    path = schema_path()
    assert path.read_text(encoding="utf-8") == schema_text(), (
        f"{path} is stale: run python -m pedcli.simulate.params_schema")


@pytest.mark.parametrize(("edit", "key", "found"), [
    (lambda p: p["pedestrian"].update(accel_mps2=99), "pedestrian.accel_mps2", "99"),
    (lambda p: p["sensors"].update(tracker_drop_prob=-0.1), "sensors.tracker_drop_prob", "-0.1"),
    (lambda p: p["task"].update(crossings=2.5), "task.crossings", "2.5"),
    (lambda p: p["pedestrian"]["waiting"].update(creep_prob=True), "waiting.creep_prob", "true"),
    (lambda p: p["pedestrian"]["waiting"].update(creep_length_range_m=[1.0, 0.2]),
     "waiting.creep_length_range_m", "[1.0, 0.2]"),
    (lambda p: p["task"].update(spawn_gaps_s=[]), "task.spawn_gaps_s", "[]"),
    (lambda p: p["task"].update(spawn_gap_probs=[1.0]), "task.spawn_gap_probs", "[1.0]"),
    (lambda p: p["task"].update(spawn_gap_probs=[0.5, 0.6]), "task.spawn_gap_probs",
     "[0.5, 0.6]"),
    (lambda p: p["decision"]["fit"].update(coefficients=[1.0]), "decision.fit.coefficients",
     "[1.0]"),
])
def test_a_bad_value_names_the_file_and_the_key(tmp_path, edit, key, found):
    p = _write(tmp_path, edit)
    with pytest.raises(ParameterError) as exc:
        load_params(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and key in msg and f"found {found}" in msg, msg


def test_missing_and_unknown_keys_are_named(tmp_path):
    p = _write(tmp_path, lambda d: d["task"].pop("dt_s"))
    with pytest.raises(ParameterError, match=r"missing task\.dt_s"):
        load_params(p)
    p = _write(tmp_path, lambda d: d["sensors"]["gaze"].update(blink_rate=1.0))
    with pytest.raises(ParameterError, match=r"unknown key sensors\.gaze\.blink_rate"):
        load_params(p)


def test_nan_is_refused_and_the_cli_says_so_in_one_line(tmp_path):
    p = _write(tmp_path, lambda d: d["sensors"].update(tracker_noise_sd_m="@@"))
    p.write_text(p.read_text().replace('"@@"', "NaN"))
    with pytest.raises(ParameterError, match="NaN"):
        load_params(p)
    bad = _write(tmp_path, lambda d: d["pedestrian"].update(decel_mps2=0))
    out = subprocess.run([sys.executable, "-m", "pedcli", "simulate", "-n", "1", "--params",
                          str(bad), "--out", str(tmp_path / "o"), "--quiet"], cwd=REPO,
                         capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().count("\n") == 0
    assert str(bad) in out.stderr and "pedestrian.decel_mps2" in out.stderr
    assert not (tmp_path / "o").exists()
