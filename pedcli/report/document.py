"""The report's content: sections of tables, figures and text, built from result files.

Nothing here computes a result: every number comes from a stage's result file or, marked as
such, from the paper (:mod:`pedcli.report.paper_values`). A missing piece is said to be
"not produced".
"""

from __future__ import annotations

from pedcli.report import paper_values as paper
from pedcli.report.blocks import Document
from pedcli.report.collect import InputFile, ResultDir
from pedcli.report.comparison import comparison_section
from pedcli.report.data import data_section, provenance_section
from pedcli.report.gap_models import classifier_section
from pedcli.report.trajectories import realworld_section, trajectory_section


def build_document(dirs: list[ResultDir], inputs: list[InputFile], version: str) -> Document:
    """The whole report; every section present, with "not produced" where a piece is missing."""
    intro = [
        f"Written by pedcli {version} from {len(inputs)} result files in {len(dirs)} folders. "
        "Every number below is read from those files; values marked *paper* are the "
        f"published ones ({paper.CITATION}), shown beside ours where the paper gives them.",
        "Each table and figure names its folder and its data: *real* (recorded: said by the "
        "folder's own files or given with --real) or *simulated* (a check of the pipeline, "
        "not evidence: simulator truth in the files or given with --simulated); a folder "
        "with neither label was not said to be either.",
    ]
    realworld = realworld_section(dirs)  # only for reports on real recordings
    return Document(title="pedcli report", intro=intro, sections=[
        classifier_section(dirs), trajectory_section(dirs),
        *([realworld] if realworld is not None else []), comparison_section(dirs),
        data_section(dirs), provenance_section(dirs, inputs)])

