"""Fit the simulator's behaviour parameters to a real VR gaps table (closed-form fits).

Each parameter is read off the real table's gaps at their start (the fitted participants
only; the caller leaves the held-out ones out):

- ``task.ball_distance_m``: where an approach starts. The first gap of each crossing after a
  session's first one is the first vehicle pass after the set-off (its next vehicle is a
  full spawn gap behind in 104 of the 105 p01-p07 crossings); where the pedestrian has barely
  set off by then (speed below :data:`SETTING_OFF_MPS`) its distance along the kerb is the
  ball box's. Median.
- ``pedestrian.approach_drift_m``: over how long a stretch before the wait point an
  approaching pedestrian moves in from their walking line to their waiting distance from the
  kerb. The kerb distance of the approach rows (causal wait 0, the session's first crossing
  left out: it starts elsewhere) is modelled as c_wait + (c_box - c_wait) min(a / L, 1) at a
  distance a along the kerb, with c_box the mean kerb distance of the approach starts not yet
  under way (the ball box) and c_wait that of the gaps met while waiting; L is the least-squares
  value on a :data:`DRIFT_GRID_M` grid.
- ``pedestrian.wait_x_lognormal_m``: the wait point's distance along the kerb from the
  crosswalk, lognormal (maximum likelihood: median = exp(mean log x), log-sd = sd log x)
  over the gaps met while waiting (causal wait > 0).

- ``pedestrian.waiting.creep_prob`` and ``creep_speed_range_mps``: a pedestrian who has
  decided on the coming gap may set off towards the kerb before it opens (a rolling start).
  The movers are the accepted waiting gaps faster than the 90th percentile of the rejected
  waiting gaps (standing still); ``creep_prob`` is their share, the speed range their 10th
  to 90th percentile, the latter capped at :data:`CREEP_MAX_MPS`: pedcli's labels count a
  pedestrian faster than their standing threshold as leaving wait (the released table's
  labels do not), and the simulator's truth must stay what pedcli can measure.
- ``pedestrian.gaze_vehicle_share_beta`` and ``sensors.gaze`` (``gaze_ratio``: the share of
  the last second looking at vehicles): the personal share while waiting is Beta, its mean
  and between-participant sd those of the rejected waiting gaps by participant (method of
  moments, :func:`participant_moments`: the between variance is the variance of the
  participants' means less their sampling variance; the mean weights each participant by
  the inverse of both), not the mean over rows, which the participants with the most
  rejected gaps decide; ``vehicle_share_factor.wait_decided`` (waiting, the coming gap
  decided on) is the same estimate of the accepted waiting gaps over it. Approaching
  (``vehicle_share_fixed``, approach and the pause at the ball box, ``walkaway``) the share
  is the mean over the approach gaps and approach starts, the same for everyone (their
  between-participant sd is about 0); ``before_first_pass_vehicle_share`` is the mean of
  each session's first gap, met before any vehicle has passed the pedestrian.

- ``task.spawn_gap_probs``: how often each spawn gap (3 s, 5 s) follows a vehicle. The
  paper gives the two values, not their odds. The first gap of every crossing is met on the
  sidewalk, where no vehicle reacts, at a vehicle pass (the first after the set-off from the
  ball box), before any decision: its next vehicle is one spawn gap
  behind at full speed, spawn gap x the fitted full speed (within
  :data:`SPACING_TOLERANCE_M`). The share of each spacing among those rows.

- ``pedestrian.approach_accel_mps2`` (a), ``approach_decel_mps2`` (b) and
  ``approach_kerb_speed_mps`` (v_k): how an approaching pedestrian speeds up from the ball
  box and slows down to the wait point. The approach rows (causal wait 0, after a session's
  first crossing) at a distance a along the kerb; the released speed is the authors' centred
  1 s estimate, which equals the instantaneous speed under a constant acceleration; least
  squares of it against min(sqrt(2 a (a_box - a)), v_c, max(v_k, sqrt(2 b (a - a_w)))) with
  a_box the fitted ball box distance and a_w the median wait point (``wait_x_lognormal_m``);
  the cruise speed v_c is fitted too but not used: the simulator solves each leg's cruise
  from its mean speed (:func:`fit_approach_profile`).

The distance along the kerb of a row is sqrt(cw^2 - curb^2): the table's ``cw_distance_m``
is the distance to the crosswalk's kerb point (``pedcli.features.geometry.cw_distance``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from pedcli.features.guards import GuardThresholds
from pedcli.features.wait import causal_wait_time

#: Below this speed (m/s) a pedestrian at the approach start has not yet set off.
SETTING_OFF_MPS = 0.5
#: Fastest rolling start while still waiting (m/s): the labels' standing threshold.
CREEP_MAX_MPS = GuardThresholds().wait_speed_mps
#: Largest a + b of the Beta distribution of the personal vehicle share while waiting (the
#: schema's bound): no between-participant spread left gives this concentration.
GAZE_MAX_CONCENTRATION = 1e4
#: Smallest distance along the kerb used in the log (m): the table rounds to centimetres.
MIN_ALONG_M = 0.01
#: Candidate drift lengths (m) for :func:`fit_approach_drift`: 0.5 m to 12 m in 0.05 m steps.
DRIFT_GRID_M = np.round(np.arange(0.5, 12.0001, 0.05), 2)
#: A first gap's next vehicle is at a spawn spacing when within this of spawn gap x full
#: speed (m); the real table's first gaps cluster at 44-50 and 74-81 m.
SPACING_TOLERANCE_M = 3.5
#: Approach rows up to this far beyond the ball box along the kerb (m) enter the approach
#: profile fit (the table's positions scatter around the box).
APPROACH_BEYOND_BOX_M = 0.5


def along_kerb_m(df: pd.DataFrame) -> pd.Series:
    """Distance (m) along the kerb from the crosswalk centre line, per row."""
    cw, curb = df["cw_distance_m"], df["curb_distance_m"]
    return pd.Series(np.sqrt(np.maximum(cw * cw - curb * curb, 0.0)), index=df.index)


def approach_starts(df: pd.DataFrame) -> pd.DataFrame:
    """Rows evaluated at an approach start: the first gap of a crossing after the session's
    first crossing, met while approaching (causal wait 0)."""
    wait = causal_wait_time(df)
    first = ~df.duplicated(["session_id", "crossing_id"])
    later = df["crossing_id"] > df.groupby("session_id")["crossing_id"].transform("min")
    return df[first & later & (wait == 0)]


def fit_ball_distance(df: pd.DataFrame) -> float:
    """Median distance along the kerb (m) of the approach starts not yet under way."""
    starts = approach_starts(df)
    still = starts[starts["ped_speed_mps"] < SETTING_OFF_MPS]
    if still.empty:
        raise ValueError("no approach starts below the setting-off speed in the table")
    return float(np.median(along_kerb_m(still)))


def fit_approach_drift(df: pd.DataFrame) -> float:
    """Least-squares drift length (m) of the approach rows' kerb distance (see module)."""
    wait = causal_wait_time(df)
    first = df["crossing_id"] == df.groupby("session_id")["crossing_id"].transform("min")
    rows = df[(wait == 0) & ~first]
    starts = approach_starts(df)
    box = starts[starts["ped_speed_mps"] < SETTING_OFF_MPS]["curb_distance_m"]
    waiting = df.loc[wait > 0, "curb_distance_m"]
    if rows.empty or box.empty or waiting.empty:
        raise ValueError("approach drift: no approach, ball box or waiting gaps in the table")
    c_box, c_wait = float(box.mean()), float(waiting.mean())
    a = along_kerb_m(rows).to_numpy(dtype=np.float64)
    curb = rows["curb_distance_m"].to_numpy(dtype=np.float64)
    pred = c_wait + (c_box - c_wait) * np.minimum(a[None, :] / DRIFT_GRID_M[:, None], 1.0)
    sse = ((curb[None, :] - pred) ** 2).sum(axis=1)
    return float(DRIFT_GRID_M[int(np.argmin(sse))])


def fit_wait_x(df: pd.DataFrame) -> tuple[float, float]:
    """Lognormal (median m, log-sd) of the distance along the kerb of the waiting gaps."""
    waiting = df[causal_wait_time(df) > 0]
    if len(waiting) < 2:
        raise ValueError("fewer than two gaps met while waiting in the table")
    logx = np.log(np.maximum(along_kerb_m(waiting).to_numpy(dtype=np.float64), MIN_ALONG_M))
    return float(np.exp(logx.mean())), float(logx.std(ddof=1))


def fit_creep(df: pd.DataFrame) -> dict[str, float | list[float]]:
    """Share of rolling starts among the accepted waiting gaps and their speed range."""
    waiting = df[causal_wait_time(df) > 0]
    still = float(waiting.loc[~waiting["accepted"], "ped_speed_mps"].quantile(0.9))
    acc = waiting.loc[waiting["accepted"], "ped_speed_mps"]
    movers = acc[acc > still]
    if len(movers) < 2:
        raise ValueError("fewer than two rolling starts in the table")
    return {"pedestrian.waiting.creep_prob": float(len(movers) / len(acc)),
            "pedestrian.waiting.creep_speed_range_mps": [
                float(movers.quantile(0.1)), min(float(movers.quantile(0.9)), CREEP_MAX_MPS)]}


def participant_moments(values: pd.Series, participants: pd.Series) -> tuple[float, float]:
    """Mean and between-participant sd of a per-participant quantity observed with noise:
    tau^2 = the variance of the participants' means less the mean of their sampling variance
    (within variance / count; at least 0), mean = their means weighted by 1 / (tau^2 + that
    sampling variance)."""
    d = pd.DataFrame({"x": values.to_numpy(dtype=np.float64), "p": participants.to_numpy()})
    grouped = d.groupby("p")["x"]
    means, counts = grouped.mean(), grouped.count()
    if len(means) < 2 or len(d) <= len(means):
        raise ValueError("gaze: fewer than two participants with repeated gaps in a state")
    within = float(((d["x"] - grouped.transform("mean")) ** 2).sum() / (len(d) - len(means)))
    sampling = within / counts
    tau2 = max(float(means.var(ddof=1) - sampling.mean()), 0.0)
    w = 1.0 / (tau2 + sampling)
    return float((w * means).sum() / w.sum()), tau2 ** 0.5


def fit_gaze(df: pd.DataFrame) -> dict[str, float | list[float]]:
    """Beta parameters of the waiting vehicle share and the gaze states' shares (module)."""
    wait = causal_wait_time(df) > 0
    first = df.index.isin(df.sort_values("gap_start_s", kind="stable")
                          .drop_duplicates("session_id").index)
    gaze, who = df["gaze_ratio"], df["participant_id"]
    rejected, decided = wait & ~df["accepted"], wait & df["accepted"]
    walking = ~wait & ~first
    if not (walking.any() and first.any()):
        raise ValueError("gaze: no approach gaps in the table")
    m, tau = participant_moments(gaze[rejected], who[rejected])
    m_decided, _ = participant_moments(gaze[decided], who[decided])
    if not 0.0 < m < 1.0:
        raise ValueError(f"gaze: the mean waiting share {m:.3f} is not inside (0, 1)")
    kappa = min(m * (1.0 - m) / tau ** 2 - 1.0, GAZE_MAX_CONCENTRATION) if tau > 0 \
        else GAZE_MAX_CONCENTRATION
    share = float(gaze[walking].mean())
    return {
        "pedestrian.gaze_vehicle_share_beta": [kappa * m, kappa * (1.0 - m)],
        "sensors.gaze.vehicle_share_factor.wait_decided": m_decided / m,
        "sensors.gaze.vehicle_share_fixed.approach": share,
        "sensors.gaze.vehicle_share_fixed.walkaway": share,
        "sensors.gaze.before_first_pass_vehicle_share": float(gaze[first].mean()),
    }


def approach_profile_speed(a: np.ndarray, accel: float, decel: float, kerb_speed: float,
                           cruise: float, ball_m: float, wait_point_m: float) -> np.ndarray:
    """Speed (m/s) at distance ``a`` along the kerb on the approach profile: from rest at the
    ball box (``ball_m``) up at ``accel`` to ``cruise``, then down at ``decel`` to
    ``kerb_speed`` at the wait point (``wait_point_m``)."""
    up = np.sqrt(2.0 * accel * np.maximum(ball_m - a, 0.0))
    down = np.maximum(kerb_speed, np.sqrt(2.0 * decel * np.maximum(a - wait_point_m, 0.0)))
    return np.minimum(np.minimum(up, down), cruise)


def fit_approach_profile(df: pd.DataFrame, ball_m: float, wait_point_m: float
                         ) -> dict[str, float]:
    """Start acceleration, arrival deceleration and kerb speed of the approach, least squares
    (see module); also the cruise speed and the profile's mean speed (not parameters: the
    simulator solves each leg's cruise speed from its mean speed)."""
    wait = causal_wait_time(df)
    first = df["crossing_id"] == df.groupby("session_id")["crossing_id"].transform("min")
    rows = df[(wait == 0) & ~first]
    a = along_kerb_m(rows).to_numpy(dtype=np.float64)
    keep = a < ball_m + APPROACH_BEYOND_BOX_M
    a, v = a[keep], rows["ped_speed_mps"].to_numpy(dtype=np.float64)[keep]
    if len(a) < 8:
        raise ValueError("approach profile: fewer than eight approach rows in the table")

    def resid(p: np.ndarray) -> np.ndarray:
        return approach_profile_speed(a, p[0], p[1], p[2], p[3], ball_m, wait_point_m) - v

    best = None
    for x0 in ([1.0, 1.0, 0.5, 2.0], [0.3, 0.8, 0.3, 2.2], [2.0, 2.0, 0.8, 1.8],
               [0.5, 3.0, 0.5, 2.1]):  # the kinks make the cost multimodal
        fit = least_squares(resid, x0, bounds=([0.02, 0.05, 0.0, 0.5], [10.0, 10.0, 2.0, 3.5]))
        if best is None or fit.cost < best.cost:
            best = fit
    assert best is not None
    accel, decel, kerb, cruise = (float(x) for x in best.x)
    grid = np.linspace(ball_m, wait_point_m, 20001)
    speed = np.maximum(approach_profile_speed(grid, accel, decel, kerb, cruise, ball_m,
                                              wait_point_m), 1e-3)
    seconds = float(np.sum(np.abs(np.diff(grid)) / (0.5 * (speed[1:] + speed[:-1]))))
    return {"approach_accel_mps2": accel, "approach_decel_mps2": decel,
            "approach_kerb_speed_mps": kerb, "cruise_mps": cruise,
            "mean_speed_mps": (ball_m - wait_point_m) / seconds,
            "rms_mps": float(np.sqrt(np.mean(best.fun ** 2))), "n": float(len(a))}


def fit_spawn_probs(df: pd.DataFrame, spawn_gaps_s: list[float],
                    full_speed_mps: float) -> list[float]:
    """Share of each spawn gap among the first gaps of the crossings (see module)."""
    first = df.sort_values(["session_id", "crossing_id", "gap_start_s"]).drop_duplicates(
        ["session_id", "crossing_id"])
    d = first["av_distance_m"].to_numpy(dtype=np.float64)
    counts = np.asarray([(np.abs(d - g * full_speed_mps) <= SPACING_TOLERANCE_M).sum()
                         for g in spawn_gaps_s], dtype=np.float64)
    if counts.sum() < 1:
        raise ValueError("no first gap of a crossing at a spawn spacing in the table")
    return [float(c) for c in counts / counts.sum()]


def fit_behaviour(df: pd.DataFrame, spawn_gaps_s: list[float] | None = None,
                  full_speed_mps: float = 15.6) -> dict[str, Any]:
    """The closed-form behaviour fits of a gaps table, by parameter path (the spawn gap
    odds for ``spawn_gaps_s`` at ``full_speed_mps`` when given)."""
    median, sigma = fit_wait_x(df)
    fit = fit_approach_profile(df, fit_ball_distance(df), median)
    out: dict[str, Any] = {
        "task.ball_distance_m": fit_ball_distance(df),
        "pedestrian.approach_drift_m": fit_approach_drift(df),
        "pedestrian.wait_x_lognormal_m": [median, sigma], **fit_creep(df), **fit_gaze(df),
        **{f"pedestrian.{k}": round(fit[k], 3) for k in (
            "approach_accel_mps2", "approach_decel_mps2", "approach_kerb_speed_mps")}}
    if spawn_gaps_s is not None:
        out["task.spawn_gap_probs"] = fit_spawn_probs(df, spawn_gaps_s, full_speed_mps)
    return out


def set_path(params: dict[str, Any], path: str, value: Any) -> None:
    """Set ``params[a][b]...`` for the dotted ``path`` (the blocks must exist)."""
    *blocks, key = path.split(".")
    node = params
    for b in blocks:
        node = node[b]
    node[key] = value
