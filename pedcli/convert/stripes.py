"""The zebra stripes in a top-view image: a matched filter over rows, robust to occlusion.

The stripes run along the road (the image's vertical), so each of their rows has strong
horizontal brightness changes. The road between the kerbs, from 15 to 60 % of its width (left
of the parked cars), is split into :data:`WINDOWS` column windows; each row's mean absolute
horizontal gradient is taken per window and the median over the windows is the row profile
(a car standing on the crosswalk spoils one or two windows, not the median). The crosswalk
is the run of rows ``[top, top + L)`` with ``L`` within the plausible widths that maximises
the profile's mean inside minus its mean over 1 m on either side (a box matched filter:
contrast-invariant, so faded or blurred stripes are found as long as they stand out from
the asphalt). Up to :data:`MAX_CANDIDATES` non-overlapping runs are returned, strongest first,
with their contrast (mean inside / mean outside); which of them is the crosswalk is decided
with the trajectories (:mod:`pedcli.convert.combine`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from pedcli.convert.geometry import CROSSWALK_WIDTH_BOUNDS_M, FloatArray

WINDOWS = 5
ROAD_FRACTION = (0.15, 0.60)
MARGIN_M = 1.0
MIN_CONTRAST = 1.5
MAX_CANDIDATES = 3


@dataclass(frozen=True)
class Band:
    """A candidate crosswalk: rows ``[top_px, bottom_px)`` and its contrast (inside/outside)."""

    top_px: float
    bottom_px: float
    contrast: float


def row_profile(grey: FloatArray, left_px: float, right_px: float, slope: float) -> FloatArray:
    """Median over column windows of each row's mean |horizontal gradient|, shape (rows,).

    ``left_px``/``right_px``: kerb columns at row 0; ``slope``: their column change per row.
    """
    H, W = grey.shape
    gx = np.abs(np.diff(grey, axis=1))
    rows = np.arange(H)
    width = right_px - left_px
    edges = np.linspace(*ROAD_FRACTION, WINDOWS + 1)
    profiles = []
    for a, b in itertools.pairwise(edges):
        c0 = np.clip((left_px + slope * rows + a * width).astype(int), 0, W - 2)
        c1 = np.clip((left_px + slope * rows + b * width).astype(int), 1, W - 1)
        if np.median(c1 - c0) < 3:
            continue
        cs = np.concatenate([np.zeros((H, 1)), np.cumsum(gx, axis=1)], axis=1)
        n = np.maximum(c1 - c0, 1)
        profiles.append((cs[rows, c1] - cs[rows, c0]) / n)
    if not profiles:
        return np.zeros(H)
    return np.asarray(np.median(np.vstack(profiles), axis=0), dtype=np.float64)


def candidate_bands(profile: FloatArray, px_per_m: float) -> list[Band]:
    """Non-overlapping runs of plausible width that stand out of the profile, strongest first."""
    H = len(profile)
    c = np.concatenate([[0.0], np.cumsum(profile)])
    m = max(round(MARGIN_M * px_per_m), 3)
    lo, hi = (round(b * px_per_m) for b in CROSSWALK_WIDTH_BOUNDS_M)
    score = np.full(H, -np.inf)
    length = np.zeros(H, dtype=int)
    contrast = np.zeros(H)
    for L in range(max(lo, 1), hi + 1, 2):
        t = np.arange(m, H - L - m)
        if not len(t):
            continue
        inside = (c[t + L] - c[t]) / L
        outside = (c[t] - c[t - m] + c[t + L + m] - c[t + L]) / (2 * m)
        s = inside - outside
        better = s > score[t]
        score[t[better]] = s[better]
        length[t[better]] = L
        with np.errstate(divide="ignore", invalid="ignore"):
            contrast[t[better]] = np.where(outside[better] > 0, inside[better] / outside[better],
                                           np.inf)
    bands: list[Band] = []
    taken = np.zeros(H, dtype=bool)
    for t in np.argsort(-score):
        if len(bands) == MAX_CANDIDATES or not np.isfinite(score[t]) or score[t] <= 0:
            break
        b = t + length[t]
        if taken[t:b].any() or contrast[t] < MIN_CONTRAST:
            continue
        taken[t:b] = True
        bands.append(Band(float(t), float(b), float(contrast[t])))
    return bands
