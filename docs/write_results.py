"""Write ``docs/results.md`` from the result files of the shipped pipelines.

    python docs/write_results.py --collect     # copy the runs' JSON into docs/results/, render
    python docs/write_results.py               # render docs/results.md from docs/results/

The runs are the folders ``pedcli run`` writes (``results/...``, see :data:`RUNS`). With
``--collect`` each run's result JSON is copied into ``docs/results/`` (committed, so the page
can be regenerated and checked without rerunning anything); every figure in the page is then
read from those files, none is typed in by hand. A run that was not made is said to be
missing.
"""

from __future__ import annotations

import argparse
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
STORE = REPO / "docs" / "results"


@dataclass(frozen=True)
class Run:
    """One result file of one pipeline run, and what it is."""

    name: str        # file name in docs/results/
    source: str      # path under the repository, as ``pedcli run`` writes it
    kind: str        # classifier | trajectory | comparison
    title: str
    data: str        # what the data is (real or simulated, which part)
    command: str     # how to make it


REAL_VR = "real: the paper's VR gap table, participants p01-p10 (939 gaps, 180 accepted)"
RUNS: tuple[Run, ...] = (
    Run("vr_random.json", "results/gaps-table/model/classifier_metrics.json", "classifier",
        "Table III on the real VR gaps, random 80/20", REAL_VR,
        "pedcli run pipelines/gaps-table.yaml"),
    Run("vr_participant.json", "results/gaps-table/model-participant/classifier_metrics.json",
        "classifier", "Table III on the real VR gaps, split by participant", REAL_VR,
        "pedcli run pipelines/gaps-table.yaml"),
    Run("vr_crossing.json", "results/gaps-table/model-crossing/classifier_metrics.json",
        "classifier", "Table III on the real VR gaps, split by crossing", REAL_VR,
        "pedcli run pipelines/gaps-table.yaml"),
    Run("dut_trajectory.json", "results/dut/evaluation/trajectory_metrics.json", "trajectory",
        "Trajectory prediction on the DUT clips (real world)",
        "real: DUT drone clips 01-10, an unsignalized campus crosswalk",
        "pedcli run pipelines/dut.yaml"),
    Run("hdv_sim_vs_dut.json", "results/hdv/comparison.json", "comparison",
        "Accepted gaps of the simulated AV study against the DUT clips' human-driven cars",
        "simulated AV study (seed 2020) against real DUT clips 01-10: a demonstration of the "
        "like-for-like comparison, not evidence about AVs",
        "pedcli compare results/paper/features --hdv results/dut/features --out results/hdv"),
    Run("sim_random.json", "results/paper/model/classifier_metrics.json", "classifier",
        "Table III on the simulated study (a pipeline check, not evidence)",
        "simulated: pedcli simulate, seed 2020", "pedcli run pipelines/paper.yaml"),
    Run("sim_trajectory.json", "results/paper/evaluation/trajectory_metrics.json", "trajectory",
        "Trajectory prediction on the simulated study (a pipeline check, not evidence)",
        "simulated: pedcli simulate, seed 2020", "pedcli run pipelines/paper.yaml"),
)


def num(v: Any, digits: int = 3) -> str:
    """A figure as text; integers as integers, None / NaN as a dash."""
    if v is None or (isinstance(v, float) and v != v):
        return "–"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int) or (isinstance(v, float) and v.is_integer() and abs(v) > 100):
        return f"{int(v):,}"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _spread(m: dict[str, Any], key: str) -> str:
    """``mean ± sd`` when the metric carries an sd (``<key>_sd`` or ``sd.<key>``)."""
    sd = m.get(f"{key}_sd", (m.get("sd") or {}).get(key) if isinstance(m.get("sd"), dict) else None)
    return num(m.get(key)) + (f" ± {num(sd, 2)}" if isinstance(sd, int | float) else "")


def classifier(d: dict[str, Any]) -> list[str]:
    """Table III rows: one per model, with the protocol in words."""
    proto = d.get("protocol", {})
    rule = proto.get("rule", proto.get("threshold", "?"))
    lines = [f"Protocol: {proto.get('description', '?')}; rule: {rule}; "
             f"{num(proto.get('n_rows'))} gaps, {num(proto.get('n_accepted'))} accepted, "
             f"{num(proto.get('n_participants'))} participants.", "",
             "| model | accuracy | precision | recall | F1 |", "|---|---|---|---|---|"]
    for name, m in d.get("models", {}).items():
        lines.append(f"| {name} | {_spread(m, 'accuracy')} | {_spread(m, 'precision')} | "
                     f"{_spread(m, 'recall')} | {_spread(m, 'f1')} |")
    paper = d.get("paper_table_iii")
    if isinstance(paper, dict) and paper:
        lines += ["", "The paper's Table III (its own 30 participants, random 80/20): " + "; ".join(
            f"{k} F1 {num((v or {}).get('f1'), 2)}" for k, v in paper.items()
            if isinstance(v, dict)) + "."]
    return lines


def trajectory(d: dict[str, Any]) -> list[str]:
    """ADE / FDE / RMSE by horizon, one row per model and metric."""
    proto = d.get("protocol", {})
    rows = d.get("rows", [])
    horizons = sorted({r["horizon_s"] for r in rows})
    lines = [f"Protocol: dt {num(proto.get('dt_s'), 1)} s, "
             f"history >= {num(proto.get('history_s'), 1)} s, "
             f"{num(proto.get('n_origins'))} origins with ground truth over the full horizon; "
             "errors of the most likely future, in metres.", "",
             "| metric | model | " + " | ".join(f"{h:g} s" for h in horizons) + " |",
             "|---|---|" + "---|" * len(horizons)]
    for metric in ("ade_m", "fde_m", "rmse_m"):
        for model in sorted({r["model"] for r in rows}):
            by_h = {r["horizon_s"]: r.get(metric) for r in rows if r["model"] == model}
            lines.append(f"| {metric.removesuffix('_m').upper()} | {model} | "
                         + " | ".join(num(by_h.get(h)) for h in horizons) + " |")
    return lines


def comparison(d: dict[str, Any]) -> list[str]:
    """The like-for-like study comparison and the acceptance curves, where present."""
    lines: list[str] = []
    hdv = d.get("hdv_study")
    if isinstance(hdv, dict):
        lines += ["| figure | value |", "|---|---|"]
        for k in ("kl_divergence", "kl_divergence_reverse", "ks_statistic", "wasserstein_s",
                  "n_gaps"):
            v = hdv.get(k)
            if isinstance(v, dict):
                v = ", ".join(f"{a} {num(b)}" for a, b in v.items())
            elif isinstance(v, list):
                v = ", ".join(num(x) for x in v)
            lines.append(f"| {k} | {num(v) if not isinstance(v, str) else v} |")
    curves = d.get("acceptance_curve")
    if isinstance(curves, dict):
        lines += ["", "| acceptance curve | p50 gap (s) |", "|---|---|"]
        lines += [f"| {k} | {num((v or {}).get('p50_gap_s'), 2)} |" for k, v in curves.items()
                  if isinstance(v, dict)]
    return lines or ["(no like-for-like comparison in this file)"]


RENDER = {"classifier": classifier, "trajectory": trajectory, "comparison": comparison}


def render() -> str:
    """docs/results.md from the files in docs/results/."""
    lines = ["# Results", "",
             "Generated by `python docs/write_results.py` from the result files in "
             "`docs/results/` (copied from the runs with `--collect`). Real data first; the "
             "simulated study checks the pipeline and is no evidence about the paper.", ""]
    for run in RUNS:
        lines += [f"## {run.title}", "", f"Data: {run.data}. Made by `{run.command}` "
                  f"(`{run.source}`).", ""]
        p = STORE / run.name
        if not p.exists():
            lines += ["Not produced: this run was not made when the page was written.", ""]
            continue
        lines += [*RENDER[run.kind](json.loads(p.read_text(encoding="utf-8"))), ""]
    return "\n".join(lines).rstrip() + "\n"


def collect() -> list[str]:
    """Copy each run's result file into docs/results/; returns the runs not found."""
    STORE.mkdir(exist_ok=True)
    missing = []
    for run in RUNS:
        src = REPO / run.source
        if src.exists():
            shutil.copyfile(src, STORE / run.name)
        else:
            missing.append(run.source)
    return missing


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collect", action="store_true", help="copy the runs' JSON first")
    a = ap.parse_args()
    if a.collect:
        for m in collect():
            print(f"not found: {m}")
    (REPO / "docs" / "results.md").write_text(render(), encoding="utf-8")
    print("wrote docs/results.md")


if __name__ == "__main__":
    main()
