"""The latent decision model: the fit on the real VR table and the packaged parameters."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.simulate.decision import LatentModel, load_params
from pedcli.simulate.fit_decision import (
    fit_decision,
    fit_random_intercept_logit,
    heldout_scale,
    load_gaps,
)


def test_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    n, groups = 4000, 20
    g = rng.integers(0, groups, n)
    u = rng.normal(0, 0.8, groups)
    Z = rng.normal(size=(n, 2))
    eta = -0.5 + 1.5 * Z[:, 0] - 1.0 * Z[:, 1] + u[g]
    y = (rng.random(n) < 1 / (1 + np.exp(-eta))).astype(float)
    fit = fit_random_intercept_logit(Z, y, g)
    assert fit["coefficients"] == pytest.approx([1.5, -1.0], abs=0.15)
    assert fit["sigma_u"] == pytest.approx(0.8, abs=0.3)


def _simulated_choices(k: float, sigma_u: float, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    n, groups = 3000, 15
    g = rng.integers(0, groups, n)
    Z = rng.normal(size=(n, 2))
    eta = k * (-0.5 + 1.0 * Z[:, 0] - 0.7 * Z[:, 1]) + rng.normal(0, sigma_u, groups)[g]
    y = (rng.random(n) < 1 / (1 + np.exp(-eta))).astype(float)
    return Z, y, g


def test_heldout_scale_finds_the_scale_and_spread_of_the_data():
    # a well-specified model needs no rescaling: k near 1, s near the true spread
    Z, y, g = _simulated_choices(1.0, 1.0, 1)
    fit = heldout_scale(Z, y, g)
    assert fit["scale"] == pytest.approx(1.0, abs=0.15)
    # without sessions and conditions: one participant spread, no session term
    assert set(fit["sigma_u"].values()) == {fit["sigma_u"]["defensive"]}
    assert fit["sigma_u"]["defensive"] == pytest.approx(1.0, abs=0.45)
    assert fit["sigma_session"] == 0.0
    assert list(fit["heldout_log_likelihood_by_variant"]) == ["participant"]
    assert fit["heldout_log_likelihood"] >= fit["heldout_log_likelihood_scale_1"]
    assert fit["folds"] == 15


def test_heldout_scale_finds_a_session_spread_and_per_condition_spreads():
    # participants in three sessions (one per condition), spread 0.3 / 1.5 / 1.5 by
    # condition, and a session intercept of sd 1.0 on top
    rng = np.random.default_rng(3)
    groups, n_per = 16, 60
    g = np.repeat(np.arange(groups), n_per)
    cond_i = np.tile(np.repeat(np.arange(3), n_per // 3), groups)
    sess = g * 3 + cond_i
    Z = rng.normal(size=(len(g), 1))
    u = rng.normal(size=groups)[g] * np.array([0.3, 1.5, 1.5])[cond_i]
    v = rng.normal(0, 1.0, groups * 3)[sess]
    eta = -0.5 + 1.0 * Z[:, 0] + u + v
    y = (rng.random(len(g)) < 1 / (1 + np.exp(-eta))).astype(float)
    cond = np.array(["defensive", "normal", "aggressive"])[cond_i]
    fit = heldout_scale(Z, y, g, sess, cond, nodes=15)
    lls = fit["heldout_log_likelihood_by_variant"]
    assert lls["participant_session"] > lls["participant"]
    assert fit["sigma_session"] == pytest.approx(1.0, abs=0.4)
    assert fit["sigma_u"]["defensive"] < fit["sigma_u"]["normal"]
    assert fit["sigma_u"]["defensive"] < fit["sigma_u"]["aggressive"]


@pytest.mark.shared_data
def test_packaged_fit_matches_a_refit_of_the_vr_table(shared_data):
    gaps = load_gaps(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    packaged_all = load_params()["decision"]
    packaged = packaged_all["fit"]
    held = packaged["held_out_participants"]
    assert held, "the packaged fit keeps participants out for checks"
    refit = fit_decision(gaps[~gaps["participant_id"].isin(held)])
    fitted = refit["fit"]
    assert refit["heldout_scale"]["scale"] == pytest.approx(
        packaged_all["heldout_scale"]["scale"], abs=0.01)
    # The marginal likelihood is flat in sigma_u near its optimum (a change of 0.005 in sigma_u
    # moves it by 1e-4 nats), so the optimiser's end point varies with scipy's version: the
    # refit must reach the same optimum value and the same fixed effects, sigma_u to 0.02.
    assert fitted["neg_log_marginal_likelihood"] == pytest.approx(
        packaged["neg_log_marginal_likelihood"], abs=1e-3)
    assert fitted["coefficients"] == pytest.approx(packaged["coefficients"], abs=2e-3)
    assert fitted["sigma_u"] == pytest.approx(packaged["sigma_u"], abs=0.02)
    assert fitted["covariates"][0] == "expected_gap_s"
    assert fitted["coefficients"][0] > 0.5  # longer expected gaps are accepted more


def test_p_accept_increases_with_expected_gap():
    m = LatentModel.from_params(load_params())
    base = {"wait_time_s": 3.0, "curb_distance_m": 0.4, "cw_distance_m": 0.5,
            "ped_speed_mps": 0.0, "gaze_ratio": 0.6}
    p = [m.p_accept(0.0, 15.6 * t, 15.6, **base) for t in (2.0, 3.0, 4.0, 5.0, 6.0)]
    assert np.all(np.diff(p) > 0)
    assert p[-1] > p[0] + 0.4


def test_condition_covariates_map_the_tables_scenarios():
    from pedcli.errors import InputError
    from pedcli.simulate.fit_decision import condition_columns

    cols = condition_columns(["scenario1", "scenario2", "scenario3", "defensive", "normal",
                              "aggressive"])
    assert cols.tolist() == [[1, 0], [0, 1], [0, 0], [1, 0], [0, 1], [0, 0]]
    with pytest.raises(InputError, match="scenario9"):
        condition_columns(["scenario1", "scenario9"])


def test_a_sessions_condition_moves_its_intercept_only():
    params = load_params()
    fit = params["decision"]["fit"]
    k = params["decision"]["heldout_scale"]["scale"]
    base = LatentModel.from_params(params, "aggressive")
    for cond, j in (("defensive", 7), ("normal", 8)):
        m = LatentModel.from_params(params, cond)
        assert m.coefficients == base.coefficients
        assert m.intercept - base.intercept == pytest.approx(k * fit["coefficients"][j])
