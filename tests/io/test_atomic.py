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


def test_staging_left_by_a_killed_process_is_removed_by_the_next_stage(tmp_path):
    import subprocess
    import sys

    from pedcli.io.atomic import atomic_outputs

    out = tmp_path / "out.v1"
    # a process that dies (SIGKILL) inside atomic_outputs leaves its staging folder
    code = ("import os, signal, sys; from pedcli.io.atomic import atomic_outputs\n"
            "with atomic_outputs(sys.argv[1]) as st:\n"
            "    (st / 'half.parquet').write_bytes(b'x')\n"
            "    os.kill(os.getpid(), signal.SIGKILL)\n")
    subprocess.run([sys.executable, "-c", code, str(out)], check=False)
    left = list(tmp_path.glob(".out.v1.*.partial"))
    assert len(left) == 1 and (left[0] / "half.parquet").exists()
    # a live process's staging folder and other names are kept
    alive = tmp_path / f".out.v1.{os.getpid()}.abc.partial"
    alive.mkdir()
    other = tmp_path / ".out.v2.1.abc.partial"
    other.mkdir()
    with atomic_outputs(out) as st:
        (st / "a.txt").write_text("a")
    assert not left[0].exists() and alive.exists() and other.exists()
    assert (out / "a.txt").read_text() == "a"
