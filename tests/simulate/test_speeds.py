"""Walking speeds over a 30-participant study match the paper's means (1.52 / 1.68 m/s)."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.simulate.calibration import run_study


@pytest.mark.slow
def test_speed_means_over_30_participants():
    # speeds measured from the tracker logs per truth segment (calibration.segment_speeds)
    _gaps, summaries, speeds = run_study(30, 21, workers=2)  # sampling SE of the means ~0.02 m/s
    side, cross = np.mean(speeds["sidewalk"]), np.mean(speeds["crossing"])
    assert side == pytest.approx(1.52, abs=0.05)
    assert cross == pytest.approx(1.68, abs=0.05)
    # every cross segment of the truth: six crossings per session, and the two steps (out
    # onto the road, back) of each aborted attempt (docs/simulator.md, Truth)
    aborts = sum(s["aborts"] for s in summaries)
    assert len(speeds["crossing"]) == 30 * 3 * 6 + 2 * aborts
    # spread between and within people
    assert 0.1 < np.std(speeds["crossing"]) < 0.5
    # the range, not one extreme: the top of the measured crossing speeds is compressed near
    # 1.9-1.95 m/s (95 % quantile 1.92 on seed 21), so a bound on the maximum hangs on one
    # crossing
    assert np.min(speeds["crossing"]) < 1.4 and np.ptp(speeds["crossing"]) > 0.8
