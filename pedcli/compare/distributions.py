"""Distances between a measured gap sample and a reference CDF, on a documented binning.

* KL divergence ``KL(P || Q) = sum_i p_i log(p_i / q_i)`` in nats (natural log), where P is
  the histogram of the measured accepted gaps and Q the reference curve's mass in the same
  bins (:func:`scipy.stats.entropy`). Bins are ``[0, w), [w, 2w), ..., [max - w, max]`` with
  the outer bins open: the first also holds any mass below 0 s, the last everything at or
  beyond ``max``. Empty bins are smoothed additively: ``epsilon`` is added to every bin of
  both P and Q and each is renormalised, so KL stays finite when Q has an empty bin where P
  has gaps (for epsilon = 0 it is then infinite).
* Kolmogorov–Smirnov statistic ``sup_g |F_n(g) - F_ref(g)|`` and its one-sample p-value
  (:func:`scipy.stats.kstest`), exact against the reference's continuous CDF.
* Wasserstein-1 distance ``integral |F_n(g) - F_ref(g)| dg`` in seconds
  (:func:`scipy.stats.wasserstein_distance`), with the reference discretised into
  ``WASSERSTEIN_CELLS`` equal cells of [0, upper] (error at most half a cell).
* Confidence intervals: percentile bootstrap over participants (clusters) with
  :func:`scipy.stats.bootstrap`, resampling participants with replacement.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from pedcli.errors import ParameterError

DEFAULT_BIN_WIDTH_S = 0.5
DEFAULT_MAX_GAP_S = 20.0
DEFAULT_EPSILON = 1e-6
WASSERSTEIN_CELLS = 20_000
MAX_BINS = 10_000

CdfFunc = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Binning:
    """Common bins for P and Q: width ``width_s`` from 0 to ``max_s`` (outer bins open)."""

    width_s: float = DEFAULT_BIN_WIDTH_S
    max_s: float = DEFAULT_MAX_GAP_S
    epsilon: float = DEFAULT_EPSILON

    def __post_init__(self) -> None:
        for name, val in (("bin width", self.width_s), ("maximum gap", self.max_s)):
            if not (math.isfinite(val) and val > 0):
                raise ParameterError(f"{name} must be a number > 0 s, found {val}")
        n = self.max_s / self.width_s
        if abs(n - round(n)) > 1e-6 or round(n) < 2:
            raise ParameterError(
                f"maximum gap {self.max_s} s must be a whole multiple (>= 2) of the bin width "
                f"{self.width_s} s")
        if round(n) > MAX_BINS:
            raise ParameterError(f"{round(n)} bins is too many (at most {MAX_BINS})")
        if not (math.isfinite(self.epsilon) and 0 <= self.epsilon < 0.01):
            raise ParameterError(f"smoothing epsilon must be in [0, 0.01), found {self.epsilon}")

    @property
    def n_bins(self) -> int:
        return round(self.max_s / self.width_s)

    @property
    def edges_s(self) -> np.ndarray:
        """Bin edges (s), shape (n_bins + 1,)."""
        return np.round(np.arange(self.n_bins + 1) * self.width_s, 9)

    def describe(self) -> dict[str, Any]:
        """The binning record written into comparison.json."""
        return {
            "edges_s": [float(e) for e in self.edges_s],
            "bin_width_s": self.width_s,
            "max_gap_s": self.max_s,
            "n_bins": self.n_bins,
            "outer_bins": "open: the first bin also holds mass below 0 s, the last bin all "
                          f"gaps >= {self.max_s - self.width_s:g} s (including those > "
                          f"{self.max_s:g} s)",
            "smoothing": {
                "method": "additive",
                "epsilon": self.epsilon,
                "applied_to": ["P", "Q"],
                "description": "epsilon is added to every bin probability of P and of Q and "
                               "each is renormalised to sum to 1 (keeps KL finite when a "
                               "reference bin is empty)",
            },
        }


def sample_bin_probabilities(sample_s: np.ndarray, binning: Binning) -> np.ndarray:
    """Histogram of a gap sample (s) as probabilities, shape (n_bins,), outer bins open."""
    x = np.clip(np.asarray(sample_s, dtype=float), 0.0, binning.max_s)
    if x.size == 0:
        return np.full(binning.n_bins, np.nan)
    counts, _ = np.histogram(x, bins=binning.edges_s)
    return counts / counts.sum()


def sample_bin_counts(sample_s: np.ndarray, binning: Binning) -> np.ndarray:
    """Histogram counts of a gap sample (s), shape (n_bins,), outer bins open."""
    x = np.clip(np.asarray(sample_s, dtype=float), 0.0, binning.max_s)
    counts, _ = np.histogram(x, bins=binning.edges_s)
    return counts


def cdf_bin_probabilities(cdf: CdfFunc, binning: Binning) -> np.ndarray:
    """A CDF's mass in each bin, shape (n_bins,), outer bins open (sums to 1)."""
    f = np.asarray(cdf(binning.edges_s), dtype=float).copy()
    f[0], f[-1] = 0.0, 1.0
    return np.clip(np.diff(f), 0.0, None)


def kl_divergence(p: np.ndarray, q: np.ndarray, epsilon: float = DEFAULT_EPSILON) -> float:
    """KL(P || Q) in nats of two bin-probability vectors after additive smoothing."""
    p = np.asarray(p, dtype=float) + epsilon
    q = np.asarray(q, dtype=float) + epsilon
    if p.shape != q.shape or p.size == 0 or not (np.isfinite(p).all() and np.isfinite(q).all()):
        return math.nan
    return float(stats.entropy(p, q))  # entropy(pk, qk) normalises both and sums rel_entr


def ks_test(sample_s: np.ndarray, cdf: CdfFunc, method: str = "auto") -> tuple[float, float]:
    """One-sample KS statistic and p-value of a gap sample against a continuous CDF."""
    x = np.asarray(sample_s, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    res = stats.kstest(x, cdf, method=method)
    return float(res.statistic), float(res.pvalue)


def reference_cells(cdf: CdfFunc, upper_s: float,
                    n_cells: int = WASSERSTEIN_CELLS) -> tuple[np.ndarray, np.ndarray]:
    """A reference CDF as point masses: cell midpoints (s) and masses, shape (n_cells,) each.

    Cells split [0, upper_s] equally; the last cell also takes any mass beyond ``upper_s``.
    """
    edges = np.linspace(0.0, upper_s, n_cells + 1)
    f = np.asarray(cdf(edges), dtype=float).copy()
    f[0], f[-1] = 0.0, 1.0
    return (edges[:-1] + edges[1:]) / 2.0, np.clip(np.diff(f), 0.0, None)


def wasserstein_to_cells(sample_s: np.ndarray, cells: tuple[np.ndarray, np.ndarray]) -> float:
    """Wasserstein-1 distance (s) between a gap sample and a discretised reference."""
    x = np.asarray(sample_s, dtype=float)
    if x.size == 0:
        return math.nan
    values, weights = cells
    return float(stats.wasserstein_distance(x, values, v_weights=weights))


def wasserstein_to_cdf(sample_s: np.ndarray, cdf: CdfFunc, upper_s: float,
                       n_cells: int = WASSERSTEIN_CELLS) -> float:
    """Wasserstein-1 distance (s) between a gap sample and a reference CDF on [0, upper_s]."""
    upper = max(float(upper_s), float(np.max(sample_s)) if np.size(sample_s) else 0.0)
    return wasserstein_to_cells(sample_s, reference_cells(cdf, upper, n_cells))


def ecdf(sample_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Empirical CDF of a sample: its distinct values (s) and F_n there (scipy.stats.ecdf)."""
    res = stats.ecdf(np.asarray(sample_s, dtype=float))
    return np.asarray(res.cdf.quantiles), np.asarray(res.cdf.probabilities)


def cluster_bootstrap(n_clusters: int, statistic: Callable[[np.ndarray], np.ndarray],
                      n_resamples: int, rng: np.random.Generator,
                      confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray] | None:
    """Percentile bootstrap CI of a vector statistic, resampling clusters with replacement.

    ``statistic`` maps an array of cluster indices (a resample of ``range(n_clusters)``, with
    repeats) to a 1-D array of values. Returns (low, high) arrays, NaN where a replicate was
    NaN or the bootstrap distribution is degenerate; ``None`` when ``n_resamples`` is 0 or
    there are fewer than 2 clusters (no interval over clusters exists).
    """
    if n_resamples <= 0 or n_clusters < 2:
        return None
    idx = np.arange(n_clusters)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # DegenerateDataWarning: reported as NaN bounds
        res = stats.bootstrap((idx,), statistic, n_resamples=n_resamples, vectorized=False,
                              method="percentile", confidence_level=confidence, rng=rng)
    low = np.atleast_1d(np.asarray(res.confidence_interval.low, dtype=float))
    high = np.atleast_1d(np.asarray(res.confidence_interval.high, dtype=float))
    return low, high


def finite_or_none(value: float) -> float | None:
    """A float for JSON: None when NaN or infinite."""
    return float(value) if math.isfinite(value) else None


def pair_or_none(low: float, high: float) -> list[float] | None:
    """An interval [low, high] for JSON: None unless both ends are finite."""
    return [float(low), float(high)] if math.isfinite(low) and math.isfinite(high) else None
