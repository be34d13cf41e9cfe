"""Aborted attempts (``pedestrian.abort``): a pedestrian who set off steps onto the road,
stands there, steps back to where it set off from and crosses on a later gap.

Checked from the logs (crosswalk frame) at a raised rate, so that a handful of sessions holds
enough of them: the rate, the trajectory, the truth contract (docs/simulator.md, Truth) and
pedcli's features on such a trajectory (the attempt is an incomplete crossing; its gap and
the gaps while standing on the road are rejected, as in the released VR table).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from pedcli.features.stage import extract
from pedcli.features.truth import match_gaps
from pedcli.io.parquet import read_table
from pedcli.simulate.decision import load_params
from pedcli.simulate.study import SessionResult, SessionSpec, simulate_session
from pedcli.tables import GAZE, PEDESTRIANS, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS, VEHICLES
from tests.helpers import run_process
from tests.simulate.conftest import crossing_starts, crosswalk_frame

PROB = 0.25  # raised from the packaged rate (about 1 in 126 crossings)


def _params(prob: float) -> dict[str, Any]:
    p = copy.deepcopy(load_params())
    p["pedestrian"]["abort"]["prob"] = prob
    return p


@pytest.fixture(scope="module")
def raised() -> list[SessionResult]:
    P = _params(PROB)
    return [simulate_session(SessionSpec(p, c, 11), P)
            for p in (1, 2, 3) for c in ("defensive", "normal", "aggressive")]


def _aborts(res: SessionResult) -> list[dict[str, Any]]:
    return list(res.summary["aborts_detail"])


def test_aborts_happen_at_the_configured_rate(raised: list[SessionResult]) -> None:
    """At most one per crossing, each crossing with probability ``prob``: the count over
    54 crossings is within the binomial's central 99.9 %."""
    n_cross = sum(r.summary["crossings"] for r in raised)
    n_abort = sum(r.summary["aborts"] for r in raised)
    assert n_cross == 6 * len(raised)
    lo, hi = stats.binom.ppf([0.0005, 0.9995], n_cross, PROB)
    assert lo <= n_abort <= hi, (n_abort, n_cross)
    for r in raised:
        ks = [a["crossing"] for a in _aborts(r)]
        assert len(ks) == len(set(ks)) == r.summary["aborts"]


def test_without_aborts_a_session_is_what_it_was() -> None:
    """The attempts draw from their own generator: at prob 0 every session is the packaged
    one unless the packaged one aborted (then it differs from the attempt on)."""
    P0 = _params(0.0)
    same = 0
    for p, c in ((1, "normal"), (2, "aggressive"), (4, "defensive")):
        base = simulate_session(SessionSpec(p, c, 11))
        zero = simulate_session(SessionSpec(p, c, 11), P0)
        assert zero.summary["aborts"] == 0
        if base.summary["aborts"] == 0:
            pd.testing.assert_frame_equal(base.log.pedestrians, zero.log.pedestrians)
            pd.testing.assert_frame_equal(base.log.truth_gaps, zero.log.truth_gaps)
            same += 1
    assert same >= 2


def test_an_aborted_attempt_steps_out_and_back(raised: list[SessionResult]) -> None:
    ab = load_params()["pedestrian"]["abort"]
    d_lo, d_hi = ab["depth_range_m"]
    n = 0
    for res in raised:
        p = res.log.pedestrians
        x, y = crosswalk_frame(res, p)
        t = p["t_s"].to_numpy()
        curb = np.abs(y) - res.log.scene.lane_width_m * res.log.scene.lanes / 2
        starts = crossing_starts(res)
        for a in _aborts(res):
            n += 1
            before = (t > a["start_s"] - 0.5) & (t <= a["start_s"])
            during = (t >= a["start_s"]) & (t <= a["end_s"])
            later = starts[starts > a["end_s"]]
            assert len(later)  # then crosses on a later gap
            after = (t >= a["end_s"]) & (t < min(a["end_s"] + 1.0, later.min()))
            side = np.sign(np.median(y[before]))
            assert (curb[before] > 0).all()  # set off from the sidewalk
            depth = -curb[during].min()  # onto the road by the drawn depth
            assert d_lo - 0.02 < depth < d_hi + 0.02
            assert abs(depth - a["depth_m"]) < 0.02
            assert (np.sign(y[during]) == side).all()  # never past the centre line
            assert (curb[after] > 0).all() and (np.sign(y[after]) == side).all()  # back
            assert np.hypot(x[after] - x[before][-1], y[after] - y[before][-1]).max() < 0.6
            # on the road for the dwell (it stands there) and a step each way
            on_road = during & (curb < 0)
            assert t[on_road].max() - t[on_road].min() > a["dwell_s"]
            # completely, to the other side
            far = t > later.min() + 8.0
            assert far.any() and np.sign(np.median(y[far][:20])) == -side
    assert n >= 5


def test_truth_records_the_attempt(raised: list[SessionResult]) -> None:
    """``/truth/action`` cross -> wait -> cross -> wait over the attempt; the gap it set off
    in and the gaps while it stands on the road are rejected (one accepted gap per completed
    crossing, as the released table has)."""
    for res in raised:
        ev = res.log.truth_actions
        g = res.log.truth_gaps
        et, acts = ev["t_s"].to_numpy(), ev["action"].tolist()
        for a in _aborts(res):
            i = int(np.flatnonzero(np.isclose(et, a["start_s"], atol=1e-6))[0])
            assert acts[i:i + 4] == ["cross", "wait", "cross", "wait"]
            assert abs(et[i + 3] - a["end_s"]) < 1e-6
            # gaps from the one it set off in to its return: none accepted
            before = g["gap_start_s"] <= a["start_s"]
            k0 = int(np.flatnonzero(before)[-1]) if before.any() else 0
            span = (g.index >= k0) & (g["gap_start_s"] <= a["end_s"]).to_numpy()
            assert not g.loc[span, "accepted"].any()
            stand = (g["gap_start_s"] > et[i + 1]) & (g["gap_start_s"] < et[i + 2])
            assert (g.loc[stand, "curb_distance_m"] < 0).all()
        assert int(g["accepted"].sum()) == len(crossing_starts(res)) == 6


@pytest.fixture(scope="module")
def through_pedcli(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict, dict]:
    root = tmp_path_factory.mktemp("abort")
    pfile = root / "params.json"
    pfile.write_text(json.dumps(_params(PROB)), encoding="utf-8")
    for args in (("simulate", "--participants", "2", "--seed", "11", "--params", str(pfile),
                  "--out", str(root / "logs"), "--format", "csv", "--quiet"),
                 ("ingest", str(root / "logs"), "--out", str(root / "tracks"), "--quiet")):
        out = run_process(*args)
        assert out.returncode == 0, out.stderr.decode()
    tables = {spec.name: read_table(Path(root / "tracks" / f"{spec.name}.parquet"), spec)
              for spec in (PEDESTRIANS, VEHICLES, GAZE, SESSIONS, TRUTH_ACTIONS, TRUTH_GAPS)}
    summary = json.loads((root / "logs" / "simulation.json").read_text(encoding="utf-8"))
    out_tables, rep = extract(tables)
    return tables, {"out": out_tables, "report": rep}, summary


def test_features_and_truth_agree_on_aborted_attempts(through_pedcli) -> None:
    """pedcli sees each attempt as a crossing that turned back (not written as a crossing),
    finds every truth gap and agrees on every acceptance: the gap the attempt set off in is
    rejected, and the pedestrian standing on the road is waiting there."""
    tables, ex, summary = through_pedcli
    n_abort = summary["totals"]["aborts"]
    assert n_abort >= 2
    rep, out = ex["report"], ex["out"]
    assert rep["totals"]["crossings"] == 6 * len(tables["sessions"])
    assert rep["totals"]["crossings_incomplete"] == n_abort
    truth = tables["truth_gaps"]
    starts = out["gaps"][out["gaps"]["evaluated_at"] == "gap_start"]
    pairs = match_gaps(starts, truth, tolerance_s=0.1)
    assert len(pairs) == len(truth)
    assert (pairs["accepted"] == pairs["truth_accepted"]).all()
    # labels: the steps out and back are short and slow (``speed_mps`` 0.6), partly below
    # the labeller's 0.3 m/s wait threshold, so at this raised rate (about one crossing in
    # four) the agreement is a little below the 0.95 of a study without attempts; standing
    # on the road is waiting for both
    assert rep["truth_check"]["labels"]["agreement"] >= 0.93
    acts, tr = out["actions"], tables["truth_actions"]
    stand = 0
    for sess in summary["sessions"]:
        a = acts[acts["session_id"] == sess["session_id"]]
        e = tr[tr["session_id"] == sess["session_id"]].sort_values("t_s")
        et = e["t_s"].to_numpy()
        for ab in sess["aborts_detail"]:
            i = int(np.flatnonzero(np.isclose(et, ab["start_s"], atol=1e-6))[0])
            t1, t2 = et[i + 1] + 0.5, et[i + 2]  # standing on the road (after settling)
            lab = a.loc[(a["t_s"] > t1) & (a["t_s"] < t2), "action"]
            assert (lab == "wait").mean() >= 0.9
            stand += len(lab)
    assert stand > 100
    # the gaps evaluated on the road (standing there): found, rejected by both, and
    # pedcli measures the pedestrian on the road too
    road = truth[truth["curb_distance_m"] < 0]
    assert len(road) >= 1
    on_road = pairs.merge(road[["session_id", "pedestrian_id", "gap_start_s",
                                "wait_time_s"]].rename(columns={"gap_start_s": "truth_start_s",
                                                                "wait_time_s": "truth_wait_s"}),
                          on=["session_id", "pedestrian_id", "truth_start_s"])
    assert len(on_road) == len(road)
    assert not on_road["accepted"].any() and not on_road["truth_accepted"].any()
    mine = on_road.merge(starts[["session_id", "pedestrian_id", "gap_start_s",
                                 "curb_distance_m", "wait_time_s"]],
                         on=["session_id", "pedestrian_id", "gap_start_s"])
    assert len(mine) == len(road)
    assert (mine["curb_distance_m"] < 0).all()
    assert (mine["wait_time_s"] - mine["truth_wait_s"]).abs().max() < 0.5
