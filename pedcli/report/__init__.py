"""The report: every table and figure of the stages' results, with the paper's values beside."""

from pedcli.report.build import ReportSummary, build_report

__all__ = ["ReportSummary", "build_report"]
