import os
import stat

import pytest

from pedcli.io.atomic import atomic_outputs, atomic_path, write_text_atomic


def test_atomic_file_gets_umask_mode_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644


def test_failed_atomic_write_keeps_previous_file(tmp_path):
    target = tmp_path / "t.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("new, half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["t.txt"]


def test_atomic_outputs_moves_in_only_on_success(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("previous")
    with pytest.raises(KeyboardInterrupt), atomic_outputs(out) as stage:
        (stage / "keep.txt").write_text("partial")
        raise KeyboardInterrupt
    assert (out / "keep.txt").read_text() == "previous"
    with atomic_outputs(out) as stage:
        (stage / "keep.txt").write_text("new")
    assert (out / "keep.txt").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
