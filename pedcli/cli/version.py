"""`pedcli version`: print the version and the versions of the libraries results depend on."""

from __future__ import annotations

from pedcli.cli.app import app
from pedcli.cli.common import render_table
from pedcli.provenance import library_versions


@app.command("version")
def version_cmd() -> None:
    """Print pedcli's version and the versions of its scientific libraries."""
    render_table("pedcli and its libraries", ["package", "version"],
                 sorted(library_versions().items()))
