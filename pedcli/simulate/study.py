"""Simulated studies: participants x conditions, one session each, written as logs.

A session is simulated by :mod:`pedcli.simulate.session`; this module runs a study's
sessions (in parallel, each seeded from the study seed, participant and condition) and
writes them with ``params.json`` and ``simulation.json``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pedcli import __version__
from pedcli.errors import ParameterError
from pedcli.io.atomic import atomic_outputs
from pedcli.io.jsonio import write_json
from pedcli.io.log_writer import write_csv_session, write_mcap_session
from pedcli.io.outdir import check_out
from pedcli.parallel import map_tasks
from pedcli.simulate.decision import load_params
from pedcli.simulate.scenario import CONDITIONS
from pedcli.simulate.session import SessionResult, SessionSpec, simulate_session
from pedcli.simulate.vehicles import BEHAVIOURS

__all__ = ["SessionResult", "SessionSpec", "simulate_session", "simulate_study", "study_specs",
           "study_totals"]

SUMMARY_FILE = "simulation.json"
PARAMS_FILE = "params.json"


# --- studies -------------------------------------------------------------------------------

@dataclass(frozen=True)
class StudyTask:
    spec: SessionSpec
    out_dir: str
    fmt: str


def _run_task(task: StudyTask) -> dict[str, Any]:
    res = simulate_session(task.spec)
    out = Path(task.out_dir)
    sid = res.log.scene.session_id
    if task.fmt == "mcap":
        write_mcap_session(res.log, out / f"{sid}.mcap")
    else:
        write_csv_session(res.log, out / sid)
    s = dict(res.summary)
    s.pop("spawn_times_s", None)
    return s


def study_specs(n_participants: int, seed: int,
                conditions: Sequence[str] = CONDITIONS, **options: Any) -> list[SessionSpec]:
    """The sessions of a study: participants 1..N x conditions, in that order."""
    if n_participants < 1:
        raise ParameterError(f"--participants must be at least 1, found {n_participants}")
    bad = [c for c in conditions if c not in BEHAVIOURS]
    if bad:
        raise ParameterError(f"unknown condition(s) {', '.join(bad)}; expected "
                             f"{', '.join(CONDITIONS)}")
    return [SessionSpec(participant=p, condition=c, seed=seed, n_participants=n_participants,
                        **options)
            for p in range(1, n_participants + 1) for c in conditions]


def simulate_study(n_participants: int, seed: int, out_dir: str | Path, fmt: str = "mcap",
                   conditions: Sequence[str] = CONDITIONS, workers: int = 1,
                   on_done: Callable[[int], None] | None = None,
                   **options: Any) -> dict[str, Any]:
    """Simulate a study and write one MCAP file or CSV folder per session into ``out_dir``.

    Sessions are seeded from (seed, participant, condition), so the files do not depend on
    ``workers`` or on which other sessions are simulated. The folder is staged and moved in
    when every session is written. Beside the sessions, ``params.json`` records the
    command's parameters and the simulator parameters (as every stage does), and
    ``simulation.json`` the same plus totals and one summary per session. Returns the latter.
    """
    if fmt not in ("mcap", "csv"):
        raise ParameterError(f"--format must be mcap or csv, found {fmt!r}")
    params_path = options.get("params_path")
    check_out(out_dir, "simulate", inputs=[params_path] if params_path else [])
    specs = study_specs(n_participants, seed, conditions, **options)
    params = load_params(options.get("params_path"))
    with atomic_outputs(out_dir, "simulate") as stage:
        tasks = [StudyTask(s, str(stage), fmt) for s in specs]
        sessions = map_tasks(_run_task, tasks, workers=workers, on_done=on_done)
        record = {
            "pedcli_version": __version__,
            "command": {"participants": n_participants, "seed": seed, "format": fmt,
                        "conditions": list(conditions),
                        **{k: v for k, v in options.items() if v is not None}},
            "parameters": params,
            "totals": study_totals(sessions),
            "sessions": sessions,
        }
        write_json(stage / SUMMARY_FILE, record)
        write_json(stage / PARAMS_FILE, {"stage": "simulate", "pedcli_version": __version__,
                                         "command": record["command"],
                                         "parameters": params})
    return record


def study_totals(sessions: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Totals over session summaries: sessions, crossings, gaps, accepted, waits, conflicts,
    vehicles, aborted attempts."""
    waits = np.asarray([w for s in sessions for w in s["wait_times_s"]], dtype=np.float64)
    n_gaps = int(sum(s["gaps"] for s in sessions))
    n_acc = int(sum(s["accepted"] for s in sessions))
    return {
        "sessions": len(sessions),
        "crossings": int(sum(s["crossings"] for s in sessions)),
        "gaps": n_gaps, "accepted": n_acc,
        "accepted_share": n_acc / n_gaps if n_gaps else float("nan"),
        "wait_median_s": float(np.median(waits)) if len(waits) else float("nan"),
        "wait_mean_s": float(np.mean(waits)) if len(waits) else float("nan"),
        "wait_max_s": float(np.max(waits)) if len(waits) else float("nan"),
        "conflicts": int(sum(s["conflicts"] for s in sessions)),
        "vehicles": int(sum(s["vehicles"] for s in sessions)),
        "aborts": int(sum(s.get("aborts", 0) for s in sessions)),
    }
