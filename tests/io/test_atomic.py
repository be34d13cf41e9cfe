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


def _snapshot(root):
    return {p.relative_to(root).as_posix(): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(root.rglob("*"))}


def _two_runs(out, fail=None):
    """A stage writing a.txt, sub/b.txt, c.txt; ``fail`` runs before the move."""
    with atomic_outputs(out, "features") as stage:
        (stage / "sub").mkdir()
        for rel in ("a.txt", "sub/b.txt", "c.txt"):
            (stage / rel).write_text(f"second {rel}")
        if fail:
            fail()


def test_a_folder_where_an_output_goes_is_refused_before_anything_moves(tmp_path):
    """A folder in --out named like one of the run's files (or a file named like its
    sub-folder): the move would fail half-way, with some files new and some old. Refused
    before any move, naming the entry; --out as it was."""
    from pedcli.errors import ParameterError

    for blocker in ("c.txt", "sub"):
        out = tmp_path / blocker.replace(".", "-")
        with atomic_outputs(out, "features") as stage:
            (stage / "a.txt").write_text("first")
        if blocker == "sub":
            (out / "sub").write_text("a file where a folder goes")
        else:
            (out / blocker).mkdir()
            (out / blocker / "x").write_text("user's")
        before = _snapshot(out)
        with pytest.raises(ParameterError, match=f"'{blocker}'"):
            _two_runs(out)
        assert _snapshot(out) == before
        assert not [p for p in tmp_path.iterdir() if ".partial" in p.name]


def test_a_move_that_fails_half_way_puts_the_previous_files_back(tmp_path, monkeypatch):
    """A rename refused by the file system after some files were moved (EIO, a quota):
    every file already moved is put back, the manifest too; the error propagates."""
    import pedcli.io.atomic as atomic

    out = tmp_path / "out"
    with atomic_outputs(out, "features") as stage:
        (stage / "a.txt").write_text("first a")
        (stage / "c.txt").write_text("first c")
    before = _snapshot(out)
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(str(dst))
        if str(dst).endswith("sub/b.txt"):
            raise OSError(5, "Input/output error")
        return real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", flaky)
    with pytest.raises(OSError, match="Input/output"):
        _two_runs(out)
    monkeypatch.setattr(atomic.os, "replace", real)
    assert any(c.endswith("a.txt") and "partial" not in c for c in calls)  # a.txt was moved
    assert _snapshot(out) == before
    assert not [p for p in tmp_path.iterdir() if ".partial" in p.name]
    _two_runs(out)  # and a run that can move completes
    assert (out / "sub" / "b.txt").read_text() == "second sub/b.txt"
