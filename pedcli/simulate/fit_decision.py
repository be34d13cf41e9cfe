"""Fit the simulator's latent gap-acceptance model to a real VR gaps table.

Model (per evaluated gap j of participant i)::

    logit P(accept) = b0 + u_i + sum_k b_k z_k(features_ij),   u_i ~ N(0, sigma_u^2)

with the covariates ``z`` of :data:`COVARIATES` (the log of the expected time gap
``av_distance_m / av_speed_mps`` first; then the gap's features, with slopes of their own
for the crosswalk and kerb distance and the log expected gap of the gaps met waiting, the
``waiting_x_*`` columns; the pedestrian speed enters for a gap met waiting only (its slope
approaching was +0.008 per m/s and the held-out likelihood is higher without it, session
10), and the gaze ratio not at all (its slope was +0.02 and the held-out likelihood is
higher without it, session 9); the last two are the session's
driving condition,
:func:`condition_columns`: with them the held-out likelihood below is -203.0 against -209.4
without, on p01-p07, one participant spread). The fit is a random-intercept logistic regression
estimated by the Laplace approximation of the marginal likelihood: for a given
``sigma_u`` the fixed effects and the intercepts are the joint posterior mode (penalised
likelihood, L-BFGS); ``sigma_u`` maximises the Laplace-approximate marginal likelihood
(bounded scalar search over log sigma_u). statsmodels / lme4 are not available; this is the
``nAGQ = 0``-style approximation of a GLMM.

The released table's ``wait_time_s`` is not causal: it is the wait accumulated to the gap's
end (to the crossing start for an accepted gap). The fit uses the causal wait at the gap
start instead (:func:`pedcli.features.wait.causal_wait_time`), which is what the simulator
(and pedcli's features) measure.

The scale of the linear predictor and the between-participant spread used for simulation
are chosen by held-out likelihood (:func:`heldout_scale`): leave one participant out, fit
the fixed effects on the others, and score the left-out participant's gaps by their marginal
likelihood under ``expit(k * (b0 + b . z) + u)``, ``u ~ N(0, s^2)`` (Gauss-Hermite); (k, s)
maximise the sum over participants. Nothing here looks at a classifier's score.

The crossing delay (gap start to crossing start of gaps accepted while waiting) is fitted as
a shifted exponential (maximum likelihood: shift = minimum, scale = mean - minimum).

Run ``python -m pedcli.simulate.fit_decision GAPS.csv [--out PARAMS.json] [--holdout ...]``
to refit; it rewrites the ``decision.fit``, ``heldout_scale`` and ``delay_fit`` blocks and the
closed-form behaviour values of :mod:`pedcli.simulate.fit_behaviour`, keeping the
assumptions; then ``python -m pedcli.simulate.fit_moments`` fits the simulated moments.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import optimize, special

from pedcli.errors import InputError
from pedcli.features.wait import causal_wait_time
from pedcli.simulate.fit_behaviour import fit_behaviour, set_path
from pedcli.simulate.scenario import CONDITIONS

FloatArray = npt.NDArray[np.float64]

#: Covariates of the latent model, as (name, description); computed by :func:`covariates`.
COVARIATES: tuple[tuple[str, str], ...] = (
    ("log_expected_gap_s", "log of av_distance_m / av_speed_mps (s), clipped to [0.5, 20] s"),
    ("waiting", "1 when wait_time_s > 0 (waiting), 0 while approaching"),
    ("wait_time_capped_s", "min(wait_time_s, 10 s)"),
    ("curb_distance_m", "lateral distance to the road edge (m)"),
    ("cw_distance_m", "longitudinal distance to the crosswalk (m)"),
    ("waiting_x_ped_speed_mps", "ped_speed_mps (mean pedestrian speed over the previous 1 s) "
     "of a gap met waiting, 0 approaching"),
    ("waiting_x_cw_distance_m", "cw_distance_m of a gap met waiting (at most 2.4 m), 0 "
     "approaching"),
    ("waiting_x_curb_distance_m", "curb_distance_m of a gap met waiting (at most 2.4 m), 0 "
     "approaching"),
    ("waiting_x_log_expected_gap_s", "log_expected_gap_s of a gap met waiting, 0 approaching"),
    ("waiting_x_av_speed_mps", "av_speed_mps (the next vehicle's speed, clipped to [3.5, 16] "
     "m/s) of a gap met waiting, 0 approaching"),
    ("defensive", "1 in the defensive driving condition (the released table's scenario1)"),
    ("normal", "1 in the normal driving condition (scenario2); aggressive is the base"),
)
#: The released table's scenarios as Table I's driving behaviours, read off its AV speeds at
#: gap starts (p01-p10): scenario1 slows to 3.7 m/s (mean 9.7), scenario2 to 12.2 m/s,
#: scenario3 never (15.6-15.9 m/s): defensive, normal, aggressive. The simulator's own names
#: map to themselves.
CONDITION_OF_SCENARIO = {"scenario1": "defensive", "scenario2": "normal",
                         "scenario3": "aggressive", "defensive": "defensive",
                         "normal": "normal", "aggressive": "aggressive"}
#: The covariates that are features of a gap (the rest describe its session).
N_GAP_COVARIATES = 10
REQUIRED = ("participant_id", "session_id", "condition", "crossing_id", "gap_start_s",
            "av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio", "curb_distance_m",
            "cw_distance_m", "ped_speed_mps", "accepted", "actual_gap_s")
EXPECTED_GAP_CAP_S = 20.0
#: Floor of the expected gap before its log (the VR table's shortest is 1.61 s, p01-p10).
EXPECTED_GAP_FLOOR_S = 0.5
#: Upper bound of the crosswalk and kerb distance of a gap met waiting, as the model sees
#: them: the waiting gaps of the VR table's fitted participants reach 2.39 m and 2.35 m
#: (p01-p07; the held-out p08-p10 2.42 m and 2.33 m), and their slopes of their own
#: (+3.36 /m and -3.99 /m) are not extrapolated beyond (a simulated pedestrian waiting
#: 3 m from the crosswalk would otherwise accept nearly every gap). No fitted gap is clipped.
WAITING_DISTANCE_CAP_M = 2.4
#: Range of the next vehicle's speed of a gap met waiting, as the model sees it: the VR
#: table's waiting gaps have it at 3.91-15.87 m/s (p01-p07; p08-p10 3.67-15.91 m/s), so no
#: fitted gap is clipped, and its slope of its own is not extrapolated beyond (a vehicle
#: queued to a stop is seen at 3.5 m/s).
WAITING_AV_SPEED_RANGE_MPS = (3.5, 16.0)
#: Wait-time cap of the covariate; among log(1 + w), w and min(w, cap) for cap in 5..20 s,
#: min(w, 10 s) had the best Laplace marginal likelihood on the VR table (248.7 vs 254.0 for
#: log1p and 267.2 for linear). It also keeps the model from making a long wait ever longer.
WAIT_CAP_S = 10.0


def covariates(av_distance_m: npt.ArrayLike, av_speed_mps: npt.ArrayLike,
               wait_time_s: npt.ArrayLike, curb_distance_m: npt.ArrayLike,
               cw_distance_m: npt.ArrayLike, ped_speed_mps: npt.ArrayLike,
               gaze_ratio: npt.ArrayLike) -> FloatArray:
    """The gap covariates (n, :data:`N_GAP_COVARIATES`) from the Table II features (arrays
    (n,)); ``gaze_ratio`` is taken with the others and not used, ``ped_speed_mps`` is used
    for the gaps met waiting only (see :data:`COVARIATES`)."""
    d = np.asarray(av_distance_m, dtype=np.float64)
    v = np.asarray(av_speed_mps, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        eg = np.where(v > 0.05, d / np.maximum(v, 0.05), EXPECTED_GAP_CAP_S)
    eg = np.log(np.clip(eg, EXPECTED_GAP_FLOOR_S, EXPECTED_GAP_CAP_S))
    w = np.maximum(np.asarray(wait_time_s, dtype=np.float64), 0.0)
    waiting = (w > 0).astype(np.float64)
    curb = np.asarray(curb_distance_m, dtype=np.float64)
    cw = np.asarray(cw_distance_m, dtype=np.float64)
    curb = np.where(waiting > 0, np.minimum(curb, WAITING_DISTANCE_CAP_M), curb)
    cw = np.where(waiting > 0, np.minimum(cw, WAITING_DISTANCE_CAP_M), cw)
    speed = np.asarray(ped_speed_mps, dtype=np.float64)
    return np.column_stack([
        eg,
        waiting,
        np.minimum(w, WAIT_CAP_S),
        curb,
        cw,
        waiting * speed,
        waiting * cw,
        waiting * curb,
        waiting * eg,
        waiting * np.clip(v, *WAITING_AV_SPEED_RANGE_MPS),
    ])


def condition_columns(condition: npt.ArrayLike) -> FloatArray:
    """The condition covariates (n, 2): defensive and normal indicators of each row's
    condition (a scenario name of the released table or a driving behaviour)."""
    names = [CONDITION_OF_SCENARIO.get(str(c)) for c in np.asarray(condition, dtype=object)]
    unknown = sorted({str(c) for c, n in zip(np.asarray(condition, dtype=object), names,
                                               strict=True) if n is None})
    if unknown:
        raise InputError(f"gaps table: unknown condition(s) {', '.join(unknown)}; expected "
                         f"{', '.join(CONDITION_OF_SCENARIO)}")
    return np.column_stack([[n == "defensive" for n in names],
                            [n == "normal" for n in names]]).astype(np.float64).reshape(-1, 2)


def _joint_mode(Z: FloatArray, y: FloatArray, g: npt.NDArray[np.int64], n_groups: int,
                sigma_u: float, start: FloatArray | None) -> tuple[FloatArray, float]:
    """Posterior mode of (b0, b, u) for a given sigma_u; returns (params, penalised NLL)."""
    n, k = Z.shape
    X = np.column_stack([np.ones(n), Z])
    p_fix = k + 1

    def nll(theta: FloatArray) -> tuple[float, FloatArray]:
        beta, u = theta[:p_fix], theta[p_fix:]
        eta = X @ beta + u[g]
        # Bernoulli log-likelihood, numerically stable
        ll = np.sum(y * eta - np.logaddexp(0.0, eta))
        pen = 0.5 * np.sum(u * u) / sigma_u**2
        r = y - special.expit(eta)
        grad_beta = -(X.T @ r)
        grad_u = -np.bincount(g, weights=r, minlength=n_groups) + u / sigma_u**2
        return float(-ll + pen), np.concatenate([grad_beta, grad_u])

    theta0 = start if start is not None else np.zeros(p_fix + n_groups)
    res = optimize.minimize(nll, theta0, jac=True, method="L-BFGS-B",
                            options={"maxiter": 5000, "gtol": 1e-8})
    return np.asarray(res.x, dtype=np.float64), float(res.fun)


def _laplace_neg_marginal(Z: FloatArray, y: FloatArray, g: npt.NDArray[np.int64],
                          n_groups: int, sigma_u: float,
                          start: FloatArray | None) -> tuple[float, FloatArray]:
    theta, pnll = _joint_mode(Z, y, g, n_groups, sigma_u, start)
    p_fix = Z.shape[1] + 1
    X = np.column_stack([np.ones(len(y)), Z])
    eta = X @ theta[:p_fix] + theta[p_fix:][g]
    w = special.expit(eta) * (1 - special.expit(eta))
    h_u = np.bincount(g, weights=w, minlength=n_groups) + 1.0 / sigma_u**2
    # -log marginal ~ penalised NLL + n_groups*log(sigma_u) + 0.5*sum log h_u (+ const)
    return pnll + n_groups * math.log(sigma_u) + 0.5 * float(np.sum(np.log(h_u))), theta


def fit_random_intercept_logit(Z: FloatArray, y: FloatArray,
                               groups: npt.ArrayLike) -> dict[str, Any]:
    """Fit the random-intercept logistic model (Laplace approximation).

    ``Z``: covariates (n, k); ``y``: 0/1 (n,); ``groups``: participant labels (n,).
    Returns intercept, coefficients (k,), sigma_u, the intercepts' modes per group and the
    approximate negative log marginal likelihood.
    """
    labels, g = np.unique(np.asarray(groups).astype(str), return_inverse=True)
    g = g.astype(np.int64)
    state: dict[str, Any] = {"start": None}

    def objective(log_s: float) -> float:
        val, theta = _laplace_neg_marginal(Z, y, g, len(labels), math.exp(log_s),
                                           state["start"])
        state["start"] = theta
        return val

    res = optimize.minimize_scalar(objective, bounds=(math.log(0.02), math.log(5.0)),
                                   method="bounded", options={"xatol": 1e-3})
    sigma_u = math.exp(float(res.x))
    neg_ml, theta = _laplace_neg_marginal(Z, y, g, len(labels), sigma_u, state["start"])
    k = Z.shape[1]
    return {
        "intercept": float(theta[0]),
        "coefficients": [float(c) for c in theta[1:k + 1]],
        "sigma_u": sigma_u,
        "participant_intercepts": {str(lab): float(u) for lab, u in zip(labels, theta[k + 1:],
                                                                           strict=True)},
        "neg_log_marginal_likelihood": float(neg_ml),
    }


def _linear_predictor(fit: dict[str, Any], Z: FloatArray) -> FloatArray:
    return np.asarray(fit["intercept"] + Z @ np.asarray(fit["coefficients"]), dtype=np.float64)


#: Variants of the random intercepts scored by :func:`heldout_scale`: (per-condition
#: participant spread, session term). The last one is the model the simulator uses.
SPREAD_VARIANTS = {"participant": (False, False), "participant_session": (False, True),
                   "condition_participant_session": (True, True)}


def _heldout_ll(folds: list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                  npt.NDArray[np.int64]]],
                k: float, s_u: FloatArray, s_v: float, nodes: int) -> float:
    """Sum over the folds of log E_u[prod_sessions E_v[prod_j Bernoulli(y_j | expit(k eta_j +
    s_u[c_j] u + v))]], u ~ N(0, 1) per participant, v ~ N(0, s_v^2) per session, ``s_u``
    (3,) the participant spread in each of :data:`CONDITIONS` (Gauss-Hermite, ``nodes``
    nodes each; ``s_v == 0``: no session term)."""
    x, wts = np.polynomial.hermite_e.hermegauss(nodes)
    logw = np.log(wts / wts.sum())
    v_nodes, v_logw = (x, logw) if s_v > 0 else (np.zeros(1), np.zeros(1))
    total = 0.0
    for eta0, yt, sess, cond in folds:
        eta = (k * eta0[:, None, None] + s_u[cond][:, None, None] * x[None, :, None]
               + s_v * v_nodes[None, None, :])
        ll = yt[:, None, None] * eta - np.logaddexp(0.0, eta)  # (gaps, u node, v node)
        per_session = np.stack([ll[sess == j].sum(axis=0) for j in np.unique(sess)])
        over_v = special.logsumexp(per_session + v_logw[None, None, :], axis=2)
        total += float(special.logsumexp(over_v.sum(axis=0) + logw))
    return total


def _best_spreads(folds: list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                    npt.NDArray[np.int64]]],
                  by_condition: bool, with_session: bool, nodes: int
                  ) -> tuple[float, FloatArray, float, float]:
    """(k, s_u (3,), s_v, held-out log likelihood) of maximal held-out likelihood for one
    variant (Nelder-Mead on the logs, from two starts: the likelihood has local optima)."""
    n_u = 3 if by_condition else 1

    def unpack(theta: FloatArray) -> tuple[float, FloatArray, float]:
        s_u = np.exp(theta[1:1 + n_u]) * np.ones(3)
        return math.exp(theta[0]), s_u, math.exp(theta[-1]) if with_session else 0.0

    def neg_ll(theta: FloatArray) -> float:
        return -_heldout_ll(folds, *unpack(theta), nodes)

    best: tuple[float, FloatArray] | None = None
    for u0, v0 in ((0.0, -1.0), (-0.5, 0.0)):
        start = np.array([0.0, *[u0 + (0.5 if i else 0.0) for i in range(n_u)],
                          *([v0] if with_session else [])])
        res = optimize.minimize(neg_ll, start, method="Nelder-Mead",
                                options={"xatol": 1e-4, "fatol": 1e-6, "maxiter": 6000})
        if best is None or res.fun < best[0]:
            best = (float(res.fun), np.asarray(res.x, dtype=np.float64))
    assert best is not None
    k, s_u, s_v = unpack(best[1])
    return k, s_u, s_v, -best[0]


def heldout_scale(Z: FloatArray, y: FloatArray, groups: npt.ArrayLike,
                  sessions: npt.ArrayLike | None = None,
                  conditions: npt.ArrayLike | None = None, nodes: int = 41) -> dict[str, Any]:
    """Scale k, participant spreads and session spread (logit) of maximal
    leave-one-participant-out likelihood.

    ``Z`` (n, k) covariates, ``y`` (n,) 0/1, ``groups`` (n,) participants, ``sessions`` (n,)
    their sessions and ``conditions`` (n,) the sessions' driving conditions (either None:
    one session per participant, one condition). Each left-out participant's gaps are scored
    by their marginal likelihood under ``expit(k eta + s_c u + v)``, eta from the fit on the
    other participants, u ~ N(0, 1) shared by the participant's sessions, s_c its spread in
    condition c, v ~ N(0, s_v^2) per session (Gauss-Hermite, ``nodes`` nodes each). Every
    variant of :data:`SPREAD_VARIANTS` that the data allow is scored
    (``heldout_log_likelihood_by_variant``); the values returned are the richest one's.
    """
    g = np.asarray(groups).astype(str)
    sess = np.unique(np.asarray(sessions if sessions is not None else g).astype(str),
                     return_inverse=True)[1].astype(np.int64)
    cond = (np.zeros(len(g), dtype=np.int64) if conditions is None else np.asarray(
        [CONDITIONS.index(str(CONDITION_OF_SCENARIO.get(str(c), c))) for c in
         np.asarray(conditions, dtype=object)], dtype=np.int64))
    folds = []
    for label in np.unique(g):
        tr, te = g != label, g == label
        fit = fit_random_intercept_logit(Z[tr], y[tr], g[tr])
        folds.append((_linear_predictor(fit, Z[te]), y[te], sess[te], cond[te]))
    allowed = {name: v for name, v in SPREAD_VARIANTS.items()
               if (sessions is not None or not v[1]) and (conditions is not None or not v[0])}
    scored = {name: _best_spreads(folds, *v, nodes) for name, v in allowed.items()}
    k, s_u, s_v, ll = scored[list(allowed)[-1]]
    return {"scale": k, "sigma_u": {c: float(s) for c, s in zip(CONDITIONS, s_u, strict=True)},
            "sigma_session": s_v, "heldout_log_likelihood": ll,
            "heldout_log_likelihood_scale_1": _heldout_ll(folds, 1.0, s_u, s_v, nodes),
            "heldout_log_likelihood_by_variant": {n: v[3] for n, v in scored.items()},
            "folds": len(folds), "protocol": "leave one participant out"}


def load_gaps(path: str | Path) -> pd.DataFrame:
    """Read a gaps table (CSV) with the columns of :data:`REQUIRED`."""
    p = Path(path)
    if not p.exists():
        raise InputError("gaps table not found", p)
    df = pd.read_csv(p)
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise InputError(f"gaps table: missing column(s) {', '.join(missing)}", p)
    df = df.dropna(subset=list(REQUIRED))
    df["accepted"] = df["accepted"].astype(str).str.lower().isin(["true", "1"])
    return df


def fit_decision(df: pd.DataFrame) -> dict[str, Any]:
    """Fit the latent model (on the causal wait), its held-out scale and spread, and the
    crossing-delay distribution to a gaps table."""
    Z = np.column_stack([
        covariates(df["av_distance_m"], df["av_speed_mps"], causal_wait_time(df),
                   df["curb_distance_m"], df["cw_distance_m"], df["ped_speed_mps"],
                   df["gaze_ratio"]),
        condition_columns(df["condition"])])
    y = df["accepted"].to_numpy(dtype=np.float64)
    fit = fit_random_intercept_logit(Z, y, df["participant_id"])
    fit["covariates"] = [name for name, _ in COVARIATES]
    fit["n_gaps"] = len(df)
    fit["n_accepted"] = int(y.sum())
    fit["n_participants"] = int(df["participant_id"].nunique())
    fit["wait"] = "causal: pedcli.features.wait.causal_wait_time"
    scale = heldout_scale(Z, y, df["participant_id"], df["session_id"], df["condition"])
    out: dict[str, Any] = {"fit": fit, "heldout_scale": scale}
    if "gap_to_cross_start_s" in df.columns:
        acc = df[df["accepted"] & (df["wait_time_s"] > 0)]["gap_to_cross_start_s"].dropna()
        acc = acc[acc >= 0]
        if len(acc) >= 5:
            shift = float(acc.min())
            out["delay_fit"] = {"shift_s": shift, "mean_excess_s": float(acc.mean() - shift),
                                "n": len(acc),
                                "source": "gap_to_cross_start_s of gaps accepted while waiting"}
    return out


def refit_params(gaps_csv: str | Path, params_path: str | Path,
                 holdout: tuple[str, ...] = ()) -> dict[str, Any]:
    """Refit and rewrite the ``decision.fit`` / ``heldout_scale`` / ``delay_fit`` blocks of a
    params file and the closed-form behaviour fits (:mod:`pedcli.simulate.fit_behaviour`)."""
    p = Path(params_path)
    params = json.loads(p.read_text(encoding="utf-8")) if p.exists() else {}
    gaps = load_gaps(gaps_csv)
    fitted = fit_decision(gaps[~gaps["participant_id"].isin(holdout)])
    dec = params.setdefault("decision", {})
    dec["fit"] = fitted["fit"]
    dec["fit"]["source"] = Path(gaps_csv).name
    dec["fit"]["held_out_participants"] = list(holdout)
    dec["heldout_scale"] = fitted["heldout_scale"]
    if "delay_fit" in fitted:
        dec["delay_fit"] = fitted["delay_fit"]
    task = params.get("task", {})
    spawn = ([float(g) for g in task["spawn_gaps_s"]], float(task["full_speed_mps"][0])) \
        if "spawn_gaps_s" in task and "full_speed_mps" in task else (None, 15.6)
    for path, value in fit_behaviour(gaps[~gaps["participant_id"].isin(holdout)],
                                     *spawn).items():
        set_path(params, path, value)
    p.write_text(json.dumps(params, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    return params


def default_params_path() -> Path:
    return Path(__file__).resolve().parent.parent / "data" / "simulator_params.json"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("gaps_csv", help="a gaps table, e.g. vavi_gaps_p01-p10.csv")
    ap.add_argument("--out", default=str(default_params_path()),
                    help="parameter file to update (default: the packaged one)")
    ap.add_argument("--holdout", default="",
                    help="comma list of participants left out of the fit (kept for checks)")
    args = ap.parse_args(argv)
    holdout = tuple(p for p in args.holdout.split(",") if p)
    params = refit_params(args.gaps_csv, args.out, holdout)
    fit = params["decision"]["fit"]
    print(f"n={fit['n_gaps']} accepted={fit['n_accepted']} sigma_u={fit['sigma_u']:.3f}")
    print("intercept", round(fit["intercept"], 4))
    for name, c in zip(fit["covariates"], fit["coefficients"], strict=True):
        print(f"  {name:20s} {c:+.4f}")
    scale = params["decision"]["heldout_scale"]
    spreads = " ".join(f"{c}={v:.3f}" for c, v in scale["sigma_u"].items())
    print(f"held-out scale k={scale['scale']:.3f} sigma_u {spreads} "
          f"sigma_session={scale['sigma_session']:.3f}")


if __name__ == "__main__":
    main()
