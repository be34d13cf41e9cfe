"""Declarations of the options the commands share (``options.seed(help)`` in a signature).

One option name means one thing in every command (:mod:`pedcli.options` holds the ranges of
the numeric ones); each command words the help of its own ``--out`` and ``--quiet``.
"""

from __future__ import annotations

from typing import Any

import typer

from pedcli.cli.common import bounded
from pedcli.cli.jsonout import JSON_HELP

DASK_HELP = ("Address of a running Dask scheduler (tcp://host:port) to run the tasks on "
             "instead.")


def ranged(default: Any, name: str, help: str, **kwargs: Any) -> Any:
    """A numeric option ``name`` checked against :data:`pedcli.options.BOUNDS` while the
    command line is parsed."""
    return typer.Option(default, name, callback=bounded(name), help=help, **kwargs)


def out(help: str = "Output folder.") -> Any:
    """The required ``--out`` folder."""
    return typer.Option(..., "--out", help=help)


def seed(help: str = "Seed of every random step.") -> Any:
    """``--seed`` (default 0; a NumPy / scikit-learn seed)."""
    return ranged(0, "--seed", help)


def workers(help: str = "Worker processes.") -> Any:
    """``--workers`` (default 1: in this process)."""
    return ranged(1, "--workers", help)


def dask(help: str = DASK_HELP) -> Any:
    """``--dask ADDRESS`` (default: no Dask)."""
    return typer.Option(None, "--dask", metavar="ADDRESS", help=help)


def as_json() -> Any:
    """``--json``: the summary as JSON on stdout instead of the tables."""
    return typer.Option(False, "--json", help=JSON_HELP)


def quiet(help: str = "No progress bar or tables.") -> Any:
    """``--quiet``."""
    return typer.Option(False, "--quiet", help=help)
