"""Round 4: the hostile-input generator (hostile.py) on every command.

Each command's valid input is mutated in the ways the generator knows; every run must keep
the rules: exit code 0 or 2, no traceback or stray stderr line, a refusal is one line naming
the damaged file with no output left, nothing written outside ``--out``, no output table
shorter than the valid input's without a warning, and the outcome is one its mutation
allows (``hostile.EXPECT``: e.g. a truncated file is refused or recovered with a warning,
never read silently; a BOM or reordered columns give the same outputs).

Slow (tests/slow_tests.txt): each command runs an evenly spaced sample of its cases
(about 3100 in all, 580 of them round 6's, sampled on their own; the stages that draw
figures fewer); ``PEDCLI_HOSTILE_ALL=1`` runs every case (about 50 minutes).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.reliability import hostile

# cases per command (None: all of them)
SAMPLE: dict[str, int | None] = {c: 24 for c in hostile.COMMANDS} | {
    "compare": 10, "compare-reference": 8, "report": 12, "convert-dut": 16, "run": 12,
    "evaluate": 16, "convert-tracks": 16}
if os.environ.get("PEDCLI_HOSTILE_ALL"):
    SAMPLE = dict.fromkeys(SAMPLE)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("hostile-base")
    hostile.base(root)
    return root


def _sample(cases: list[hostile.Case], n: int | None) -> list[hostile.Case]:
    if n is None or len(cases) <= n:
        return cases
    step = len(cases) / n
    return [cases[int(k * step)] for k in range(n)]


def _problems(inputs: Path, work: Path, command: str, n: int | None,
              rounds: tuple[int, ...] = (4, 6), skip: frozenset[str] = frozenset()
              ) -> list[str]:
    """Every broken rule of the command's (sampled) cases, one line each; ``rounds``: of
    those rounds' cases only (4: the cases before round 6); ``skip``: case ids left out."""
    def round_of(c: hostile.Case) -> int:
        if hostile.is_round9(c, inputs):
            return 9
        if hostile.is_round8(c, inputs):
            return 8
        return 7 if hostile.is_round7(c, inputs) else 6 if hostile.is_round6(c, inputs) else 4

    cases = _sample([c for c in hostile.cases(inputs) if c.command == command
                     and c.id not in skip and round_of(c) in rounds], n)
    if not cases:
        pytest.skip(f"no input for {command} (../shared/data absent?)")
    case_root = work / "case"  # one path for all runs: outputs that name it compare equal

    def fresh() -> Path:
        shutil.rmtree(case_root, ignore_errors=True)
        case_root.mkdir()
        hostile.prepare(inputs, case_root, command)
        return case_root

    valid = hostile.run(fresh(), command, case_root / "out")
    assert valid.code == 0, (command, valid.err_lines)
    found = []
    for case in cases:
        _, problems, outcome = hostile.check_case(inputs, fresh(), case, valid)
        found += [f"{case.id}: {p} | {' / '.join(outcome.err_lines)[:300]}" for p in problems]
    return found


@pytest.mark.parametrize("command", list(hostile.COMMANDS))
def test_hostile_inputs(command: str, inputs: Path, tmp_path: Path) -> None:
    problems = _problems(inputs, tmp_path, command, SAMPLE[command])
    assert not problems, "\n".join(problems)


# round 6 (580 cases: dialects, footers, MCAP layouts, symlinks, units, one-class gaps): a
# sample of each command's own; PEDCLI_HOSTILE_ALL=1 runs all of them
ROUND6: dict[str, int | None] = {c: 8 for c in hostile.COMMANDS} | {
    "features": 12, "ingest-csv": 12, "convert-dut": 12, "predict": 10, "convert-tracks": 12}
if os.environ.get("PEDCLI_HOSTILE_ALL"):
    ROUND6 = dict.fromkeys(ROUND6)


@pytest.mark.slow
@pytest.mark.parametrize("command", list(hostile.COMMANDS))
def test_hostile_inputs_round6(command: str, inputs: Path, tmp_path: Path) -> None:
    problems = _problems(inputs, tmp_path, command, ROUND6[command], rounds=(6,))
    assert not problems, "\n".join(problems)


# round 7 (hostile7.py: --out places that cannot be written, and the classes listed there):
# a sample of each command's own; PEDCLI_HOSTILE_ALL=1 runs all of them
ROUND7: dict[str, int | None] = {c: 10 for c in hostile.COMMANDS}
if os.environ.get("PEDCLI_HOSTILE_ALL"):
    ROUND7 = dict.fromkeys(ROUND7)


@pytest.mark.slow
@pytest.mark.parametrize("command", list(hostile.COMMANDS))
def test_hostile_inputs_round7(command: str, inputs: Path, tmp_path: Path) -> None:
    problems = _problems(inputs, tmp_path, command, ROUND7[command], rounds=(7,))
    assert not problems, "\n".join(problems)


# round 8 (hostile8.py: files no earlier round damaged, links and manifests in --out, another
# run writing it, ids as path pieces, pipeline reruns, ROS 2 types, wide CSVs, whole columns
# NaN): a sample of each command's own; PEDCLI_HOSTILE_ALL=1 runs all of them
ROUND8: dict[str, int | None] = {c: 10 for c in hostile.COMMANDS}
if os.environ.get("PEDCLI_HOSTILE_ALL"):
    ROUND8 = dict.fromkeys(ROUND8)


@pytest.mark.slow
@pytest.mark.parametrize("command", list(hostile.COMMANDS))
def test_hostile_inputs_round8(command: str, inputs: Path, tmp_path: Path) -> None:
    problems = _problems(inputs, tmp_path, command, ROUND8[command], rounds=(8,))
    assert not problems, "\n".join(problems)


# round 9 (hostile9.py: gap models of other versions or damaged, inputs replaced while read,
# names, permissions, duplicated models, stale staging, --set of wrong types): a sample of
# each command's own, less the cases left to other modules' owners (hostile9.OPEN);
# PEDCLI_HOSTILE_ALL=1 runs all of them
ROUND9: dict[str, int | None] = {c: 8 for c in hostile.COMMANDS}
if os.environ.get("PEDCLI_HOSTILE_ALL"):
    ROUND9 = dict.fromkeys(ROUND9)


@pytest.mark.slow
@pytest.mark.parametrize("command", list(hostile.COMMANDS))
def test_hostile_inputs_round9(command: str, inputs: Path, tmp_path: Path) -> None:
    from tests.reliability import hostile9

    problems = _problems(inputs, tmp_path, command, ROUND9[command], rounds=(9,),
                         skip=hostile9.OPEN)
    assert not problems, "\n".join(problems)
