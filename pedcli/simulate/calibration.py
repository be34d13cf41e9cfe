"""Walking speeds of a simulated study, measured from its tracker logs.

:func:`run_study` simulates a study in memory (no files) and returns its truth gaps, the
session summaries and the mean speed of every truth segment (sidewalk = approach and walk
away, crossing = cross), to compare with the study's measured means (1.52 / 1.68 m/s).
The comparison of the simulated gaps with real ones is :mod:`pedcli.simulate.realism`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from pedcli.frames import world_to_crosswalk
from pedcli.parallel import map_tasks
from pedcli.simulate.study import SessionResult, SessionSpec, simulate_session, study_specs


def _one(spec: SessionSpec) -> tuple[pd.DataFrame, dict[str, Any], dict[str, list[float]]]:
    res = simulate_session(spec)
    g = res.log.truth_gaps.copy() if res.log.truth_gaps is not None else pd.DataFrame()
    g["participant_id"] = spec.participant_id
    g["condition"] = spec.condition
    return g, res.summary, segment_speeds(res)


def _moving(sel: np.ndarray, x: np.ndarray, y: np.ndarray, stop_m: float = 0.05) -> np.ndarray:
    """``sel`` (sample indices of a segment) up to where the pedestrian stops: samples
    within ``stop_m`` of the segment's last position at its end (the pause at the ball box
    before the next approach) are not walking."""
    if len(sel) == 0:
        return sel
    near = np.hypot(x[sel] - x[sel[-1]], y[sel] - y[sel[-1]]) < stop_m
    far = np.flatnonzero(~near)
    return sel[:far[-1] + 2] if len(far) else sel[:1]


def segment_speeds(res: SessionResult, edge_samples: int = 5) -> dict[str, list[float]]:
    """Mean speed (m/s) of every truth segment, from the logged tracker positions.

    A segment's speed is the distance between the mean of its first and of its last
    ``edge_samples`` positions over the time between them (tracker noise averages out),
    up to where the pedestrian stops (:func:`_moving`).
    Returns {"sidewalk": [...], "crossing": [...]} (approach + walk away, cross).
    """
    log = res.log
    sc = log.scene
    p = log.pedestrians
    x, y = world_to_crosswalk(p["x"], p["y"], sc.origin_xy_m, sc.road_heading_rad)
    t = p["t_s"].to_numpy()
    ev = log.truth_actions
    assert ev is not None
    times = ev["t_s"].to_numpy()
    acts = ev["action"].tolist()
    ends = [*times[1:].tolist(), float(t[-1])]
    out: dict[str, list[float]] = {"sidewalk": [], "crossing": []}
    for t0, t1, a in zip(times.tolist(), ends, acts, strict=True):
        if a == "wait":
            continue
        sel = _moving(np.flatnonzero((t >= t0) & (t < t1)), x, y)
        if len(sel) < 2 * edge_samples + 2:
            continue
        a_i, b_i = sel[:edge_samples], sel[-edge_samples:]
        dx = x[b_i].mean() - x[a_i].mean()
        dy = y[b_i].mean() - y[a_i].mean()
        dt = t[b_i].mean() - t[a_i].mean()
        if dt <= 0.5:
            continue
        key = "crossing" if a == "cross" else "sidewalk"
        out[key].append(float(np.hypot(dx, dy) / dt))
    return out


def run_study(n_participants: int, seed: int, workers: int = 1,
              conditions: tuple[str, ...] = ("defensive", "normal", "aggressive"),
              ) -> tuple[pd.DataFrame, list[dict[str, Any]], dict[str, list[float]]]:
    """Simulate in memory; return truth gaps (all sessions), summaries and segment speeds."""
    specs = study_specs(n_participants, seed, conditions)
    res = map_tasks(_one, specs, workers=workers)
    gaps = pd.concat([r[0] for r in res], ignore_index=True)
    speeds: dict[str, list[float]] = {"sidewalk": [], "crossing": []}
    for r in res:
        for k in speeds:
            speeds[k].extend(r[2][k])
    return gaps, [r[1] for r in res], speeds
