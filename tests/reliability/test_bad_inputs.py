"""Every stage command on every applicable malformed input (corpus.py): exit code 2, one
stderr line naming the file, no traceback, and the --out folder absent or unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.reliability.conftest import call
from tests.reliability.corpus import CASES, Build


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("stage", "name", "build"), CASES,
                         ids=[f"{s}:{n}" for s, n, _ in CASES])
@pytest.mark.parametrize("previous", [False, True], ids=["no-out", "previous-out"])
def test_bad_input_is_one_line_exit_2_and_no_partial_output(
        stage: str, name: str, build: Build, previous: bool, tmp_path: Path,
        valid: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "in").mkdir()
    argv, bad = build(tmp_path / "in", valid)
    out = tmp_path / "out"
    before: dict[str, bytes] = {}
    if previous:
        out.mkdir()
        (out / "previous.json").write_text('{"from": "an earlier run"}\n')
        before = _listing(out)
    # `pedcli run` has no --out: its stages' outputs are named in the pipeline file
    extra = [] if stage == "run" else ["--out", str(out)]
    result = call([*argv, *extra, "--quiet"], capsys)
    lines = [line for line in result.err.splitlines() if line.strip()]
    assert result.code == 2, (result.code, result.err)
    assert "Traceback" not in result.err + result.out
    assert len(lines) == 1, result.err
    assert lines[0].startswith("pedcli: error: ")
    assert bad.name in lines[0], (bad, lines[0])
    if previous:
        assert _listing(out) == before
    else:
        assert not out.exists()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name not in {"in", "out"}]
    assert leftovers == []
