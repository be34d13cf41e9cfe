"""Simulated-moment fits: the root of moment(value) = target is found; targets from the table."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pedcli.errors import ParameterError
from pedcli.simulate import fit_moments as fm
from pedcli.simulate.decision import load_params


def test_fit_one_finds_the_value_whose_moment_is_the_target(monkeypatch):
    # a stand-in study whose accepted share rises with the offset like a logistic curve
    def fake(params: dict, workers: int = 1, measure: bool = True,
             participants: int = fm.FIT_PARTICIPANTS) -> pd.DataFrame:
        off = params["decision"]["calibration"]["offset"]["waiting"]
        n = 1000
        k = round(n / (1.0 + 2.718281828 ** -(off + 1.0)))
        return pd.DataFrame({"accepted": [True] * k + [False] * (n - k)})

    monkeypatch.setattr(fm, "simulated_gaps", fake)
    fit = fm.fit_one(load_params(), fm.WAIT_OFFSET_PATH, fm.accepted_share, 0.25)
    assert fit["value"] == pytest.approx(-1.0 - 1.0986, abs=0.02)  # logit(0.25) - 1
    assert fit["simulated"] == pytest.approx(0.25, abs=0.002)


def _coupled_study(calls: list[int] | None = None):
    """A stand-in study whose two shares each depend on both offsets (as the simulator's
    do: later approaches start when waits end)."""
    def fake(params: dict, workers: int = 1, measure: bool = True,
             participants: int = fm.FIT_PARTICIPANTS) -> pd.DataFrame:
        if calls is not None:
            calls.append(participants)
        off = params["decision"]["calibration"]["offset"]
        a, w = off["approaching"], off["waiting"]
        pa = 1.0 / (1.0 + np.exp(-(a - 1.0 - 0.3 * w)))
        pw = 1.0 / (1.0 + np.exp(-(w - 3.0 + 0.5 * a)))
        n = 20000
        ka, kw = round(n * pa), round(n * pw)
        return pd.DataFrame({"wait_time_s": [0.0] * n + [1.0] * n,
                             "accepted": [True] * ka + [False] * (n - ka)
                             + [True] * kw + [False] * (n - kw)})
    return fake


def test_fit_offsets_solves_both_shares_together_on_the_larger_study(monkeypatch):
    calls: list[int] = []
    monkeypatch.setattr(fm, "simulated_gaps", _coupled_study(calls))
    targets = {fm.APPROACH_OFFSET_PATH: 0.169, fm.WAIT_OFFSET_PATH: 0.207}
    fits = fm.fit_offsets(load_params(), targets)
    a, w = (f["value"] for f in fits)
    # the joint root: logit(0.169) = a - 1 - 0.3 w, logit(0.207) = w - 3 + 0.5 a
    la, lw = np.log(0.169 / 0.831), np.log(0.207 / 0.793)
    w_true = (lw + 3.0 - 0.5 * (la + 1.0)) / (1.0 + 0.15)
    a_true = la + 1.0 + 0.3 * w_true
    assert a == pytest.approx(a_true, abs=0.02) and w == pytest.approx(w_true, abs=0.02)
    assert [f["parameter"] for f in fits] == list(fm.OFFSET_PATHS)
    assert fits[0]["simulated"] == pytest.approx(0.169, abs=0.002)
    assert fits[1]["simulated"] == pytest.approx(0.207, abs=0.002)
    # every study simulated is the offsets' larger one; one study gives both shares
    assert set(calls) == {fm.OFFSET_FIT_PARTICIPANTS} and len(calls) == fits[0]["evaluations"]
    assert all(f["participants"] == fm.OFFSET_FIT_PARTICIPANTS for f in fits)


def test_fit_offsets_refuses_shares_the_offsets_do_not_move(monkeypatch):
    def flat(params: dict, workers: int = 1, measure: bool = True,
             participants: int = fm.FIT_PARTICIPANTS) -> pd.DataFrame:
        return pd.DataFrame({"wait_time_s": [0.0, 1.0], "accepted": [True, False]})

    monkeypatch.setattr(fm, "simulated_gaps", flat)
    with pytest.raises(ParameterError, match="offsets fit"):
        fm.fit_offsets(load_params(), {fm.APPROACH_OFFSET_PATH: 0.169,
                                       fm.WAIT_OFFSET_PATH: 0.207})


def test_fit_offsets_returns_the_best_evaluation_not_the_last(monkeypatch):
    # shares that are not smooth at the tolerance's scale (as one study's are not: one long
    # wait more or less is tens of gaps): a ripple of 0.003 on the coupled curves, under
    # which the Newton-Broyden steps end on a worse point than one they passed
    seen: list[tuple[float, float, float, float]] = []

    def rippled(params: dict, workers: int = 1, measure: bool = True,
                participants: int = fm.FIT_PARTICIPANTS) -> pd.DataFrame:
        off = params["decision"]["calibration"]["offset"]
        a, w = off["approaching"], off["waiting"]
        ripple = 0.003 * np.sin(17.0 * a + 173.0 * w)
        pa = 1.0 / (1.0 + np.exp(-(a - 1.0 - 0.3 * w))) + ripple
        pw = 1.0 / (1.0 + np.exp(-(w - 3.0 + 0.5 * a))) - ripple
        n = 200000
        ka, kw = round(n * pa), round(n * pw)
        seen.append((a, w, ka / n, kw / n))
        return pd.DataFrame({"wait_time_s": [0.0] * n + [1.0] * n,
                             "accepted": [True] * ka + [False] * (n - ka)
                             + [True] * kw + [False] * (n - kw)})

    monkeypatch.setattr(fm, "simulated_gaps", rippled)
    fits = fm.fit_offsets(load_params(), {fm.APPROACH_OFFSET_PATH: 0.169,
                                          fm.WAIT_OFFSET_PATH: 0.207})
    worst = [max(abs(sa - 0.169), abs(sw - 0.207)) for _, _, sa, sw in seen]
    best = int(np.argmin(worst))
    assert best < len(seen) - 1 and worst[best] < worst[-1]  # the last is not the best here
    assert [f["value"] for f in fits] == [seen[best][0], seen[best][1]]
    assert [f["simulated"] for f in fits] == [seen[best][2], seen[best][3]]
    assert fits[0]["evaluations"] == len(seen)


def test_best_evaluation_takes_the_smallest_largest_residual_and_the_latest_tie():
    target = np.array([0.2, 0.3])
    evs = [([0.0, 0.0], [0.25, 0.30]), ([1.0, 1.0], [0.21, 0.31]),
           ([2.0, 2.0], [0.19, 0.29]), ([3.0, 3.0], [0.20, 0.34])]
    assert fm.best_evaluation(evs, target) == evs[2]  # 0.01 / 0.01 ties with 1: latest
    assert fm.best_evaluation(evs[:2], target) == evs[1]


@pytest.mark.shared_data
def test_offsets_only_command_keeps_the_sway_record(monkeypatch, tmp_path, shared_data):
    monkeypatch.setattr(fm, "simulated_gaps", _coupled_study())
    out = tmp_path / "params.json"
    out.write_text(json.dumps(load_params()), encoding="utf-8")
    real = shared_data / "vavi" / "vavi_gaps_p01-p10.csv"
    fm.main([str(real), "--holdout", "p08,p09,p10", "--out", str(out), "--offsets-only"])
    p = json.loads(out.read_text(encoding="utf-8"))
    recs = {r["parameter"]: r for r in p["decision"]["moment_fit"]["fits"]}
    assert set(recs) == {fm.SWAY_PATH, *fm.OFFSET_PATHS}
    assert recs[fm.SWAY_PATH] == {r["parameter"]: r for r in load_params()["decision"][
        "moment_fit"]["fits"]}[fm.SWAY_PATH]
    for path in fm.OFFSET_PATHS:
        assert p["decision"]["calibration"]["offset"][path.split(".")[-1]] == recs[path]["value"]
        assert recs[path]["participants"] == fm.OFFSET_FIT_PARTICIPANTS


def test_packaged_offsets_are_the_recorded_fit_of_the_protocol():
    # the packaged offsets are what the protocol of this module fitted (study size, seed)
    p = load_params()
    recs = {r["parameter"]: r for r in p["decision"]["moment_fit"]["fits"]}
    for path in fm.OFFSET_PATHS:
        rec = recs[path]
        assert p["decision"]["calibration"]["offset"][path.split(".")[-1]] == rec["value"]
        assert rec["participants"] == fm.OFFSET_FIT_PARTICIPANTS
        assert rec["seed"] == fm.FIT_SEED
        assert abs(rec["simulated"] - rec["target"]) < 0.005
    assert p["decision"]["moment_fit"]["held_out_participants"] == ["p08", "p09", "p10"]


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

