"""The report: every table and figure of the stages' results, with the paper's values beside."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pedcli.report.build import ReportSummary, build_report

__all__ = ["ReportSummary", "build_report"]


def __getattr__(name: str) -> Any:
    """``build_report`` / ``ReportSummary`` loaded on first use: ``pedcli.report.paper_values``
    (pure data, read by ``train``) then does not load the whole report (matplotlib, the
    comparison stage)."""
    if name in __all__:
        from pedcli.report import build

        return getattr(build, name)
    raise AttributeError(f"module 'pedcli.report' has no attribute {name!r}")
