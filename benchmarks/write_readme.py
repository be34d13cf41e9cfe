"""Write ``benchmarks/README.md`` from the results JSON in ``benchmarks/results/``.

    python benchmarks/write_readme.py [--results DIR] [--out FILE]

Every figure in the page comes from a results file written by one of the benchmark scripts;
nothing is typed in by hand. Each file gets a section: the script that wrote it, the protocol
and machine it recorded, then its scalar figures as a table (nested keys joined by ``.``).
Lists of runs are summarised by their length; the raw file is linked.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

#: results file stem -> (title, the command that writes it)
KNOWN: dict[str, tuple[str, str]] = {
    "bench_ingest": ("Ingest: MCAP and CSV reading rate, memory",
                     "python benchmarks/bench_ingest.py"),
    "bench_predict": ("Predict: hybrid against constant velocity",
                      "python benchmarks/bench_predict.py --tracks TRACKS"),
    "bench_train": ("Train: Table III protocols", "python benchmarks/bench_train.py"),
    "bench_pipeline": ("Main job: pipelines/paper.yaml end to end",
                       "python benchmarks/bench_pipeline.py"),
    "bench_workers": ("--workers 2 against 1, per stage",
                      "python benchmarks/bench_workers.py --participants 30 --repeat 2"),
    "bench_workers_quieter": ("--workers 2 against 1, per stage (second run)",
                              "python benchmarks/bench_workers.py --participants 30 "
                              "--repeat 2 --json benchmarks/results/bench_workers_quieter.json"),
    "scaling": ("Cost against study size", "python benchmarks/bench_scaling.py"),
    "benchmarks": ("The whole suite", "python benchmarks/run_all.py"),
    "benchmarks_quick": ("The whole suite, quick", "python benchmarks/run_all.py --quick"),
}
#: The goals the project set itself: (results stem, dotted key, what it is, goal as text).
HEADLINES: tuple[tuple[str, str, str, str], ...] = (
    ("bench_ingest", "ingest_to_floor_time_ratio",
     "`pedcli ingest` (fresh process) time / reading + decompressing the same chunks "
     "(strict floor: raw chunk records)", "<= 2.0"),
    ("bench_ingest", "ingest_to_record_reader_floor_time_ratio",
     "`pedcli ingest` (fresh process) time / the same chunks read record by record with "
     "mcap's StreamReader + decompressed (the floor the issue measured)", "<= 2.0"),
    ("bench_ingest", "ingest_to_bare_time_ratio",
     "ingest time / bare iter_messages + json.loads loop", "<= 1.0"),
    ("bench_predict", "hybrid_to_cv_cost_ratio", "hybrid cost / constant-velocity cost", "<= 3"),
    ("bench_predict", "hybrid_origins_per_s", "hybrid origins per second, one core", ">= 5,000"),
    ("bench_train", "workers2_speedup", "train --workers 2 against --workers 1", ">= 1.7"),
    ("bench_pipeline", "total_s", "main job (pipelines/paper.yaml), cold, seconds", "< 100"),
)
#: keys shown first, as prose, when a results file has them
CONTEXT_KEYS = ("protocol", "date_utc", "date", "machine", "load1", "load_average_start",
                "load_average_observed", "note")


def flatten(d: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Scalar leaves of nested dicts as (dotted key, value); lists become their length."""
    out: list[tuple[str, Any]] = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.extend(flatten(v, f"{prefix}{k}."))
    elif isinstance(d, list):
        if all(not isinstance(x, dict | list) for x in d) and len(d) <= 6:
            out.append((prefix[:-1], ", ".join(fmt(x) for x in d)))
        else:
            out.append((prefix[:-1] + " (items)", len(d)))
    else:
        out.append((prefix[:-1], d))
    return out


def fmt(v: Any) -> str:
    """A figure as text: floats to 4 significant digits, integers as integers."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e15:
            return f"{int(v):,}"
        if abs(v) >= 1000:
            return f"{v:,.0f}"
        return f"{v:.1f}" if abs(v) >= 100 else f"{v:.4g}"
    if isinstance(v, int):
        return f"{v:,}"
    return str(v).replace("|", "\\|").replace("\n", " ")


def section(stem: str, data: dict[str, Any]) -> list[str]:
    """The Markdown lines of one results file."""
    title, command = KNOWN.get(stem, (stem, f"(see the script that writes {stem}.json)"))
    lines = [f"## {title}", "", f"`{command}` → [`results/{stem}.json`](results/{stem}.json)", ""]
    for key in CONTEXT_KEYS:
        if key in data:
            value = data[key]
            text = ", ".join(f"{k} {fmt(v)}" for k, v in flatten(value)) \
                if isinstance(value, dict | list) else fmt(value)
            lines.append(f"- **{key.replace('_', ' ')}**: {text}")
    lines += ["", "| figure | value |", "|---|---|"]
    rest = {k: v for k, v in data.items() if k not in CONTEXT_KEYS}
    lines += [f"| {k} | {fmt(v)} |" for k, v in flatten(rest)]
    return [*lines, ""]


def render(results: Path) -> str:
    """The whole page for the results files in ``results``."""
    files = sorted(results.glob("*.json"),
                   key=lambda p: (list(KNOWN).index(p.stem) if p.stem in KNOWN else 99, p.stem))
    lines = ["# Benchmarks", "",
             "Generated by `python benchmarks/write_readme.py` from the JSON files in "
             "`benchmarks/results/`; rerun a script, then this, to update the page. Timings "
             "were taken on the project's 2-core machine; the load average recorded with each "
             "run says how busy it was (above 2, other jobs shared the cores).", ""]
    lines += ["| goal | measured | target | file |", "|---|---|---|---|"]
    for stem, key, what, goal in HEADLINES:
        p = results / f"{stem}.json"
        found = dict(flatten(json.loads(p.read_text(encoding="utf-8")))) if p.exists() else {}
        value = fmt(found[key]) if key in found else "not measured"
        lines.append(f"| {what} | {value} | {goal} | `{stem}.json` |")
    lines.append("")
    figures = sorted(results.glob("*.png"))
    if figures:
        lines += ["Figures: " + ", ".join(f"[{p.name}](results/{p.name})" for p in figures), ""]
    for p in files:
        lines += section(p.stem, json.loads(p.read_text(encoding="utf-8")))
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=HERE / "results")
    ap.add_argument("--out", type=Path, default=HERE / "README.md")
    a = ap.parse_args()
    a.out.write_text(render(a.results), encoding="utf-8")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
