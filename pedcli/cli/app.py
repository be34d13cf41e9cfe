"""The typer application every command module registers with."""

from __future__ import annotations

from typing import Any

import typer
import typer._adapters as typer_adapters
from typer.core import TyperOption

from pedcli import __version__


def _flag_without_type(display: Any) -> Any:
    """typer (0.2x) prints ``<bool>`` beside every flag in ``--help``; a flag takes no
    value, so its type column stays empty (click's own help never showed one)."""
    def display_type_rich(self: TyperOption, ctx: Any) -> str | None:
        if self.is_flag and not self.count and self.metavar is None:
            return None
        return display(self, ctx)  # type: ignore[no-any-return]
    return display_type_rich


if not getattr(TyperOption.display_type_rich, "_pedcli", False):
    TyperOption.display_type_rich = _flag_without_type(  # type: ignore[method-assign]
        TyperOption.display_type_rich)
    TyperOption.display_type_rich._pedcli = True  # type: ignore[attr-defined]

def _no_empty_path(coerce: Any) -> Any:
    """An empty path argument (``--out ""``: a shell variable that was never set) is the
    current folder to pathlib: pedcli wrote its outputs there, searched it for results, or
    took it as an input folder. Every path option and argument refuses it instead (typer
    turns each path through ``typer._adapters.coerce_cli_path``)."""
    def coerce_cli_path(value: Any, parameter_info: Any, **kw: Any) -> Any:
        if isinstance(value, str | bytes) and not value:
            raise typer.BadParameter("an empty path (an unset shell variable?); name a file "
                                     "or folder", ctx=kw.get("ctx"), param=kw.get("param"))
        return coerce(value, parameter_info, **kw)
    coerce_cli_path._pedcli = True  # type: ignore[attr-defined]
    return coerce_cli_path


_coerce = getattr(typer_adapters, "coerce_cli_path", None)
if _coerce is not None and not getattr(_coerce, "_pedcli", False):
    typer_adapters.coerce_cli_path = _no_empty_path(_coerce)

app = typer.Typer(
    name="pedcli",
    help="Pedestrian crosswalk behaviour pipeline: ingest logs, label actions, extract gaps, "
    "train the gap-acceptance model, predict trajectories and compare with HDV references.",
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion (bash, zsh, fish, ...)
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)

STATE: dict[str, bool] = {"debug": False}


def _version(value: bool) -> None:
    if value:
        typer.echo(f"pedcli {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show full tracebacks on errors."),
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """pedcli: reproduce and extend Jayaraman et al. (2020) on pedestrian-AV crosswalk logs."""
    STATE["debug"] = debug
