"""Sensors: the eye tracker's gaze process and the sampling of every logged stream.

- **Gaze** is a sequence of fixations (gamma-distributed durations) whose target is drawn
  from state-dependent probabilities: while waiting the participant looks at the approaching
  vehicles with their personal share (times a factor once the coming gap is decided on);
  while approaching and pausing at the ball box (``walkaway``) with a share of its own, the
  same for everyone (``vehicle_share_fixed``), in longer fixations (``fixation_mean_factor``,
  by state); before the session's first vehicle passes the pedestrian with
  ``before_first_pass_vehicle_share``. A vehicle fixation is on the nearest approaching
  vehicle (or the next one). The eye tracker samples the current fixation at its rate
  (60-120 Hz), with blinks (``none``, low confidence), timestamp jitter and dropped samples.
- **Position tracker** (pedestrian): 30-90 Hz, Gaussian centimetre noise per axis,
  timestamp jitter, dropped samples. Positions between simulation steps are interpolated
  linearly (the simulation step is 50 ms).
- **Vehicle log** (the VR engine's record of its vehicles): exact positions and speeds of
  every vehicle present, at the engine's log rate with small jitter and rare drops.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

GAZE_KINDS = ("vehicle", "road", "sidewalk", "other")


@dataclass
class GazeProcess:
    """Fixation sequence of one session; updated once per simulation step."""

    rng: np.random.Generator
    vehicle_share: float
    params: dict[str, Any]
    starts: list[float] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    ids: list[str | None] = field(default_factory=list)
    next_t: float = 0.0
    passed: bool = False  # has a vehicle passed the pedestrian yet (this session)?
    nearest: str | None = None  # the nearest approaching vehicle at the last update

    def p_vehicle(self, action: str) -> float:
        """Probability that a fixation starting in ``action`` is on a vehicle."""
        g = self.params
        if not self.passed:
            return float(g["before_first_pass_vehicle_share"])
        fixed = g["vehicle_share_fixed"]
        if action in fixed:
            return float(fixed[action])
        return min(0.98, self.vehicle_share * float(g["vehicle_share_factor"][action]))

    def update(self, t: float, action: str, approaching: list[str]) -> None:
        """Start new fixations due by time ``t``. ``approaching``: vehicle ids, nearest first
        (the nearest one of the last update missing from it: it has passed)."""
        g = self.params
        if self.nearest is not None and self.nearest not in approaching:
            self.passed = True
        self.nearest = approaching[0] if approaching else None
        while self.next_t <= t:
            p_vehicle = self.p_vehicle(action)
            rest = g["other_targets"][action]  # weights of road, sidewalk, other
            u = self.rng.random()
            kind: str
            vid: str | None = None
            if u < p_vehicle and approaching:
                kind = "vehicle"
                vid = approaching[0]
                if len(approaching) > 1 and self.rng.random() < g["second_vehicle_prob"]:
                    vid = approaching[1]
            else:
                w = np.asarray(rest, dtype=np.float64)
                kind = GAZE_KINDS[1 + int(self.rng.choice(3, p=w / w.sum()))]
            mean = g["fixation_mean_s"] * float(g["fixation_mean_factor"][action])
            dur = float(self.rng.gamma(g["fixation_shape"], mean / g["fixation_shape"]))
            self.starts.append(self.next_t)
            self.kinds.append(kind)
            self.ids.append(vid)
            self.next_t += max(dur, 0.05)

    def vehicle_ratio(self, t: float, window_s: float = 1.0) -> float:
        """Share of ``[t - window_s, t]`` spent fixating vehicles (0 before any fixation)."""
        lo = t - window_s
        total = 0.0
        end = t
        for i in range(len(self.starts) - 1, -1, -1):
            s = self.starts[i]
            if s >= t:
                end = s
                continue
            seg_lo = max(s, lo)
            if self.kinds[i] == "vehicle" and end > seg_lo:
                total += min(end, t) - seg_lo
            end = s
            if s <= lo:
                break
        return float(min(max(total / window_s, 0.0), 1.0))


def sample_times(rng: np.random.Generator, t_end_s: float, rate_hz: float,
                 jitter_sd_s: float, drop_prob: float) -> FloatArray:
    """Sample timestamps in [0, t_end_s]: nominal rate, Gaussian jitter (clipped to 30 % of a
    period, so they stay increasing), independent drops."""
    period = 1.0 / rate_hz
    n = int(np.floor(t_end_s * rate_hz)) + 1
    base = rng.uniform(0.0, period) + period * np.arange(n)
    jit = np.clip(rng.normal(0.0, jitter_sd_s, n), -0.3 * period, 0.3 * period)
    t = base + jit
    keep = (rng.random(n) >= drop_prob) & (t >= 0.0) & (t <= t_end_s)
    return np.asarray(t[keep], dtype=np.float64)


def sample_gaze(rng: np.random.Generator, gaze: GazeProcess, times: FloatArray,
                params: dict[str, Any]) -> tuple[list[str], list[str | None], FloatArray]:
    """Gaze samples at ``times``: target kinds, target ids and confidences."""
    starts = np.asarray(gaze.starts, dtype=np.float64)
    idx = np.searchsorted(starts, times, side="right") - 1
    kinds_arr = np.asarray([*gaze.kinds, "none"], dtype=object)
    ids_arr = np.asarray([*gaze.ids, None], dtype=object)
    idx = np.where(idx < 0, len(gaze.kinds), idx)
    kinds = kinds_arr[idx]
    ids = ids_arr[idx]
    conf = rng.uniform(params["confidence_range"][0], params["confidence_range"][1], len(times))
    # blinks: a Poisson process of short "none" intervals
    t_end = float(times[-1]) if len(times) else 0.0
    n_blinks = int(rng.poisson(params["blink_rate_hz"] * t_end))
    b_start = np.sort(rng.uniform(0.0, t_end, n_blinks))
    b_len = rng.uniform(params["blink_duration_s"][0], params["blink_duration_s"][1], n_blinks)
    j = np.searchsorted(b_start, times, side="right") - 1
    in_blink = (j >= 0) & (times < b_start[np.maximum(j, 0)] + b_len[np.maximum(j, 0)])
    in_blink &= j >= 0
    kinds = np.where(in_blink, "none", kinds)
    ids = ids.copy()
    ids[in_blink] = None
    conf = np.where(in_blink, rng.uniform(0.0, 0.3, len(times)), conf)
    return list(kinds), list(ids), np.round(conf, 3)

