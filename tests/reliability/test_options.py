"""Every numeric option of every command is checked for finiteness and range while the command
line is parsed (pedcli.options.BOUNDS): one line, exit 2, nothing written."""

from __future__ import annotations

import math
import typing
from pathlib import Path
from typing import Any

import pytest
import typer.main
from hypothesis import given, settings
from hypothesis import strategies as st

from pedcli.cli import app, register_commands
from pedcli.errors import ParameterError
from pedcli.options import BOUNDS, check_option
from tests.reliability.conftest import call


def _is_number(annotation: Any) -> bool:
    """int, float, int | None, float | None."""
    return annotation in (int, float) or (
        bool(typing.get_args(annotation))
        and {a for a in typing.get_args(annotation) if a is not type(None)} <= {int, float})


def _numeric_options() -> list[tuple[str, str, Any]]:
    """(command path, option name, parameter) of every int/float option of every command."""
    found = []

    def walk(cmd: Any, path: str) -> None:
        for name, sub in getattr(cmd, "commands", {}).items():
            walk(sub, f"{path} {name}".strip())
        for p in getattr(cmd, "params", []):
            if type(p).__name__ == "TyperOption" and _is_number(p.type_descriptor.annotation):
                found.append((path, max(p.opts, key=len), p))

    register_commands([])  # every command (a run imports only its own)
    walk(typer.main.get_command(app), "")
    return found


NUMERIC = _numeric_options()


def test_every_numeric_option_has_bounds_and_is_checked() -> None:
    assert len(NUMERIC) >= 20  # predict, train, compare, simulate, ingest, features
    for command, name, param in NUMERIC:
        assert name in BOUNDS, f"{command} {name} has no range in pedcli.options.BOUNDS"
        assert param.callback is not None, f"{command} {name} is not checked while parsing"


_ARGS = {"ingest": ["logs"], "features": ["tracks"], "train": ["gaps.csv"],
         "predict": ["tracks"], "compare": ["features"], "simulate": [], "run": ["p.yaml"]}


@pytest.mark.parametrize(("command", "name"), [(c, n) for c, n, _ in NUMERIC],
                         ids=[f"{c}{n}" for c, n, _ in NUMERIC])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300", "-1e300"])
def test_non_finite_or_huge_option_is_one_line_exit_2(
        command: str, name: str, value: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out_option = [] if command == "run" else ["--out", str(out)]  # run: its pipeline's work
    argv = [command, *_ARGS[command], *out_option, name, value, "--quiet"]
    result = call(argv, capsys)
    lines = [ln for ln in result.err.splitlines() if ln.strip()]
    assert result.code == 2, result.err
    assert len(lines) == 1 and lines[0].startswith("pedcli: error: "), result.err
    assert name in lines[0] or "Invalid value" in lines[0], lines[0]
    assert "Traceback" not in result.err
    assert not out.exists()


@settings(derandomize=True, database=None)  # the same examples every run
@given(name=st.sampled_from(sorted(BOUNDS)),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                       st.integers(min_value=-(2**70), max_value=2**70)))
def test_check_option_accepts_exactly_the_finite_values_in_range(name: str,
                                                                 value: float) -> None:
    b = BOUNDS[name]
    finite = not isinstance(value, float) or math.isfinite(value)
    inside = finite and (b.low is None or value > b.low or (value == b.low and not b.low_open)) \
        and (b.high is None or value < b.high or (value == b.high and not b.high_open))
    if inside:
        assert check_option(name, value) == value
    else:
        with pytest.raises(ParameterError, match=name.replace("-", r"\-")):
            check_option(name, value)


@settings(derandomize=True, database=None)
@given(name=st.sampled_from(sorted(BOUNDS)))
def test_check_option_message_names_the_interval(name: str) -> None:
    with pytest.raises(ParameterError) as info:
        check_option(name, float("nan"))
    assert BOUNDS[name].describe() in str(info.value)
    assert check_option(name, None) is None  # an option left out is not checked


def test_library_checks_the_same_ranges(tmp_path: Path) -> None:
    """The API path (run_predict) refuses what the CLI refuses (was exit 70 for NaN)."""
    from pedcli.predict.stage import run_predict

    with pytest.raises(ParameterError, match="--horizon-s must be a finite number"):
        run_predict(tmp_path / "tracks", tmp_path / "out", models=("cv",),
                    horizon_s=float("nan"))
