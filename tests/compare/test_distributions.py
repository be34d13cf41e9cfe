"""KL, KS and Wasserstein against analytic values for known distributions on the same bins."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from pedcli.compare import distributions as dist
from pedcli.compare.references import GapCdfReference, parse_reference
from pedcli.errors import ParameterError


def model_ref(family: str, **params: float) -> GapCdfReference:
    raw = {"format": "pedcli-reference/1", "name": f"test-{family}", "kind": "gap_cdf",
           "citation": "test", "obtained": "parametric", "source": "test", "units": "s",
           "measure": "test", "measure_definition": "test", "test_fixture": True,
           "model": {"family": family, **params}}
    ref = parse_reference(raw, "test.yaml")
    assert isinstance(ref, GapCdfReference)
    return ref


def exp_bin_probs(mean_s: float, edges: np.ndarray) -> np.ndarray:
    """Closed-form bin masses of Exp(mean) with open outer bins."""
    surv = np.exp(-edges / mean_s)
    surv[0], surv[-1] = 1.0, 0.0
    return surv[:-1] - surv[1:]


def quantile_sample(frozen, n: int) -> np.ndarray:
    """A deterministic 'sample': the distribution's quantiles at (k - 0.5)/n."""
    return frozen.ppf((np.arange(n) + 0.5) / n)


def test_kl_binned_exponentials_matches_closed_form():
    b = dist.Binning(0.5, 20.0, epsilon=0.0)
    p, q = exp_bin_probs(3.0, b.edges_s), exp_bin_probs(4.0, b.edges_s)
    expected = float(np.sum(p * np.log(p / q)))
    p_ref, q_ref = model_ref("exponential", mean_s=3.0), model_ref("exponential", mean_s=4.0)
    got_p = dist.cdf_bin_probabilities(p_ref.cdf, b)
    got_q = dist.cdf_bin_probabilities(q_ref.cdf, b)
    np.testing.assert_allclose(got_p, p, atol=1e-12)
    assert dist.kl_divergence(got_p, got_q, 0.0) == pytest.approx(expected, rel=1e-10)
    # the documented smoothing changes it by far less than the value
    assert dist.kl_divergence(got_p, got_q, 1e-6) == pytest.approx(expected, abs=1e-4)
    assert expected > 0.03  # a real difference, not a trivially small number


def test_kl_fine_bins_approach_continuous_kl():
    # KL(Exp(l1) || Exp(l2)) = log(l1/l2) + l2/l1 - 1, l = 1/mean
    l1, l2 = 1 / 3.0, 1 / 4.0
    expected = math.log(l1 / l2) + l2 / l1 - 1
    b = dist.Binning(0.01, 100.0, epsilon=0.0)
    p = dist.cdf_bin_probabilities(model_ref("exponential", mean_s=3.0).cdf, b)
    q = dist.cdf_bin_probabilities(model_ref("exponential", mean_s=4.0).cdf, b)
    assert dist.kl_divergence(p, q, 0.0) == pytest.approx(expected, abs=1e-4)


def test_kl_normals_fine_bins():
    m1, s1, m2, s2 = 6.0, 1.0, 7.0, 1.5
    expected = math.log(s2 / s1) + (s1**2 + (m1 - m2) ** 2) / (2 * s2**2) - 0.5
    b = dist.Binning(0.01, 20.0, epsilon=0.0)
    p = dist.cdf_bin_probabilities(model_ref("normal", mean_s=m1, sd_s=s1).cdf, b)
    q = dist.cdf_bin_probabilities(model_ref("normal", mean_s=m2, sd_s=s2).cdf, b)
    assert dist.kl_divergence(p, q, 0.0) == pytest.approx(expected, abs=1e-4)


def test_kl_of_large_sample_matches_binned_value():
    b = dist.Binning(0.5, 20.0)
    rng = np.random.default_rng(3)
    x = rng.exponential(3.0, 20_000)
    q = exp_bin_probs(4.0, b.edges_s)
    p = exp_bin_probs(3.0, b.edges_s)
    expected = float(np.sum(p * np.log(p / q)))
    got = dist.kl_divergence(dist.sample_bin_probabilities(x, b), q, b.epsilon)
    assert got == pytest.approx(expected, abs=0.01)


def test_kl_identical_is_zero_and_direction_matters():
    b = dist.Binning(0.5, 20.0)
    p, q = exp_bin_probs(2.0, b.edges_s), exp_bin_probs(5.0, b.edges_s)
    assert dist.kl_divergence(p, p, b.epsilon) == pytest.approx(0.0, abs=1e-12)
    assert dist.kl_divergence(p, q) != pytest.approx(dist.kl_divergence(q, p), rel=0.05)


def test_kl_empty_reference_bin_is_finite_only_with_smoothing():
    p = np.array([0.5, 0.5, 0.0])
    q = np.array([1.0, 0.0, 0.0])
    assert math.isinf(dist.kl_divergence(p, q, 0.0))
    got = dist.kl_divergence(p, q, 1e-6)
    # 0.5 log(0.5/1) + 0.5 log(0.5/1e-6), up to the renormalisation
    assert got == pytest.approx(0.5 * math.log(0.5) + 0.5 * math.log(0.5 / 1e-6), rel=1e-4)


def test_outer_bins_are_open():
    b = dist.Binning(1.0, 4.0)
    probs = dist.sample_bin_probabilities(np.array([0.0, 0.5, 3.5, 4.0, 50.0]), b)
    np.testing.assert_allclose(probs, [0.4, 0.0, 0.0, 0.6])
    q = dist.cdf_bin_probabilities(model_ref("normal", mean_s=0.0, sd_s=1.0).cdf, b)
    assert q.sum() == pytest.approx(1.0)


def test_ks_normals_against_analytic_sup():
    # sup_x |Phi(x - 5) - Phi(x - 6)| = 2 Phi(0.5) - 1 at x = 5.5
    expected = 2 * stats.norm.cdf(0.5) - 1
    x = quantile_sample(stats.norm(5.0, 1.0), 5000)
    stat, pvalue = dist.ks_test(x, model_ref("normal", mean_s=6.0, sd_s=1.0).cdf)
    assert stat == pytest.approx(expected, abs=1e-3)
    assert pvalue < 1e-6
    same, p_same = dist.ks_test(x, model_ref("normal", mean_s=5.0, sd_s=1.0).cdf)
    assert same < 1e-3 and p_same > 0.99


def test_ks_exponentials_random_sample():
    # sup |exp(-x/4) - exp(-x/3)| at x* = ln(l1/l2)/(l1 - l2)
    l1, l2 = 1 / 3, 1 / 4
    xs = math.log(l1 / l2) / (l1 - l2)
    expected = math.exp(-l2 * xs) - math.exp(-l1 * xs)
    x = np.random.default_rng(5).exponential(3.0, 20_000)
    stat, _ = dist.ks_test(x, model_ref("exponential", mean_s=4.0).cdf)
    assert stat == pytest.approx(expected, abs=0.015)


def test_wasserstein_exponentials_is_mean_difference():
    # the quantile functions of Exp(3) and Exp(4) never cross: W1 = |3 - 4|
    ref = model_ref("exponential", mean_s=4.0)
    x = quantile_sample(stats.expon(scale=3.0), 5000)
    assert dist.wasserstein_to_cdf(x, ref.cdf, ref.upper_s) == pytest.approx(1.0, abs=0.01)
    rand = np.random.default_rng(7).exponential(3.0, 20_000)
    assert dist.wasserstein_to_cdf(rand, ref.cdf, ref.upper_s) == pytest.approx(1.0, abs=0.06)


def test_wasserstein_normals_shift():
    ref = model_ref("normal", mean_s=7.5, sd_s=1.0)
    x = quantile_sample(stats.norm(6.0, 1.0), 5000)
    assert dist.wasserstein_to_cdf(x, ref.cdf, ref.upper_s) == pytest.approx(1.5, abs=0.005)


def test_binning_validation():
    with pytest.raises(ParameterError, match="whole multiple"):
        dist.Binning(0.3, 1.0)
    with pytest.raises(ParameterError, match="> 0"):
        dist.Binning(0.0, 10.0)
    with pytest.raises(ParameterError, match="epsilon"):
        dist.Binning(0.5, 10.0, epsilon=-1.0)
    d = dist.Binning(0.5, 10.0).describe()
    assert d["n_bins"] == 20 and d["edges_s"][:3] == [0.0, 0.5, 1.0]
    assert d["smoothing"]["epsilon"] == 1e-6


def test_cluster_bootstrap_is_seeded_and_needs_two_clusters():
    groups = [np.full(3, float(k)) for k in range(8)]

    def stat(idx: np.ndarray) -> np.ndarray:
        return np.array([np.concatenate([groups[k] for k in idx]).mean()])

    a = dist.cluster_bootstrap(8, stat, 200, np.random.default_rng(1))
    b = dist.cluster_bootstrap(8, stat, 200, np.random.default_rng(1))
    c = dist.cluster_bootstrap(8, stat, 200, np.random.default_rng(2))
    assert a is not None and b is not None and c is not None
    assert a[0][0] == b[0][0] and a[1][0] == b[1][0]
    assert (a[0][0], a[1][0]) != (c[0][0], c[1][0])
    assert a[0][0] < 3.5 < a[1][0]
    assert dist.cluster_bootstrap(1, stat, 200, np.random.default_rng(1)) is None
    assert dist.cluster_bootstrap(8, stat, 0, np.random.default_rng(1)) is None
