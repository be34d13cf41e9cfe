"""Fit the simulator parameters that only a simulation can relate to the real gaps table.

Method of simulated moments, with common random numbers across the values tried, in this
order:

1. ``pedestrian.waiting.sway_speed_sd_mps`` (the sway while waiting), on a simulated study
   of :data:`FIT_PARTICIPANTS` participants x the three conditions, seed :data:`FIT_SEED`
   (root found by Brent's method): the share of the rejected gaps met while waiting whose
   pedestrian speed reads below :data:`STILL_MPS` (standing still at the position log's
   resolution) equals the real table's (its fitted participants). The simulated speed is
   the one pedcli measures: the feature's window mean (:mod:`pedcli.features.gaps`) of the
   causal speed estimate (:mod:`pedcli.features.kinematics`) from the session's simulated
   position-tracker samples (rate, jitter, drops, noise, resolution), not the true speed;
2. ``decision.calibration.offset.approaching`` and ``.waiting``, jointly, on a larger
   study of :data:`OFFSET_FIT_PARTICIPANTS` participants, seed :data:`FIT_SEED` (its
   first :data:`FIT_PARTICIPANTS` participants are the sway study's sessions): the latent
   model (:mod:`pedcli.simulate.decision`) is fitted to real gaps but decides on simulated
   ones, which are not the real ones in every respect; its offsets (base rates on the logit
   scale, one for the gaps met approaching, one for those met waiting) are the parameters
   that move the accepted shares. The share of the evaluated gaps met approaching (wait 0;
   the simulator's gap records, evaluated as pedcli's features evaluate them: at their
   start, and since the zone-entry rule of session 9 never at the set-off from the ball
   box, which is no entry into the zone) that are accepted equals the real table's share of
   its gaps with causal wait 0, and the share of those met waiting equals the real share of
   its gaps with causal wait > 0. The two shares are not independent (a crossing's later
   approaches start when its waits end, and who is left waiting depends on who took a gap
   walking up), so both are solved together (:func:`fit_offsets`: Newton's method on the
   two shares of one study, Jacobian by forward differences at the start, Broyden
   updates, until the step is below :data:`OFFSET_TOL` logit in both; the best of the
   evaluations is kept, not the last). The larger study:
   a 30-participant study's share is one draw of a heavy-tailed population (the long waits
   of a few low-intercept participants), 0.202 +- 0.035 between 13 seeds at fixed offsets
   (session 14's offsets, docs/simulator.md Realism; session 13's, 0.23 +- 0.04:
   docs/simulator-history.md, Decisions); fitting to it fitted the offsets to that draw.

Nothing here looks at a classifier's score. ``python -m pedcli.simulate.fit_moments
GAPS.csv --holdout p08,p09,p10 [--out PARAMS.json] [--workers N] [--offsets-only]``
rewrites the values (with ``--offsets-only`` the two offsets alone, starting from the
file's values) and records each fit in ``decision.moment_fit``.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import optimize

from pedcli.errors import ParameterError
from pedcli.features.kinematics import causal_fit, window_mean
from pedcli.features.params import FeatureParams
from pedcli.features.wait import causal_wait_time
from pedcli.parallel import map_tasks
from pedcli.simulate.decision import load_params
from pedcli.simulate.fit_behaviour import set_path
from pedcli.simulate.fit_decision import default_params_path, load_gaps
from pedcli.simulate.logbuild import tracker_samples
from pedcli.simulate.session import SessionRun
from pedcli.simulate.study import study_specs

FIT_PARTICIPANTS = 30
#: the offsets' fitting study (seed FIT_SEED; its first FIT_PARTICIPANTS are the sway's)
OFFSET_FIT_PARTICIPANTS = 120
FIT_SEED = 1
SWAY_PATH = "pedestrian.waiting.sway_speed_sd_mps"
APPROACH_OFFSET_PATH = "decision.calibration.offset.approaching"
WAIT_OFFSET_PATH = "decision.calibration.offset.waiting"
#: a pedestrian speed below this (m/s) is standing still: the real table's values are
#: multiples of 0.002 m/s (positions rounded to 1 cm, then filtered), most of them exactly 0
STILL_MPS = 0.005
#: search interval and tolerance of each fitted value
BRACKETS = {SWAY_PATH: (0.0005, 0.05, 2e-4), APPROACH_OFFSET_PATH: (-4.0, 4.0, 0.01),
            WAIT_OFFSET_PATH: (-4.0, 4.0, 0.01)}
OFFSET_PATHS = (APPROACH_OFFSET_PATH, WAIT_OFFSET_PATH)
#: the joint offsets fit: tolerance (logit), forward-difference step, largest Newton step,
#: most Newton steps
OFFSET_TOL = 0.01
OFFSET_FD_STEP = 0.25
OFFSET_MAX_STEP = 1.0
OFFSET_MAX_ITER = 10


def _session_gaps(task: tuple[Any, dict[str, Any]] | tuple[Any, dict[str, Any], bool]
                  ) -> list[dict[str, Any]]:
    """The evaluated gap records of one simulated session (``task``: spec, params and
    whether to measure), each with ``measured_speed_mps`` when measured: the pedestrian
    speed pedcli's features would read at its start from the session's position-tracker
    samples."""
    spec, params, *measure = task
    run = SessionRun(spec, params).run()
    gaps = run.walker.gaps
    if not gaps or not (measure[0] if measure else True):
        return gaps
    samples = tracker_samples(run)[2]
    fp = FeatureParams()
    t = samples["t_s"].to_numpy(dtype=np.float64)
    vx, vy, _, _ = causal_fit(t, samples["x"].to_numpy(dtype=np.float64),
                              samples["y"].to_numpy(dtype=np.float64), fp.velocity)
    starts = np.asarray([g["gap_start_s"] for g in gaps], dtype=np.float64)
    speed, _ = window_mean(t, np.hypot(vx, vy), starts, fp.gaps.speed_window_s,
                           fp.gaps.speed_max_hold_s)
    return [{**g, "measured_speed_mps": float(v)} for g, v in zip(gaps, speed, strict=True)]


def simulated_gaps(params: dict[str, Any], workers: int = 1, measure: bool = True,
                   participants: int = FIT_PARTICIPANTS) -> pd.DataFrame:
    """Every evaluated gap of the fitting study (``participants``, seed :data:`FIT_SEED`)
    under ``params`` (with the measured speed when ``measure``)."""
    tasks = [(s, params, measure) for s in study_specs(participants, FIT_SEED)]
    return pd.DataFrame([g for gaps in map_tasks(_session_gaps, tasks, workers=workers)
                         for g in gaps])


def still_share(gaps: pd.DataFrame) -> float:
    """Share of the rejected gaps met while waiting whose measured pedestrian speed
    (``measured_speed_mps``) is below :data:`STILL_MPS`."""
    sel = (gaps["wait_time_s"] > 0) & ~gaps["accepted"].astype(bool)
    return float((gaps.loc[sel, "measured_speed_mps"] < STILL_MPS).mean())


def accepted_share(gaps: pd.DataFrame) -> float:
    return float(gaps["accepted"].astype(bool).mean())


def approach_share(gaps: pd.DataFrame) -> float:
    """Accepted share of the gaps met approaching (wait 0)."""
    return accepted_share(gaps[gaps["wait_time_s"] <= 0])


def waiting_share(gaps: pd.DataFrame) -> float:
    """Accepted share of the gaps met waiting (wait > 0)."""
    return accepted_share(gaps[gaps["wait_time_s"] > 0])


def fit_one(params: dict[str, Any], path: str, moment: Callable[[pd.DataFrame], float],
            target: float, workers: int = 1) -> dict[str, Any]:
    """The value of ``path`` at which ``moment`` of the simulated gaps equals ``target``."""
    def gap(value: float) -> float:
        p = copy.deepcopy(params)
        set_path(p, path, value)
        return moment(simulated_gaps(p, workers, measure=path == SWAY_PATH)) - target

    lo, hi, tol = BRACKETS[path]
    value = float(optimize.brentq(gap, lo, hi, xtol=tol))
    return {"parameter": path, "value": value, "target": target,
            "simulated": gap(value) + target, "participants": FIT_PARTICIPANTS,
            "seed": FIT_SEED}


def offset_shares(gaps: pd.DataFrame) -> np.ndarray:
    """The two moments of the offsets: accepted shares approaching, waiting."""
    return np.array([approach_share(gaps), waiting_share(gaps)])


def fit_offsets(params: dict[str, Any], targets: dict[str, float], workers: int = 1,
                log: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """The two offsets at which the study of :data:`OFFSET_FIT_PARTICIPANTS` accepts the
    ``targets`` shares approaching and waiting, solved together from ``params``' values:
    Newton's method, the Jacobian by forward differences (:data:`OFFSET_FD_STEP`) at the
    start and Broyden's updates after, steps capped at :data:`OFFSET_MAX_STEP`; done when
    the next step is below :data:`OFFSET_TOL` in both. The values returned are the best of
    those simulated (:func:`best_evaluation`: the smallest largest share residual), not
    the last: the shares of one study are not smooth at the tolerance's scale, so the last
    Newton step can land further from the targets than an earlier evaluation. Raises
    :class:`ParameterError` when :data:`OFFSET_MAX_ITER` steps do not get there."""
    target = np.array([targets[p] for p in OFFSET_PATHS])
    evaluations: list[tuple[list[float], list[float]]] = []

    def residual(x: np.ndarray) -> np.ndarray:
        p = copy.deepcopy(params)
        for path, v in zip(OFFSET_PATHS, x, strict=True):
            set_path(p, path, float(v))
        s = offset_shares(simulated_gaps(p, workers, measure=False,
                                         participants=OFFSET_FIT_PARTICIPANTS))
        evaluations.append(([float(v) for v in x], [float(v) for v in s]))
        if log is not None:
            log(f"offsets {x[0]:+.4f} / {x[1]:+.4f}: shares {s[0]:.4f} / {s[1]:.4f} "
                f"(targets {target[0]:.4f} / {target[1]:.4f})")
        return s - target

    x = np.array([float(_get_path(params, p)) for p in OFFSET_PATHS])
    f = residual(x)
    jac = np.empty((2, 2))
    for j in range(2):
        xh = x.copy()
        xh[j] += OFFSET_FD_STEP
        jac[:, j] = (residual(xh) - f) / OFFSET_FD_STEP
    for _ in range(OFFSET_MAX_ITER):
        try:
            step = -np.linalg.solve(jac, f)
        except np.linalg.LinAlgError as exc:
            raise ParameterError(f"offsets fit: singular Jacobian {jac.tolist()}") from exc
        if np.all(np.abs(step) < OFFSET_TOL):
            break
        step = np.clip(step, -OFFSET_MAX_STEP, OFFSET_MAX_STEP)
        f_new = residual(x + step)
        jac = jac + np.outer(f_new - f - jac @ step, step) / float(step @ step)
        x, f = x + step, f_new
    else:
        raise ParameterError(f"offsets fit: no convergence to {OFFSET_TOL} logit in "
                             f"{OFFSET_MAX_ITER} steps (tried {evaluations})")
    values, shares = best_evaluation(evaluations, target)
    return [{"parameter": path, "value": v, "target": float(t), "simulated": s,
             "participants": OFFSET_FIT_PARTICIPANTS, "seed": FIT_SEED,
             "method": "joint Newton-Broyden on both shares",
             "evaluations": len(evaluations)}
            for path, v, t, s in zip(OFFSET_PATHS, values, target, shares, strict=True)]


def best_evaluation(evaluations: list[tuple[list[float], list[float]]],
                    target: np.ndarray) -> tuple[list[float], list[float]]:
    """The (values, shares) of ``evaluations`` (each: the offsets tried, (2,), and the
    shares simulated there, (2,)) whose largest absolute share residual against ``target``
    (2,) is smallest; of equally good ones the latest."""
    def worst(ev: tuple[list[float], list[float]]) -> float:
        return float(np.max(np.abs(np.asarray(ev[1]) - target)))

    best = min(range(len(evaluations)), key=lambda i: (worst(evaluations[i]), -i))
    return evaluations[best]


def _get_path(params: dict[str, Any], path: str) -> Any:
    node: Any = params
    for key in path.split("."):
        node = node[key]
    return node


def real_moments(real: pd.DataFrame) -> dict[str, float]:
    """The targets: share of the rejected waiting gaps standing still, accepted shares of
    the gaps met approaching and of those met waiting (causal wait)."""
    wait = causal_wait_time(real) > 0
    acc = real["accepted"].astype(bool)
    return {SWAY_PATH: float((real.loc[wait & ~acc, "ped_speed_mps"] < STILL_MPS).mean()),
            APPROACH_OFFSET_PATH: float(acc[~wait].mean()),
            WAIT_OFFSET_PATH: float(acc[wait].mean())}


def fit_moments(params: dict[str, Any], real: pd.DataFrame, workers: int = 1,
                offsets_only: bool = False, log: Callable[[str], None] | None = None
                ) -> list[dict[str, Any]]:
    """Fit the sway (unless ``offsets_only``), then the two offsets together (see module);
    updates ``params`` in place."""
    targets = real_moments(real)
    fits = []
    if not offsets_only:
        fit = fit_one(params, SWAY_PATH, still_share, targets[SWAY_PATH], workers)
        set_path(params, SWAY_PATH, fit["value"])
        fits.append(fit)
    for fit in fit_offsets(params, targets, workers, log):
        set_path(params, fit["parameter"], fit["value"])
        fits.append(fit)
    return fits


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gaps_csv", help="a gaps table, e.g. vavi_gaps_p01-p10.csv")
    ap.add_argument("--out", default=str(default_params_path()),
                    help="parameter file to update (default: the packaged one)")
    ap.add_argument("--holdout", default="", help="comma list of participants left out")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--offsets-only", action="store_true",
                    help="refit the two offsets only (the sway record is kept)")
    args = ap.parse_args(argv)
    holdout = [p for p in args.holdout.split(",") if p]
    gaps = load_gaps(args.gaps_csv)
    out = Path(args.out)
    params = load_params(out)
    fits = fit_moments(params, gaps[~gaps["participant_id"].isin(holdout)], args.workers,
                       args.offsets_only, log=lambda m: print(m, file=sys.stderr, flush=True))
    if args.offsets_only:
        fitted = {f["parameter"] for f in fits}
        kept = [f for f in params["decision"].get("moment_fit", {}).get("fits", [])
                if f["parameter"] not in fitted]
        fits = kept + fits
    params["decision"]["moment_fit"] = {
        "protocol": "method of simulated moments (pedcli.simulate.fit_moments)",
        "source": Path(args.gaps_csv).name, "held_out_participants": holdout, "fits": fits}
    out.write_text(json.dumps(params, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(fits, indent=2))


if __name__ == "__main__":
    main()
