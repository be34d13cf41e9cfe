"""One pedestrian track with its causal kinematics, labels and wait episodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pedcli.features.actions import label_track
from pedcli.features.guards import CROSS, WAIT
from pedcli.features.kinematics import causal_fit
from pedcli.features.params import FeatureParams

FloatArray = npt.NDArray[np.float64]
CodeArray = npt.NDArray[np.int8]


@dataclass
class PedTrack:
    """Arrays of shape (n,), sorted by time: raw positions ``x``, ``y`` and causally smoothed
    ones ``xf``, ``yf`` (m, :func:`pedcli.features.kinematics.causal_fit`), causal velocities
    (m/s), action codes, run onsets (s) and, on wait samples, the start of the current wait
    (s, else NaN)."""

    pedestrian_id: str
    t: FloatArray
    x: FloatArray
    y: FloatArray
    xf: FloatArray
    yf: FloatArray
    vx: FloatArray
    vy: FloatArray
    speed: FloatArray
    label: CodeArray
    onset: FloatArray
    wait_start: FloatArray

    def index_at(self, times: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Index of the last sample at or before each time (-1 before the first)."""
        return np.searchsorted(self.t, np.asarray(times, dtype=np.float64), side="right") - 1


def runs(codes: CodeArray) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """(starts, ends) of the runs of equal codes; ``ends`` exclusive."""
    n = len(codes)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    change = np.flatnonzero(np.diff(codes) != 0) + 1
    return (np.concatenate([[0], change]).astype(np.int64),
            np.concatenate([change, [n]]).astype(np.int64))


def wait_starts(label: CodeArray, onset: FloatArray, merge_s: float) -> FloatArray:
    """Start time of the current wait on every wait sample (NaN elsewhere).

    A wait that begins less than ``merge_s`` after the previous wait ended, with no crossing
    in between, continues that wait. Uses only earlier runs (causal).
    """
    out = np.full(len(label), np.nan)
    starts, ends = runs(label)
    episode = np.nan
    prev_wait_end = -np.inf
    crossed = True
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        code = int(label[a])
        if code == WAIT:
            if crossed or onset[a] - prev_wait_end >= merge_s or not np.isfinite(episode):
                episode = float(onset[a])
            out[a:b] = episode
            crossed = False
            prev_wait_end = float(onset[b]) if b < len(label) else np.inf
        elif code == CROSS:
            crossed = True
    return out


def build_track(
    pedestrian_id: str, t_s: npt.ArrayLike, x_m: npt.ArrayLike, y_m: npt.ArrayLike,
    road_half_width_m: float, params: FeatureParams,
) -> PedTrack:
    """Kinematics and labels of one pedestrian's samples (any order; sorted here, stably)."""
    t = np.asarray(t_s, dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t = t[order]
    x = np.asarray(x_m, dtype=np.float64)[order]
    y = np.asarray(y_m, dtype=np.float64)[order]
    vx, vy, xf, yf = causal_fit(t, x, y, params.velocity)
    label, onset = label_track(t, x, y, vx, vy, road_half_width_m, params.guards, params.labels,
                               params.velocity)
    return PedTrack(
        pedestrian_id=pedestrian_id, t=t, x=x, y=y, xf=xf, yf=yf, vx=vx, vy=vy,
        speed=np.hypot(vx, vy),
        label=label, onset=onset,
        wait_start=wait_starts(label, onset, params.gaps.wait_merge_s),
    )
