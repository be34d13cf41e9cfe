"""The gaze process (sensors.GazeProcess) and its fit (fit_behaviour.fit_gaze)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.errors import ParameterError
from pedcli.simulate.decision import load_params
from pedcli.simulate.fit_behaviour import fit_gaze, participant_moments
from pedcli.simulate.sensors import GazeProcess


def _gaze(share: float, edit=None, seed: int = 0) -> GazeProcess:  # type: ignore[no-untyped-def]
    g = copy.deepcopy(load_params()["sensors"]["gaze"])
    if edit is not None:
        edit(g)
    return GazeProcess(np.random.default_rng(seed), share, g)


def _run(gp: GazeProcess, action: str, t_end: float, passed_at: float = 0.06) -> None:
    """Steps of 50 ms in one state; vehicle v1 approaching until ``passed_at``, then v2."""
    for t in np.arange(0.05, t_end, 0.05):
        gp.update(float(t), action, ["v1", "v2"] if t < passed_at else ["v2", "v3"])


def _vehicle_time(gp: GazeProcess, t0: float, t1: float) -> float:
    """Share of [t0, t1] in vehicle fixations."""
    s = np.asarray([*gp.starts, np.inf])
    on = np.clip(np.minimum(s[1:], t1) - np.maximum(s[:-1], t0), 0.0, None)
    veh = np.asarray(gp.kinds) == "vehicle"
    return float(on[veh].sum() / (t1 - t0))


def test_no_vehicle_is_looked_at_before_the_first_one_passes():
    gp = _gaze(0.9)
    _run(gp, "wait", 60.0, passed_at=30.0)
    first = np.asarray(gp.starts) < 29.9
    assert not (np.asarray(gp.kinds)[first] == "vehicle").any()
    assert _vehicle_time(gp, 31.0, 60.0) > 0.7  # afterwards the personal share


def test_a_fixed_share_is_the_same_for_every_participant():
    shares = []
    for personal in (0.2, 0.95):
        gp = _gaze(personal, lambda g: g["vehicle_share_fixed"].update(approach=0.4))
        _run(gp, "approach", 4000.0)
        shares.append(_vehicle_time(gp, 1.0, 4000.0))
    assert shares == pytest.approx([0.4, 0.4], abs=0.03)
    waiting = []
    for personal in (0.3, 0.8):
        gp = _gaze(personal)
        _run(gp, "wait", 4000.0)
        waiting.append(_vehicle_time(gp, 1.0, 4000.0))
    assert waiting == pytest.approx([0.3, 0.8], abs=0.03)


def test_the_fixation_mean_factor_lengthens_the_fixations_of_its_state():
    n = {}
    for f in (1.0, 2.0):
        gp = _gaze(0.5, lambda g, f=f: g["fixation_mean_factor"].update(approach=f))
        _run(gp, "approach", 2000.0)
        n[f] = len(gp.starts)
    assert n[1.0] / n[2.0] == pytest.approx(2.0, rel=0.1)


def test_a_state_needs_its_vehicle_share_exactly_once(tmp_path: Path):
    for edit, found in ((lambda g: g["vehicle_share_fixed"].update(wait=0.5), "both"),
                        (lambda g: g["vehicle_share_factor"].pop("wait"), "neither")):
        params = load_params()
        edit(params["sensors"]["gaze"])
        p = tmp_path / "params.json"
        p.write_text(json.dumps(params))
        with pytest.raises(ParameterError, match=rf"state wait .* found {found}"):
            load_params(p)


def test_participant_moments_recover_the_between_participant_spread():
    rng = np.random.default_rng(3)
    means = rng.normal(0.6, 0.1, 400)
    counts = rng.integers(3, 60, 400)
    x = np.concatenate([rng.normal(m, 0.25, c) for m, c in zip(means, counts, strict=True)])
    who = np.repeat(np.arange(400), counts)
    m, tau = participant_moments(pd.Series(x), pd.Series(who))
    assert m == pytest.approx(0.6, abs=0.015) and tau == pytest.approx(0.1, abs=0.015)
    # the row mean is led by the participants with the most rows, the estimate is not
    heavy = np.where(np.arange(400) == 0, 5000, 3)
    x2 = np.concatenate([rng.normal(0.95 if i == 0 else 0.5, 0.05, c)
                         for i, c in enumerate(heavy)])
    m2, _ = participant_moments(pd.Series(x2), pd.Series(np.repeat(np.arange(400), heavy)))
    assert x2.mean() > 0.8 and m2 == pytest.approx(0.5, abs=0.02)


def test_fit_gaze_reads_the_states_of_the_gaps():
    rows = []
    rng = np.random.default_rng(1)
    for p in range(6):
        share = 0.5 + 0.05 * p
        for s in range(2):
            sid = f"p{p}-s{s}"
            t = 10.0
            rows.append(dict(session_id=sid, participant_id=f"p{p}", crossing_id=1,
                             gap_start_s=t, wait_time_s=0.0, actual_gap_s=3.0,
                             accepted=False, gaze_ratio=0.0))  # the session's first gap
            for k in range(20):  # approach gaps (causal wait 0) then waiting gaps
                t += 3.0
                approach = k % 4 == 0
                wait = 0.0 if approach else 3.0 + 3.0 * (k % 4)
                rows.append(dict(session_id=sid, participant_id=f"p{p}", crossing_id=2 + k // 4,
                                 gap_start_s=t, wait_time_s=wait, actual_gap_s=3.0, accepted=False,
                                 gaze_ratio=0.3 if approach else float(np.clip(
                                     share + rng.normal(0, 0.05), 0, 1))))
            rows[-1]["accepted"] = True
    fit = fit_gaze(pd.DataFrame(rows))
    beta = fit["pedestrian.gaze_vehicle_share_beta"]
    assert isinstance(beta, list)
    a, b = beta
    assert a / (a + b) == pytest.approx(0.625, abs=0.02)
    assert fit["sensors.gaze.vehicle_share_fixed.approach"] == pytest.approx(0.3)
    assert fit["sensors.gaze.before_first_pass_vehicle_share"] == 0.0
