"""pedcli's command line: one thin typer module per command.

Commands parse options, call a library function and render its result. Errors from the
library (:class:`pedcli.errors.PedcliError`) end as one line on stderr and exit code 2;
``--debug`` shows the traceback.
"""

from __future__ import annotations

import importlib
import os
import sys
import traceback
import warnings
from collections.abc import Iterable
from typing import Any

import typer

from pedcli.cli.app import STATE, app
from pedcli.cli.common import deferred_warnings, take_warnings, warn
from pedcli.errors import PedcliError, PedcliWarning

# Each command module registers its command with `app` when imported. A run imports the module
# of the command it names, nothing else (start-up time counts in every stage of a pipeline);
# help, completion and anything unrecognised import them all, in this order.
COMMAND_MODULES = ("compare", "convert", "evaluate", "features", "ingest", "predict", "report",
                   "run", "simulate", "train", "version")


def register_commands(args: list[str]) -> None:
    """Import the command module ``args`` names (its first word that is not an option), or
    every command module when there is none or the shell asks for completion."""
    words = [a for a in args if not a.startswith("-")]
    wanted = (words[:1] if words and words[0] in COMMAND_MODULES
              and "_PEDCLI_COMPLETE" not in os.environ else COMMAND_MODULES)
    for name in wanted:
        importlib.import_module(f"pedcli.cli.{name}")


__all__ = ["app", "main"]


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point with pedcli's error policy."""
    args = list(sys.argv[1:] if argv is None else argv)
    STATE["debug"] = "--debug" in args
    register_commands(args)
    with warnings.catch_warnings(), deferred_warnings():
        warnings.simplefilter("always", PedcliWarning)
        warnings.showwarning = _show_warning
        _dispatch(args)


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """PedcliWarning (the library's repairs and notes): one ``warning:`` line on stderr."""
    if issubclass(category, PedcliWarning):
        warn(str(message))
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _dispatch(args: list[str]) -> None:
    try:
        # with standalone_mode=False typer *returns* the code of a typer.Exit, and turns
        # Ctrl-C (KeyboardInterrupt) into Exit(130): a returned code must become the exit code
        code = app(args=args, prog_name="pedcli", standalone_mode=False)
        if code == 130:
            print("pedcli: interrupted", file=sys.stderr)
        if isinstance(code, int) and code:
            sys.exit(code)
    except PedcliError as exc:
        if STATE["debug"]:
            traceback.print_exc()
        text = f"{shown_path(exc.path)}: {exc.message}" if exc.path else str(exc)
        print(f"pedcli: error: {_one_line(_with_warnings(text))}", file=sys.stderr)
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        print("pedcli: interrupted", file=sys.stderr)
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except SystemExit:
        raise
    except OSError as exc:  # the file system refused (permission, disk full, ...): not a bug
        if STATE["debug"]:
            traceback.print_exc()
        where = f"{shown_path(str(exc.filename))}: " if exc.filename else ""
        text = _with_warnings(f"{where}{exc.strerror or exc}")
        print(f"pedcli: error: {_one_line(text)}", file=sys.stderr)
        sys.exit(2)
    except Exception as exc:
        if hasattr(exc, "show") and hasattr(exc, "exit_code"):  # click usage/parameter errors
            _usage_error(exc)
        # an internal bug: still one line unless --debug
        if STATE["debug"]:
            traceback.print_exc()
        print(f"pedcli: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        sys.exit(70)


def _with_warnings(text: str) -> str:
    """An error line ``text`` with the warnings the command gave before it (kept by
    :func:`pedcli.cli.common.deferred_warnings`): the refusal stays one line and the
    warnings, often its cause (a file without line ends, then no samples), are not lost."""
    before = take_warnings()
    if not before:
        return text
    return f"{text} (warned before: {'; '.join(before)})"


def shown_path(path: str) -> str:
    """``path`` as an error line shows it: a line break, tab or other control character in a
    file name escaped (``new\\nline``), so the line stays one line and names the file as it
    is, not with a space where its line break was."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in path)


MAX_LINE = 2000  # characters of an error line (a message may quote a 16 MB line of a file)


def _one_line(text: str) -> str:
    """``text`` on one line: a message quoted from a library (a CSV parser's, say) may hold
    line breaks; they become single spaces. Linear in the text (a regular expression with
    ``\\s*`` on both sides of the break took minutes on 16 MB of spaces), cut to
    :data:`MAX_LINE` characters."""
    parts = (p.strip() for p in text.replace("\r", "\n").split("\n"))
    line = " ".join(p for p in parts if p)
    if len(line) > MAX_LINE:
        line = f"{line[:MAX_LINE]}... ({len(line)} characters in all)"
    return line


def closest_options(name: str, possibilities: Iterable[str]) -> list[str]:
    """The options worth suggesting for an unknown ``name`` (click offers every option
    difflib finds close: ``--model`` got ``--help, --models``, ``--quite`` ``--out,
    --quiet``, ``--boot`` ``--bootstrap, --out``): the options that start with ``name`` or
    that it starts with (past ``--``), else the closest ones (within 0.1 of the best match);
    ``--help`` only for a name like it."""
    import difflib

    opts = [p for p in dict.fromkeys(possibilities)
            if p != "--help" or name.lstrip("-").startswith("h")]
    bare = name.lstrip("-")
    prefix = [p for p in opts if bare and (p.lstrip("-").startswith(bare)
                                           or bare.startswith(p.lstrip("-")))]
    ratio = {p: difflib.SequenceMatcher(None, name, p).ratio() for p in opts}
    best = max(ratio.values(), default=0.0)
    close = [p for p in opts if ratio[p] >= best - 0.1]
    return prefix or close


def _usage_error(exc: Any) -> None:
    """A click usage error as one line (``pedcli CMD --help`` has the usage); help is shown
    as is when no arguments were given."""
    if getattr(exc, "possibilities", None) and getattr(exc, "option_name", None):
        exc.possibilities = closest_options(exc.option_name, exc.possibilities)
    message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
    ctx = getattr(exc, "ctx", None)
    if not message or type(exc).__name__ == "NoArgsIsHelpError":
        exc.show()
    else:
        command = ctx.command_path if ctx is not None else "pedcli"
        print(f"pedcli: error: {' '.join(message.split())} (see `{command} --help`)",
              file=sys.stderr)
    sys.exit(2)
