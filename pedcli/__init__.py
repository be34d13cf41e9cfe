"""pedcli: pedestrian crosswalk behaviour pipeline (after Jayaraman et al. 2020)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pedcli")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.1.0"

__all__ = ["__version__"]
