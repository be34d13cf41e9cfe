"""The authors' conditional-probability baseline (``cpd``): a joint histogram and Bayes' rule.

As in the authors' ``main_WaitToCross_probability_v2.m`` / ``CombineObservations.m``: three
observations are binned jointly, each on a fixed grid starting at 0,

| observation | from the gaps table | bin | last bin (values beyond are clipped into it) |
|---|---|---|---|
| expected gap | ``av_distance_m / av_speed_mps`` (s) | 0.5 s | 10 s (20 bins) |
| pedestrian speed | ``ped_speed_mps`` | 0.2 m/s | 3 m/s (15 bins) |
| wait | ``wait_time_s`` | 1 s | 50 s (50 bins) |

bin index ``min(ceil((x + 0.001) / width), n_bins)`` (1-based, at least 1). Bayes' rule per
cell, ``P(accept | cell) = P(accept) P(cell | accept) / P(cell)``, is the share of accepted
training gaps in the cell; a gap is accepted when it is >= 0.5.

Back-off (pedcli's choice; the authors' code divides 0 by 0 and so rejects every gap of an
empty cell): a cell with no training gap, or a gap whose observation is missing (NaN, e.g.
no vehicle), falls back to the coarser cell without the last observation - (expected gap,
speed), then (expected gap) - and finally to the training share of accepted gaps. Observations
whose columns are not among the model's features are left out of the histogram.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin

from pedcli.errors import ParameterError
from pedcli.tables import GAP_FEATURES

# (observation, bin width, upper limit), in back-off order: the last one is dropped first
CPD_BINS: tuple[tuple[str, float, float], ...] = (
    ("expected_gap_s", 0.5, 10.0),
    ("ped_speed_mps", 0.2, 3.0),
    ("wait_time_s", 1.0, 50.0),
)
_DEL = 0.001  # the authors' offset so that 0 falls into the first bin
ACCEPT_AT = 0.5


def observations(X: Any, feature_names: Sequence[str]) -> dict[str, np.ndarray]:
    """The histogram's observations (n,) that the columns ``feature_names`` of ``X`` give."""
    arr = X.to_numpy(dtype=np.float64) if isinstance(X, pd.DataFrame) \
        else np.asarray(X, dtype=np.float64)
    col = {c: arr[:, i] for i, c in enumerate(feature_names)}
    out: dict[str, np.ndarray] = {}
    if "av_distance_m" in col and "av_speed_mps" in col:
        with np.errstate(divide="ignore", invalid="ignore"):
            out["expected_gap_s"] = col["av_distance_m"] / col["av_speed_mps"]
    for name in ("ped_speed_mps", "wait_time_s"):
        if name in col:
            out[name] = col[name]
    return out


class JointHistogramCPD(ClassifierMixin, BaseEstimator):
    """P(accepted | joint histogram cell) with back-off; ``classes_`` = [False, True].

    ``feature_names`` names the columns of ``X`` (the model's features, in order).
    """

    def __init__(self, feature_names: Sequence[str] = GAP_FEATURES) -> None:
        self.feature_names = feature_names

    def _bins(self, X: Any) -> tuple[np.ndarray, np.ndarray, list[int]]:
        obs = observations(X, list(self.feature_names))
        spec = [(n, w, hi) for n, w, hi in CPD_BINS if n in obs]
        if not spec:
            raise ParameterError(
                "cpd needs av_distance_m and av_speed_mps, ped_speed_mps or wait_time_s "
                "among the features")
        sizes = [int(np.ceil(hi / w)) for _, w, hi in spec]
        vals = np.column_stack([obs[n] for n, _, _ in spec])
        missing = ~np.isfinite(vals) & ~np.isposinf(vals)  # +inf (speed 0): the last bin
        with np.errstate(invalid="ignore"):
            raw = np.ceil((np.where(missing, 0.0, vals) + _DEL) / [w for _, w, _ in spec])
        idx = np.clip(raw, 1, sizes).astype(np.int64) - 1
        return idx, missing, sizes

    def fit(self, X: Any, y: np.ndarray) -> JointHistogramCPD:
        idx, missing, sizes = self._bins(X)
        yb = np.asarray(y, dtype=bool)
        self.classes_ = np.array([False, True])
        self.prior_ = float(yb.mean())
        self.counts_: list[np.ndarray] = []  # level k: (n gaps, n accepted) per cell, (cells, 2)
        for k in range(1, len(sizes) + 1):
            ok = ~missing[:, :k].any(axis=1)
            cell = np.ravel_multi_index(idx[ok, :k].T, sizes[:k])
            n = np.bincount(cell, minlength=int(np.prod(sizes[:k])))
            a = np.bincount(cell, weights=yb[ok], minlength=len(n))
            self.counts_.append(np.column_stack([n, a]))
        self.sizes_ = sizes
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        """(n, 2): P(rejected), P(accepted) of each row's finest non-empty cell."""
        idx, missing, sizes = self._bins(X)
        p = np.full(idx.shape[0], self.prior_)
        done = np.zeros(idx.shape[0], dtype=bool)
        for k in range(len(sizes), 0, -1):
            ok = ~done & ~missing[:, :k].any(axis=1)
            cell = np.ravel_multi_index(idx[ok, :k].T, sizes[:k])
            n, a = self.counts_[k - 1][cell].T
            rows = np.flatnonzero(ok)[n > 0]
            p[rows] = a[n > 0] / n[n > 0]
            done[rows] = True
        return np.column_stack([1.0 - p, p])

    def predict(self, X: Any) -> np.ndarray:
        """Accepted when P(accepted | cell) >= 0.5 (the authors' rule)."""
        return self.predict_proba(X)[:, 1] >= ACCEPT_AT
