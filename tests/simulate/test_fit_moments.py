"""Simulated-moment fits: the root of moment(value) = target is found; targets from the table."""

from __future__ import annotations

import pandas as pd
import pytest

from pedcli.simulate import fit_moments as fm
from pedcli.simulate.decision import load_params


def test_fit_one_finds_the_value_whose_moment_is_the_target(monkeypatch):
    # a stand-in study whose accepted share rises with the offset like a logistic curve
    def fake(params: dict, workers: int = 1) -> pd.DataFrame:
        off = params["decision"]["calibration"]["offset"]
        n = 1000
        k = round(n / (1.0 + 2.718281828 ** -(off + 1.0)))
        return pd.DataFrame({"accepted": [True] * k + [False] * (n - k)})

    monkeypatch.setattr(fm, "simulated_gaps", fake)
    fit = fm.fit_one(load_params(), fm.OFFSET_PATH, fm.accepted_share, 0.25)
    assert fit["value"] == pytest.approx(-1.0 - 1.0986, abs=0.02)  # logit(0.25) - 1
    assert fit["simulated"] == pytest.approx(0.25, abs=0.002)


def test_moments_of_gap_records():
    gaps = pd.DataFrame({"wait_time_s": [0.0, 2.0, 3.0, 4.0],
                         "accepted": [False, False, False, True],
                         "ped_speed_mps": [1.5, 0.01, 0.03, 0.2]})
    assert fm.waiting_speed(gaps) == pytest.approx(0.02)
    assert fm.accepted_share(gaps) == 0.25
