"""The ingest stage: MCAP / CSV session logs -> track tables in the crosswalk frame."""

from __future__ import annotations

from pedcli.ingest.core import REPORT_NAME, IngestResult, Source, discover, ingest

__all__ = ["REPORT_NAME", "IngestResult", "Source", "discover", "ingest"]
