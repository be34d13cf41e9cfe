"""Simulated-moment fits: the root of moment(value) = target is found; targets from the table."""

from __future__ import annotations

import pandas as pd
import pytest

from pedcli.simulate import fit_moments as fm
from pedcli.simulate.decision import load_params


def test_fit_one_finds_the_value_whose_moment_is_the_target(monkeypatch):
    # a stand-in study whose accepted share rises with the offset like a logistic curve
    def fake(params: dict, workers: int = 1, measure: bool = True) -> pd.DataFrame:
        off = params["decision"]["calibration"]["offset"]["waiting"]
        n = 1000
        k = round(n / (1.0 + 2.718281828 ** -(off + 1.0)))
        return pd.DataFrame({"accepted": [True] * k + [False] * (n - k)})

    monkeypatch.setattr(fm, "simulated_gaps", fake)
    fit = fm.fit_one(load_params(), fm.WAIT_OFFSET_PATH, fm.accepted_share, 0.25)
    assert fit["value"] == pytest.approx(-1.0 - 1.0986, abs=0.02)  # logit(0.25) - 1
    assert fit["simulated"] == pytest.approx(0.25, abs=0.002)


def test_moments_of_gap_records():
    # still share: rejected waiting gaps only, by the measured (not the true) speed
    gaps = pd.DataFrame({"wait_time_s": [0.0, 2.0, 3.0, 4.0, 5.0],
                         "accepted": [False, False, False, False, True],
                         "ped_speed_mps": [0.0, 0.01, 0.0, 0.03, 0.0],
                         "measured_speed_mps": [0.0, 0.0, 0.02, 0.004, 0.0]})
    assert fm.still_share(gaps) == pytest.approx(2 / 3)
    assert fm.accepted_share(gaps) == 0.2
    assert fm.waiting_share(gaps) == 0.25 and fm.approach_share(gaps) == 0.0


def test_session_records_carry_the_speed_pedcli_measures():
    # a standing pedestrian logged at 1 cm reads exactly 0; the truth never does
    from pedcli.simulate.study import study_specs

    params = load_params()
    spec = study_specs(1, 3)[0]
    gaps = pd.DataFrame(fm._session_gaps((spec, params)))
    waiting = gaps[(gaps["wait_time_s"] > 1.0) & ~gaps["accepted"].astype(bool)]
    assert len(waiting) > 0
    assert (waiting["ped_speed_mps"] > 0).all()
    assert (waiting["measured_speed_mps"] >= 0).all()
    assert (gaps["measured_speed_mps"] == 0).any()
    moving = gaps[gaps["ped_speed_mps"] > 1.0]
    assert (moving["measured_speed_mps"] - moving["ped_speed_mps"]).abs().median() < 0.2

