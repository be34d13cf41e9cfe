"""Study against study: two accepted-gap samples measured by the same code and gap measure.

P is this study's accepted gaps, Q the other (human-driven-vehicle) study's, both selected by
the same gap policy (:func:`pedcli.compare.gaps.select_accepted_gaps`: gaps whose vehicle
stopped for the pedestrian are left out and counted).

* ``kl_divergence`` = KL(P || Q) and ``kl_divergence_reverse`` = KL(Q || P), nats, of the two
  histograms on the same bins (:class:`~pedcli.compare.distributions.Binning`, additive
  epsilon on every bin of both, renormalised).
* ``ks_statistic``: two-sample sup |F_P - F_Q| (:func:`scipy.stats.ks_2samp`).
* ``wasserstein_s``: two-sample Wasserstein-1 (s) (:func:`scipy.stats.wasserstein_distance`).
* 95 % intervals: percentile bootstrap resampling the participants of each study
  independently (:func:`scipy.stats.bootstrap` with two samples, ``paired=False``).
* ``kl_sensitivity``: both KL directions over a grid of bin widths and epsilons.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import stats

from pedcli.compare import distributions as dist
from pedcli.compare.distributions import finite_or_none as _num
from pedcli.compare.distributions import pair_or_none as _pair
from pedcli.errors import ParameterError

SENSITIVITY_BIN_WIDTHS_S = (0.25, 0.5, 1.0, 2.0)
SENSITIVITY_EPSILONS = (1e-9, 1e-6, 1e-4, 1e-3)
METRICS = ("kl_divergence", "kl_divergence_reverse", "ks_statistic", "wasserstein_s")


def two_sample_metrics(p_s: np.ndarray, q_s: np.ndarray, binning: dist.Binning) -> np.ndarray:
    """[KL(P||Q), KL(Q||P), KS, W1 (s)] of two gap samples (s); NaN if either is empty."""
    if not (np.size(p_s) and np.size(q_s)):
        return np.full(len(METRICS), math.nan)
    p = dist.sample_bin_probabilities(p_s, binning)
    q = dist.sample_bin_probabilities(q_s, binning)
    return np.array([dist.kl_divergence(p, q, binning.epsilon),
                     dist.kl_divergence(q, p, binning.epsilon),
                     float(stats.ks_2samp(p_s, q_s).statistic),
                     float(stats.wasserstein_distance(p_s, q_s))])


def kl_sensitivity(p_s: np.ndarray, q_s: np.ndarray, binning: dist.Binning
                   ) -> list[dict[str, Any]]:
    """Both KL directions for every (bin width, epsilon) of the sensitivity grid and the run's.

    Bin widths that do not divide the run's maximum gap are skipped.
    """
    widths = sorted({*SENSITIVITY_BIN_WIDTHS_S, binning.width_s})
    rows = []
    for width in widths:
        for eps in sorted({*SENSITIVITY_EPSILONS, binning.epsilon}):
            try:
                b = dist.Binning(width, binning.max_s, eps)
            except ParameterError:
                continue
            p = dist.sample_bin_probabilities(p_s, b)
            q = dist.sample_bin_probabilities(q_s, b)
            rows.append({"bin_width_s": width, "epsilon": eps,
                         "kl_divergence": _num(dist.kl_divergence(p, q, eps)),
                         "kl_divergence_reverse": _num(dist.kl_divergence(q, p, eps))})
    return rows


def compare_studies(p_groups: list[np.ndarray], q_groups: list[np.ndarray],
                    binning: dist.Binning, seed: int, bootstrap: int,
                    tick: Callable[[], None]) -> dict[str, Any]:
    """comparison.json ``hdv_study`` metrics of two studies' gaps, one array per participant."""
    p_s = np.concatenate(p_groups) if p_groups else np.array([])
    q_s = np.concatenate(q_groups) if q_groups else np.array([])
    est = two_sample_metrics(p_s, q_s, binning)
    bounds = None
    if bootstrap > 0 and len(p_groups) >= 2 and len(q_groups) >= 2:
        def statistic(ip: np.ndarray, iq: np.ndarray) -> np.ndarray:
            tick()
            return two_sample_metrics(np.concatenate([p_groups[k] for k in ip]),
                                      np.concatenate([q_groups[k] for k in iq]), binning)

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # degenerate bootstrap: reported as no interval
            res = stats.bootstrap((np.arange(len(p_groups)), np.arange(len(q_groups))),
                                  statistic, n_resamples=bootstrap, paired=False,
                                  vectorized=False, method="percentile",
                                  confidence_level=0.95, rng=np.random.default_rng([seed, 4]))
        bounds = (np.asarray(res.confidence_interval.low, dtype=float),
                  np.asarray(res.confidence_interval.high, dtype=float))
    out: dict[str, Any] = {}
    for i, key in enumerate(METRICS):
        out[key] = _num(est[i])
        out[f"{key}_ci95"] = None if bounds is None else _pair(bounds[0][i], bounds[1][i])
    out["n_gaps"] = [int(p_s.size), int(q_s.size)]
    out["n_participants"] = [len(p_groups), len(q_groups)]
    out["ks_pvalue"] = (_num(float(stats.ks_2samp(p_s, q_s).pvalue))
                        if p_s.size and q_s.size else None)
    out["kl_sensitivity"] = kl_sensitivity(p_s, q_s, binning) if p_s.size and q_s.size \
        else []
    return out


