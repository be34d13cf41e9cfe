import subprocess
import sys

from tests.conftest import REPO
from tests.helpers import run_process


def test_python_m_pedcli_version():
    out = run_process("--version")
    assert out.returncode == 0 and out.stdout.startswith(b"pedcli ")


def test_unknown_command_exits_2():
    out = run_process("no-such-command")
    assert out.returncode == 2
    assert b"Traceback" not in out.stderr


def _loaded_after_registering(args: list[str], modules: str) -> set[str]:
    """Which of ``modules`` (space-separated) a fresh interpreter has imported after
    ``register_commands(args)``."""
    code = ("import sys; from pedcli.cli import register_commands; "
            f"register_commands({args!r}); "
            f"print(' '.join(m for m in {modules.split()!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


def test_cli_start_up_does_not_import_the_heavy_libraries():
    # Pipelines start one pedcli process per stage: the CLI must stay cheap to import.
    heavy = _loaded_after_registering([], "sklearn scipy matplotlib filterpy dask skops pandas")
    assert heavy == set()


def test_a_command_imports_only_its_own_module():
    from pedcli.cli import COMMAND_MODULES

    modules = " ".join(f"pedcli.cli.{m}" for m in COMMAND_MODULES)
    loaded = _loaded_after_registering(["--debug", "ingest", "logs", "--out", "o"], modules)
    assert loaded == {"pedcli.cli.ingest"}
    # help and unknown words see every command
    done = run_process("--help")
    assert done.returncode == 0 and all(c.encode() in done.stdout for c in COMMAND_MODULES)
    done = run_process("ingets")
    assert done.returncode == 2 and b"ingest" in done.stderr  # typer's "did you mean"


def test_brackets_in_paths_are_printed_as_they_are(tmp_path, capsys):
    """Console text is not rich markup: "[/x]" in a folder name is shown, never refused as a
    bad style tag (that was an internal error after the outputs were written)."""
    from tests.helpers import run_cli

    out = tmp_path / "run[/x]" / "[bold]sim"
    done = run_cli(capsys, "simulate", "-n", "1", "--conditions", "normal", "--crossings", "1",
                   "--out", out)
    assert done.code == 0, done.err
    assert f"wrote 1 sessions to {out}" in " ".join(done.out.split())


def test_a_quoted_message_with_line_breaks_stays_one_line(tmp_path, capsys):
    """pandas' tokenizer error ends in a line break; the error is still one stderr line."""
    from tests.helpers import run_cli

    bad = tmp_path / "gaps.csv"
    bad.write_bytes(bytes(range(256)) * 10)
    done = run_cli(capsys, "train", bad, "--out", tmp_path / "model")
    assert done.code == 2
    assert len(done.err.splitlines()) == 1 and done.err.startswith("pedcli: error: ")
    assert not (tmp_path / "model").exists()


def test_warnings_show_brackets_and_stay_one_line(capsys):
    from pedcli.cli.common import warn

    warn("rows [2, 5] of x[/y].csv\nrepaired")
    assert capsys.readouterr().err.strip() == "warning: rows [2, 5] of x[/y].csv repaired"


def test_help_shows_no_type_beside_flags(capsys):
    """A flag takes no value: typer printed `<bool>` beside each one (`--force <bool>`);
    options that take a value keep theirs."""
    from pedcli.cli import COMMAND_MODULES, main

    def help_text(*words: str) -> str:
        try:
            main([*words, "--help"])
        except SystemExit as exc:
            assert exc.code in (0, None)
        return capsys.readouterr().out

    for command in [*COMMAND_MODULES, "convert dut"]:
        text = help_text(*command.split())
        assert "--help" in text and "<bool>" not in text, command
    text = help_text("ingest")
    assert "--strict" in text and "<int>" in text  # --workers still names its type


def test_an_unknown_option_gets_the_options_it_is_like(capsys):
    """click offered every option difflib found close (`--model`: `--help, --models`;
    `--quite`: `--out, --quiet`; `--boot`: `--bootstrap, --out`); now the options the name
    starts or that start with it, else the closest ones, `--help` only for a name like it."""
    import pytest

    from pedcli.cli import closest_options, main

    def said(*argv: str) -> str:
        with pytest.raises(SystemExit) as info:
            main(list(argv))
        assert info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        return err[0]

    assert "(Possible options: --models)" in said("train", "x", "--model", "svm")
    assert "--quiet" in said("ingest", "x", "--quite") and "--out" not in said(
        "ingest", "x", "--quite")
    assert "(Possible options: --bootstrap)" in said("compare", "x", "--boot", "3")
    assert "Possible options" not in said("ingest", "x", "--zzz")
    assert closest_options("--hlp", ["--help", "--out"]) == ["--help"]
    assert closest_options("--o", ["--out", "--json", "--help"]) == ["--out"]
