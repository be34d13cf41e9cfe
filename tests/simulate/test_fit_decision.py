"""The latent decision model: the fit on the real VR table and the packaged parameters."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.simulate.decision import LatentModel, load_params
from pedcli.simulate.fit_decision import (
    COVARIATES,
    N_GAP_COVARIATES,
    covariates,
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
    assert fitted["covariates"] == [name for name, _ in COVARIATES] == packaged["covariates"]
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
    assert fit["covariates"][N_GAP_COVARIATES:] == ["defensive", "normal"]
    for cond, j in (("defensive", N_GAP_COVARIATES), ("normal", N_GAP_COVARIATES + 1)):
        m = LatentModel.from_params(params, cond)
        assert m.coefficients == base.coefficients
        assert m.intercept - base.intercept == pytest.approx(k * fit["coefficients"][j])


def test_gaps_met_waiting_have_slopes_of_their_own():
    # the waiting_x_* columns are the feature for a gap met waiting and 0 approaching
    z = covariates([40.0, 40.0], [15.6, 15.6], [0.0, 3.0], [0.8, 0.8], [1.5, 1.5],
                   [0.2, 0.2], [0.5, 0.5])
    names = [name for name, _ in COVARIATES]
    for feat in ("cw_distance_m", "curb_distance_m", "log_expected_gap_s"):
        j, jw = names.index(feat), names.index(f"waiting_x_{feat}")
        assert z[0, jw] == 0.0 and z[1, jw] == z[1, j] == z[0, j]
    # the pedestrian speed enters for a gap met waiting only
    assert z[0, names.index("waiting_x_ped_speed_mps")] == 0.0
    assert z[1, names.index("waiting_x_ped_speed_mps")] == 0.2
    assert z[0, names.index("log_expected_gap_s")] == pytest.approx(np.log(40.0 / 15.6))
    assert z.shape == (2, N_GAP_COVARIATES)


def test_gaze_does_not_enter_the_decision():
    # the gaze slope fitted on p01-p07 was +0.02; the held-out likelihood is higher without
    # the covariate (-174.1 against -175.7), so a simulated decision does not depend on it
    assert "gaze_ratio" not in [name for name, _ in COVARIATES]
    m = LatentModel.from_params(load_params())
    feats = {"wait_time_s": 3.0, "curb_distance_m": 0.4, "cw_distance_m": 0.5,
             "ped_speed_mps": 0.0}
    assert m.p_accept(0.0, 50.0, 15.6, gaze_ratio=0.0, **feats) == \
        m.p_accept(0.0, 50.0, 15.6, gaze_ratio=1.0, **feats)


def test_an_approaching_pedestrians_decision_does_not_depend_on_their_speed():
    # the approach speed slope fitted on p01-p07 was +0.008 per m/s; the held-out likelihood
    # is higher without it (-172.56 against -174.10), so it is not a covariate; a waiting
    # pedestrian's speed still counts
    assert "ped_speed_mps" not in [name for name, _ in COVARIATES]
    m = LatentModel.from_params(load_params())
    feats = {"curb_distance_m": 1.0, "cw_distance_m": 2.0, "gaze_ratio": 0.6}
    assert m.p_accept(0.0, 50.0, 15.6, wait_time_s=0.0, ped_speed_mps=0.2, **feats) == \
        m.p_accept(0.0, 50.0, 15.6, wait_time_s=0.0, ped_speed_mps=2.0, **feats)
    assert m.p_accept(0.0, 50.0, 15.6, wait_time_s=3.0, ped_speed_mps=0.2, **feats) > \
        m.p_accept(0.0, 50.0, 15.6, wait_time_s=3.0, ped_speed_mps=0.0, **feats)


def test_the_packaged_models_waiting_slopes_are_their_own():
    # in the simulator's model a waiting pedestrian's logit moves with the crosswalk distance
    # by k (b_cw + b_waiting_x_cw), an approaching one's by k b_cw; fitted on p01-p07 the two
    # differ in sign (the real decisions are not monotone in the features)
    params = load_params()
    fit, k = params["decision"]["fit"], params["decision"]["heldout_scale"]["scale"]
    names, b = fit["covariates"], fit["coefficients"]
    m = LatentModel.from_params(params)

    def logit_step(wait: float, feat: str, step: float) -> float:
        feats = {"wait_time_s": wait, "curb_distance_m": 0.5, "cw_distance_m": 0.5,
                 "ped_speed_mps": 0.05, "gaze_ratio": 0.6}
        lo = m.p_accept(0.0, 62.4, 15.6, **feats)
        hi = m.p_accept(0.0, 62.4, 15.6, **{**feats, feat: feats[feat] + step})
        return float(np.log(hi / (1 - hi)) - np.log(lo / (1 - lo)))

    for feat, step in (("cw_distance_m", 1.0), ("curb_distance_m", 0.5),
                       ("ped_speed_mps", 0.2)):
        own = b[names.index(f"waiting_x_{feat}")]
        shared = b[names.index(feat)] if feat in names else 0.0  # speed: waiting only
        assert logit_step(0.0, feat, step) == pytest.approx(k * shared * step, abs=1e-6)
        assert logit_step(3.0, feat, step) == pytest.approx(k * (shared + own) * step,
                                                             abs=1e-6)
    cw, cw_w = b[names.index("cw_distance_m")], b[names.index("waiting_x_cw_distance_m")]
    assert cw < 0 < cw + cw_w
    # the expected gap: per unit of the log of the next vehicle's distance at the same speed
    # a waiting pedestrian's logit moves by k (b_eg + b_waiting_x_eg), an approaching one's by
    # k b_eg (the vehicle's speed enters a waiting decision on its own too: below)
    eg, eg_w = b[names.index("log_expected_gap_s")], b[names.index("waiting_x_log_expected_gap_s")]
    feats = {"curb_distance_m": 0.5, "cw_distance_m": 0.5, "ped_speed_mps": 0.05,
             "gaze_ratio": 0.6}
    for wait, slope in ((0.0, eg), (3.0, eg + eg_w)):
        lo = m.p_accept(0.0, 62.4, 15.6, wait_time_s=wait, **feats)
        hi = m.p_accept(0.0, 62.4 * np.e, 15.6, wait_time_s=wait, **feats)
        step = float(np.log(hi / (1 - hi)) - np.log(lo / (1 - lo)))
        assert step == pytest.approx(k * slope, abs=1e-6)
    assert eg > 0 and eg + eg_w > 0


def test_waiting_distances_are_not_extrapolated_beyond_the_fitted_range():
    # a gap met waiting farther than the VR table's waiting gaps reach (2.4 m) is seen at
    # 2.4 m; a gap met approaching keeps its distance (the approach reaches 11 m)
    from pedcli.simulate.fit_decision import WAITING_DISTANCE_CAP_M

    names = [name for name, _ in COVARIATES]
    far = covariates([40.0] * 4, [15.6] * 4, [3.0, 3.0, 0.0, 0.0], [3.0, 2.4, 3.0, 2.4],
                     [3.2, 2.4, 3.2, 2.4], [0.0] * 4, [0.5] * 4)
    assert WAITING_DISTANCE_CAP_M == 2.4
    for feat in ("cw_distance_m", "curb_distance_m"):
        for col in (names.index(feat), names.index(f"waiting_x_{feat}")):
            assert far[0, col] == far[1, col] == 2.4
        assert far[2, names.index(feat)] > far[3, names.index(feat)]
    m = LatentModel.from_params(load_params())
    feats = {"wait_time_s": 3.0, "ped_speed_mps": 0.0, "gaze_ratio": 0.5}
    assert m.p_accept(0.0, 40.0, 15.6, curb_distance_m=0.8, cw_distance_m=3.2, **feats) == \
        m.p_accept(0.0, 40.0, 15.6, curb_distance_m=0.8, cw_distance_m=2.4, **feats)


def test_a_waiting_gaps_next_vehicle_speed_has_a_slope_of_its_own():
    # waiting_x_av_speed_mps: the next vehicle's speed of a gap met waiting, seen within the
    # VR table's waiting range (3.5-16 m/s), 0 approaching. At the same expected gap (2.6 s)
    # a platoon follower held back at 13 m at 5 m/s is a worse gap to a waiting pedestrian
    # than a vehicle at 40.6 m at 15.6 m/s (fitted on p01-p07: +0.39 per m/s); walking up the
    # two are alike
    from pedcli.simulate.fit_decision import WAITING_AV_SPEED_RANGE_MPS

    names = [name for name, _ in COVARIATES]
    j = names.index("waiting_x_av_speed_mps")
    z = covariates([13.0, 13.0, 13.0, 13.0], [5.0, 5.0, 0.0, 18.0], [0.0, 3.0, 3.0, 3.0],
                   [0.5] * 4, [0.5] * 4, [0.0] * 4, [0.5] * 4)
    assert WAITING_AV_SPEED_RANGE_MPS == (3.5, 16.0)
    assert z[0, j] == 0.0 and z[1, j] == 5.0 and z[2, j] == 3.5 and z[3, j] == 16.0
    fit = load_params()["decision"]["fit"]
    assert fit["coefficients"][fit["covariates"].index("waiting_x_av_speed_mps")] > 0
    m = LatentModel.from_params(load_params(), "defensive")
    feats = {"curb_distance_m": 0.3, "cw_distance_m": 0.5, "ped_speed_mps": 0.0,
             "gaze_ratio": 0.5}
    slow, fast = (13.0, 5.0), (13.0 * 15.6 / 5.0, 15.6)
    assert m.p_accept(0.0, *slow, wait_time_s=3.0, **feats) < \
        m.p_accept(0.0, *fast, wait_time_s=3.0, **feats)
    assert m.p_accept(0.0, *slow, wait_time_s=0.0, **feats) == pytest.approx(
        m.p_accept(0.0, *fast, wait_time_s=0.0, **feats), rel=1e-9)
