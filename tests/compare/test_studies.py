"""Study against study on constructed samples: KL by hand on two small histograms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pedcli.compare import distributions as dist
from pedcli.compare.studies import compare_studies, kl_sensitivity, two_sample_metrics

# 4 bins of 0.5 s on [0, 2] s: P counts [1, 1, 2, 0], Q counts [2, 1, 0, 1]
P = np.array([0.2, 0.7, 1.2, 1.3])
Q = np.array([0.1, 0.3, 0.6, 1.6])


def _kl_by_hand(cp: list[int], cq: list[int], eps: float) -> float:
    p = [(c / sum(cp) + eps) / (1 + len(cp) * eps) for c in cp]
    q = [(c / sum(cq) + eps) / (1 + len(cq) * eps) for c in cq]
    return sum(a * math.log(a / b) for a, b in zip(p, q, strict=True))


def test_kl_both_directions_by_hand():
    eps = 1e-3
    kl, kl_rev, ks, w1 = two_sample_metrics(P, Q, dist.Binning(0.5, 2.0, eps))
    assert kl == pytest.approx(_kl_by_hand([1, 1, 2, 0], [2, 1, 0, 1], eps), rel=1e-12)
    assert kl_rev == pytest.approx(_kl_by_hand([2, 1, 0, 1], [1, 1, 2, 0], eps), rel=1e-12)
    # written out: p = (.251, .251, .501, .001) / 1.004, q = (.501, .251, .001, .251) / 1.004
    ln = math.log
    assert kl == pytest.approx((0.251 * ln(0.251 / 0.501) + 0.501 * ln(0.501 / 0.001)
                                + 0.001 * ln(0.001 / 0.251)) / 1.004, rel=1e-12)
    assert kl_rev == pytest.approx((0.501 * ln(0.501 / 0.251) + 0.001 * ln(0.001 / 0.501)
                                    + 0.251 * ln(0.251 / 0.001)) / 1.004, rel=1e-12)
    # sorted P 0.2 0.7 1.2 1.3, Q 0.1 0.3 0.6 1.6: sup |F_P - F_Q| = 0.5 at [0.6, 0.7)
    assert ks == pytest.approx(0.5)
    # W1 = mean |sorted differences| for equal sizes: (0.1 + 0.4 + 0.6 + 0.3) / 4
    assert w1 == pytest.approx(0.35)


def test_kl_is_infinite_without_epsilon_and_grows_as_epsilon_shrinks():
    kl0 = two_sample_metrics(P, Q, dist.Binning(0.5, 2.0, 0.0))[0]
    assert math.isinf(kl0)
    rows = kl_sensitivity(P, Q, dist.Binning(0.5, 2.0, 1e-6))
    at = {(r["bin_width_s"], r["epsilon"]): r["kl_divergence"] for r in rows}
    assert at[(0.5, 1e-9)] > at[(0.5, 1e-6)] > at[(0.5, 1e-4)] > at[(0.5, 1e-3)]
    assert at[(0.5, 1e-3)] == pytest.approx(_kl_by_hand([1, 1, 2, 0], [2, 1, 0, 1], 1e-3))
    # 1 s bins: P counts [2, 2], Q [3, 1]; a 2 s bin would be the only one (not a binning)
    assert at[(1.0, 1e-6)] == pytest.approx(_kl_by_hand([2, 2], [3, 1], 1e-6))
    assert {r["bin_width_s"] for r in rows} == {0.25, 0.5, 1.0}


def test_kl_sensitivity_skips_widths_that_do_not_divide_the_range():
    rows = kl_sensitivity(P, Q, dist.Binning(0.5, 1.5, 1e-6))
    assert {r["bin_width_s"] for r in rows} == {0.25, 0.5}  # not 1 s or 2 s


def test_identical_studies_and_bootstrap_over_both():
    groups = [np.array([1.0, 2.0, 3.5]), np.array([2.5, 4.0]), np.array([5.0, 6.5, 7.0])]
    out = compare_studies(groups, groups, dist.Binning(), seed=0, bootstrap=100,
                          tick=lambda: None)
    assert out["kl_divergence"] == pytest.approx(0.0, abs=1e-12)
    assert out["ks_statistic"] == 0.0 and out["wasserstein_s"] == 0.0
    assert out["n_gaps"] == [8, 8] and out["n_participants"] == [3, 3]
    assert out["kl_divergence_ci95"][1] > 0  # resampling two studies apart
    one = compare_studies(groups[:1], groups, dist.Binning(), seed=0, bootstrap=100,
                          tick=lambda: None)
    assert one["kl_divergence_ci95"] is None  # no interval over a single participant
