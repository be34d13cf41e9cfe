"""P(accept | gap size): a logit fitted to a study's evaluated gaps against logit references.

* **Gap size** of an evaluated gap (``gaps.parquet``): ``av_distance_m / av_speed_mps`` at the
  gap start, the time the next approaching vehicle needs to reach the pedestrian's
  longitudinal position (the paper's traffic gap; the authors' ``F_pedDistToVeh / F_vehVel``).
  Left out and counted: gaps without an approaching vehicle, vehicles slower than
  ``MIN_VEHICLE_SPEED_MPS`` (the authors' filter: no finite gap), and accepted gaps whose
  crossing had ``vehicle_stopped`` true (the vehicle yielded: the gap was not the traffic's).
* **Fit**: ``P(accept | g) = 1 / (1 + exp(-(b0 + b1 g)))`` by maximum likelihood without a
  penalty (:class:`sklearn.linear_model.LogisticRegression`, ``C = inf``); ``p50 = -b0 / b1``.
* **Intervals**: percentile bootstrap over participants (each resampled participant brings
  all its gaps), for the coefficients, p50, the curve at every grid point and max |dP|.
* **max |dP|** against a reference: the largest |P_study(g) - P_ref(g)| over the grid points
  inside the range of the study's gap sizes (the fit says nothing beyond its data).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression

from pedcli.compare import distributions as dist
from pedcli.compare.distributions import finite_or_none as _num
from pedcli.compare.distributions import pair_or_none as _pair
from pedcli.compare.references import AcceptanceCurveReference

MIN_VEHICLE_SPEED_MPS = 0.5
GRID_STEP_S = 0.1
GAP_SIZE_DEFINITION = (
    "av_distance_m / av_speed_mps at the gap start (gaps.parquet): the time the next "
    "approaching vehicle needs to reach the pedestrian's longitudinal position")


@dataclass
class EvaluatedGaps:
    """Gap sizes (s) and decisions of the evaluated gaps kept, and what was left out."""

    gaps: pd.DataFrame  # participant_id, gap_size_s, accepted
    counts: dict[str, int]

    def groups(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(gap sizes, accepted) per participant, in participant order."""
        return [(g["gap_size_s"].to_numpy(dtype=float), g["accepted"].to_numpy(dtype=bool))
                for _, g in self.gaps.groupby("participant_id", sort=True)]


def select_evaluated_gaps(gaps: pd.DataFrame, crossings: pd.DataFrame) -> EvaluatedGaps:
    """Gap sizes of a validated gaps table, with the exclusions of the module docstring."""
    d = gaps["av_distance_m"].to_numpy(dtype=float)
    v = gaps["av_speed_mps"].to_numpy(dtype=float)
    accepted = gaps["accepted"].to_numpy(dtype=bool)
    keys = ["session_id", "pedestrian_id", "crossing_id"]
    stopped_rows = crossings.loc[crossings["vehicle_stopped"].fillna(False).astype(bool), keys]
    stopped = pd.MultiIndex.from_frame(stopped_rows.astype({"crossing_id": "Int64"}))
    own = pd.MultiIndex.from_frame(gaps[keys].astype({"crossing_id": "Int64"}))
    yielded = accepted & own.isin(stopped)
    no_vehicle = ~(np.isfinite(d) & np.isfinite(v))
    slow = ~no_vehicle & (v < MIN_VEHICLE_SPEED_MPS)
    use = ~no_vehicle & ~slow & ~yielded
    with np.errstate(divide="ignore", invalid="ignore"):
        size = d / v
    kept = pd.DataFrame({"participant_id": gaps["participant_id"].to_numpy()[use],
                         "gap_size_s": size[use], "accepted": accepted[use]})
    counts = {
        "n_gaps": len(gaps), "n_used": int(use.sum()),
        "n_accepted_used": int(accepted[use].sum()),
        "excluded_no_approaching_vehicle": int(no_vehicle.sum()),
        "excluded_vehicle_slower_than_min_speed": int(slow.sum()),
        "excluded_accepted_vehicle_stopped": int((yielded & ~no_vehicle & ~slow).sum()),
        "n_participants": int(kept["participant_id"].nunique()),
    }
    return EvaluatedGaps(gaps=kept, counts=counts)


def fit_logit(gap_s: np.ndarray, accepted: np.ndarray) -> tuple[float, float]:
    """Maximum-likelihood (b0, b1) of P(accept | g) = expit(b0 + b1 g); NaN if not estimable.

    Not estimable: fewer than 2 of either outcome, or a perfectly separated sample (the
    coefficients diverge).
    """
    y = np.asarray(accepted, dtype=bool)
    if y.sum() < 2 or (~y).sum() < 2:
        return math.nan, math.nan
    x = np.asarray(gap_s, dtype=float).reshape(-1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        try:
            model = LogisticRegression(C=math.inf, solver="newton-cholesky", max_iter=200).fit(x, y)
        except ConvergenceWarning:
            return math.nan, math.nan
    return float(model.intercept_[0]), float(model.coef_[0, 0])


def p50(b0: float, b1: float) -> float:
    """The gap (s) accepted half of the time; NaN when P(accept) does not rise with the gap."""
    return -b0 / b1 if math.isfinite(b0) and math.isfinite(b1) and b1 > 0 else math.nan


def _expit(b0: float, b1: float, grid: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return np.asarray(1.0 / (1.0 + np.exp(-(b0 + b1 * grid))))


def _max_abs_dp(p: np.ndarray, q: np.ndarray, inside: np.ndarray,
                grid: np.ndarray) -> tuple[float, float]:
    diff = np.abs(p - q)
    if not inside.any() or not np.isfinite(diff[inside]).all():
        return math.nan, math.nan
    i = int(np.flatnonzero(inside)[np.argmax(diff[inside])])
    return float(diff[i]), float(grid[i])


def _list(a: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(a, dtype=float)]


def acceptance_curves(sample: EvaluatedGaps, refs: Sequence[AcceptanceCurveReference],
                      max_gap_s: float, seed: int, bootstrap: int,
                      tick: Callable[[], None]) -> dict[str, Any]:
    """comparison.json ``acceptance_curve``: ``study``, one entry per reference, the axis."""
    grid = np.round(np.arange(0.0, max_gap_s + GRID_STEP_S / 2, GRID_STEP_S), 9)
    x = sample.gaps["gap_size_s"].to_numpy(dtype=float)
    y = sample.gaps["accepted"].to_numpy(dtype=bool)
    b0, b1 = fit_logit(x, y)
    inside = (grid >= x.min()) & (grid <= x.max()) if x.size else np.zeros(grid.size, bool)
    ref_p = [r.p_accept(grid) for r in refs]
    groups = sample.groups()

    def statistic(idx: np.ndarray) -> np.ndarray:
        tick()
        gx = np.concatenate([groups[k][0] for k in idx])
        gy = np.concatenate([groups[k][1] for k in idx])
        c0, c1 = fit_logit(gx, gy)
        p = _expit(c0, c1, grid)
        dps = [_max_abs_dp(p, q, inside, grid)[0] for q in ref_p]
        return np.concatenate([[c0, c1, p50(c0, c1)], p, dps])

    bounds = None
    if math.isfinite(b0):
        bounds = dist.cluster_bootstrap(len(groups), statistic, bootstrap,
                                        np.random.default_rng([seed, 3]))
    lo = bounds[0] if bounds is not None else np.full(3 + grid.size + len(refs), math.nan)
    hi = bounds[1] if bounds is not None else lo
    p_study = _expit(b0, b1, grid)
    study = {
        "p50_gap_s": _num(p50(b0, b1)), "p50_gap_s_ci95": _pair(lo[2], hi[2]),
        "intercept": _num(b0), "intercept_ci95": _pair(lo[0], hi[0]),
        "slope_per_s": _num(b1), "slope_per_s_ci95": _pair(lo[1], hi[1]),
        "curve": {"gap_s": _list(grid), "p_accept": _list(p_study),
                  "p_accept_ci95_low": _list(lo[3:3 + grid.size]),
                  "p_accept_ci95_high": _list(hi[3:3 + grid.size])},
        "gap_size_range_s": [float(x.min()), float(x.max())] if x.size else None,
        "p50_within_gap_size_range": bool(x.size) and math.isfinite(p50(b0, b1))
        and bool(x.min() <= p50(b0, b1) <= x.max()),
        "gaps": sample.counts,
        "note": None if math.isfinite(b0) else "no logit could be fitted (fewer than 2 "
        "accepted or 2 rejected gaps, or perfectly separated decisions)",
    }
    out: dict[str, Any] = {"study": study}
    for k, (r, q) in enumerate(zip(refs, ref_p, strict=True)):
        dp, at = _max_abs_dp(p_study, q, inside, grid)
        out[r.name] = {
            "p50_gap_s": r.p50_gap_s, "intercept": r.intercept, "slope_per_s": r.slope,
            "curve": {"gap_s": _list(grid), "p_accept": _list(q)},
            "max_abs_dp": _num(dp), "max_abs_dp_gap_s": _num(at),
            "max_abs_dp_ci95": _pair(lo[3 + grid.size + k], hi[3 + grid.size + k]),
            "p50_difference_s": _num(p50(b0, b1) - r.p50_gap_s),
        }
    return out




CURVE_PROTOCOL = (
    "study: logit P(accept | gap size) fitted by maximum likelihood (scikit-learn "
    "LogisticRegression, no penalty) on the evaluated gaps of gaps.parquet; gap size = "
    + GAP_SIZE_DEFINITION + f"; left out and counted: no approaching vehicle, vehicle slower "
    f"than {MIN_VEHICLE_SPEED_MPS} m/s, accepted gaps whose vehicle stopped for the "
    "pedestrian. Each reference's logit on the same axis (grid step "
    f"{GRID_STEP_S} s); max_abs_dp = the largest |P_study - P_reference| over the grid points "
    "inside the study's range of gap sizes (gap_size_range_s); 95% intervals: participant "
    "bootstrap of the whole fit")
