"""The latent gap-acceptance model that drives the simulated pedestrians' decisions.

At every evaluated gap start the pedestrian accepts with probability

    p = expit(offset + k * (b0 + b . z(features, condition)) + s_c * u_i + v_is)

where ``b0, b`` are the random-intercept logistic regression fitted to the real VR gaps on
the causal wait time (:mod:`pedcli.simulate.fit_decision`, covariates
:data:`~pedcli.simulate.fit_decision.COVARIATES`, the log of the expected time gap
av_distance/av_speed first; a gap met waiting has slopes of its own for the crosswalk and
kerb distance and the log expected gap, and the pedestrian speed counts for it alone; the
gaze ratio does not enter),
and the scale ``k``, the participant intercept's sd
in each driving condition ``s_c`` (``u_i ~ N(0, 1)``, shared by the participant's
sessions) and the sd of the session intercept (``v_is ~ N(0, s_v^2)``, drawn anew for each
session) are those of maximal held-out (leave-one-participant-out) likelihood
(``decision.heldout_scale``).
``offset`` (a base rate, ``decision.calibration``, one for gaps met waiting and one for gaps
met approaching) moves the threshold; beyond
``impatience_after_s`` of waiting the logit rises by ``impatience_per_s`` per second.

Accepted gaps are crossed after a delay t_cross (shifted exponential fitted to the real
table), cut so that the crossing starts before the next vehicle can reach the pedestrian.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pedcli.errors import ParameterError
from pedcli.io.files import read_text
from pedcli.simulate.fit_decision import N_GAP_COVARIATES, condition_columns, covariates
from pedcli.simulate.params_schema import problem

PARAMS_RESOURCE = "simulator_params.json"


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number JSON allows")


def load_params(path: str | Path | None = None) -> dict[str, Any]:
    """The simulator parameter file (the packaged one when ``path`` is None), checked
    against :data:`pedcli.simulate.params_schema.SCHEMA` (types and ranges): a bad value
    raises ParameterError naming the file and the key."""
    try:
        if path is None:
            text = resources.files("pedcli").joinpath("data", PARAMS_RESOURCE).read_text("utf-8")
        else:
            text = read_text(path)  # not a pipe or device; a leading BOM dropped
        params = json.loads(text, parse_constant=_no_constant)
    except (OSError, ValueError) as exc:  # ValueError: not UTF-8, not JSON, NaN / Infinity
        raise ParameterError(f"cannot read simulator parameters: {exc}",
                             path or PARAMS_RESOURCE) from exc
    found = problem(params)
    if found is not None:
        raise ParameterError(f"simulator parameters: {found}", path or PARAMS_RESOURCE)
    return dict(params)


@dataclass(frozen=True)
class LatentModel:
    """Fixed effects (logit scale, already multiplied by the scale k), the base-rate offsets
    of gaps met waiting and approaching, the sd of the
    participant intercept in this session's condition and the session intercept's sd (a
    participant's acceptance also varies between their sessions)."""

    intercept: float
    coefficients: tuple[float, ...]
    offset_waiting: float
    offset_approaching: float
    intercept_sd: float
    session_sd: float
    delay_shift_s: float
    delay_mean_excess_s: float
    delay_margin_s: float
    impatience_after_s: float = 1e9
    impatience_per_s: float = 0.0

    @classmethod
    def from_params(cls, params: dict[str, Any], condition: str = "aggressive") -> LatentModel:
        """The model of one session in driving ``condition``: its condition covariates are
        constant, so their effect is folded into the intercept."""
        dec = params["decision"]
        fit = dec["fit"]
        cal = dec["calibration"]
        k = float(dec["heldout_scale"]["scale"])
        delay = dec["delay_fit"]
        coefs = [float(c) for c in fit["coefficients"]]
        session_eta = float(np.dot(coefs[N_GAP_COVARIATES:], condition_columns([condition])[0]))
        return cls(
            intercept=k * (float(fit["intercept"]) + session_eta),
            offset_waiting=float(cal["offset"]["waiting"]),
            offset_approaching=float(cal["offset"]["approaching"]),
            coefficients=tuple(k * c for c in coefs[:N_GAP_COVARIATES]),
            intercept_sd=float(dec["heldout_scale"]["sigma_u"][condition]),
            session_sd=float(dec["heldout_scale"]["sigma_session"]),
            delay_shift_s=float(delay["shift_s"]),
            delay_mean_excess_s=float(delay["mean_excess_s"]),
            delay_margin_s=float(cal["delay_margin_s"]),
            impatience_after_s=float(cal["impatience_after_s"]),
            impatience_per_s=float(cal["impatience_per_s"]),
        )

    def p_accept(self, participant_intercept: float, av_distance_m: float,
                 av_speed_mps: float, wait_time_s: float, curb_distance_m: float,
                 cw_distance_m: float, ped_speed_mps: float, gaze_ratio: float) -> float:
        """Probability of accepting one gap (features in Table II units)."""
        z = covariates([av_distance_m], [av_speed_mps], [wait_time_s], [curb_distance_m],
                       [cw_distance_m], [ped_speed_mps], [gaze_ratio])[0]
        offset = self.offset_waiting if wait_time_s > 0 else self.offset_approaching
        eta = offset + self.intercept + participant_intercept + float(np.dot(self.coefficients, z))
        eta += self.impatience_per_s * max(0.0, wait_time_s - self.impatience_after_s)
        return 1.0 / (1.0 + math.exp(-eta)) if eta > -700 else 0.0

    def delay(self, rng: np.random.Generator, max_delay_s: float) -> float:
        """Crossing delay (s) after accepting, at most ``max_delay_s - margin`` (>= 0)."""
        d = self.delay_shift_s + float(rng.exponential(self.delay_mean_excess_s))
        return float(min(d, max(0.0, max_delay_s - self.delay_margin_s)))
