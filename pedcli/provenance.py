"""Provenance of outputs: versions, file hashes and parameters recorded next to results."""

from __future__ import annotations

import hashlib
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from pedcli import __version__

_LIBS = ("numpy", "pandas", "pyarrow", "scikit-learn", "scipy", "filterpy", "mcap", "skops",
         "matplotlib", "doit")


def library_versions() -> dict[str, str]:
    """pedcli's version and those of the libraries its results depend on."""
    out = {"pedcli": __version__}
    for lib in _LIBS:
        try:
            out[lib] = version(lib)
        except PackageNotFoundError:
            out[lib] = "not installed"
    return out


def file_sha256(path: str | Path, chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's content, read in chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(chunk_bytes):
            h.update(chunk)
    return h.hexdigest()
