"""The pedcli exception hierarchy.

The library raises these; only the CLI prints them (one line, exit code 2).
Every message names the file (and the record, line or column) and what was
expected and found.
"""

from __future__ import annotations

from pathlib import Path


class PedcliError(Exception):
    """Base class of every error pedcli reports to a user."""

    exit_code = 2

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = str(path) if path is not None else None
        self.message = message
        super().__init__(f"{self.path}: {message}" if self.path else message)


class InputError(PedcliError):
    """An input file or folder is missing, unreadable or malformed."""


class SchemaError(InputError):
    """A table or message does not match its schema (missing column, wrong type)."""


class SceneError(InputError):
    """A scene description is missing or its geometry is impossible."""


class McapError(InputError):
    """An MCAP file is not MCAP, or is corrupt beyond what can be recovered."""


class StrictModeError(InputError):
    """A repairable problem became an error because `--strict` was given."""


class ModelError(PedcliError):
    """A model file is missing, unsafe, or does not fit the data."""


class PipelineError(PedcliError):
    """A pipeline file is malformed, has a cycle, or a stage failed."""


class ParameterError(PedcliError):
    """A command-line or stage parameter is out of range or inconsistent."""


class PedcliWarning(UserWarning):
    """A problem pedcli repaired or worked around; the CLI prints it as one warning line."""
