"""pedcli: pedestrian crosswalk behaviour pipeline (after Jayaraman et al. 2020).

The Python API (``docs/api.md``): :func:`load_tracks`, :func:`load_features`,
:func:`load_predictions`, :func:`load_gap_model` and :func:`load_metadata`, from
:mod:`pedcli.api`; imported on first use, so that ``import pedcli`` (and the CLI) stays cheap.
"""

from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("pedcli")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.1.0"

_API = ("load_tracks", "load_features", "load_predictions", "load_gap_model", "load_metadata")

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    if name in _API:
        from pedcli import api

        return getattr(api, name)
    raise AttributeError(f"module 'pedcli' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])
