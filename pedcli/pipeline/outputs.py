"""The files each pedcli command always writes into its ``--out`` folder.

A pipeline stage that runs one of these commands need not list its outputs; a stage may
still declare ``outputs`` (e.g. files of a command not listed here, or a subset to track).
Files written only for some inputs (ingest's truth tables, compare's per-reference CSVs) or
some options are left out: a declared output that is missing reruns the stage.
"""

from __future__ import annotations

from collections.abc import Sequence

COMMAND_OUTPUTS: dict[str, tuple[str, ...]] = {
    "simulate": ("simulation.json", "params.json"),
    "ingest": ("pedestrians.parquet", "vehicles.parquet", "gaze.parquet", "sessions.parquet",
               "ingest_report.json"),
    "features": ("actions.parquet", "gaps.parquet", "crossings.parquet", "features_report.json",
                 "params.json"),
    "train": ("classifier_metrics.json", "classifier_metrics.csv", "classifier_metrics.md",
              "feature_ranking.csv", "feature_ranking.json", "reliability_diagram.png",
              "gap_model.skops", "params.json"),
    "predict": ("predictions.parquet", "params.json"),
    "evaluate": ("trajectory_metrics.json", "trajectory_metrics.csv",
                 "trajectory_metrics_by_state.json", "trajectory_metrics_by_state.csv",
                 "error_vs_horizon.png", "error_by_state.png", "params.json"),
    "compare": ("comparison.json", "comparison.csv", "walking_speed.csv", "gap_cdf.png",
                "walking_speed.png", "params.json"),
    "report": ("report.md", "report.html", "params.json"),
    # sub-commands: keyed by "command sub-command"; convert's session folders are named after
    # its inputs and listed in convert_report.json, so only that file is known
    "convert dut": ("convert_report.json",),
    "convert tracks": ("convert_report.json",),
    "convert dut-breakdown": ("dut_breakdown.json", "dut_breakdown.csv", "dut_breakdown.md"),
}

# written only without the option
_UNLESS = {("train", "--no-ranking"): ("feature_ranking.csv", "feature_ranking.json"),
           ("train", "--no-model"): ("gap_model.skops",)}


def command_outputs(argv: Sequence[str]) -> tuple[str, ...] | None:
    """The files ``pedcli ARGV`` writes into its out folder, or None when not known."""
    if not argv:
        return None
    key = " ".join(argv[:2]) if " ".join(argv[:2]) in COMMAND_OUTPUTS else argv[0]
    if key not in COMMAND_OUTPUTS:
        return None
    files = COMMAND_OUTPUTS[key]
    for (command, option), skipped in _UNLESS.items():
        if argv[0] == command and option in argv:
            files = tuple(f for f in files if f not in skipped)
    return files
