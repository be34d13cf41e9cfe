"""Synthetic gaps tables with a known signal (time to arrival and distance to the crosswalk)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.tables import GAP_FEATURES


def synthetic_gaps(n: int = 160, participants: int = 4, seed: int = 0,
                   accept_share: float = 0.3) -> pd.DataFrame:
    """A gaps table (docs/design.md layout); acceptance follows time-to-arrival and cw distance.

    ``gaze_ratio`` is pure noise, so it should rank last.
    """
    rng = np.random.default_rng(seed)
    av_speed = rng.uniform(5.0, 15.6, n)
    av_distance = rng.uniform(5.0, 70.0, n)
    tta = av_distance / av_speed
    cw = rng.exponential(1.5, n)
    score = 2.2 * (tta - 4.0) - 1.0 * (cw - 1.5) + rng.normal(0, 1.0, n)
    thr = np.quantile(score, 1.0 - accept_share)
    accepted = score > thr
    pid = np.array([f"p{(i % participants) + 1:02d}" for i in range(n)])
    df = pd.DataFrame({
        "session_id": [f"{p}-normal" for p in pid],
        "participant_id": pid,
        "condition": "normal",
        "pedestrian_id": pid,
        "gap_start_s": np.round(np.arange(n) * 3.1, 2),
        "av_distance_m": av_distance,
        "av_speed_mps": av_speed,
        "wait_time_s": rng.exponential(5.0, n),
        "gaze_ratio": rng.uniform(0, 1, n),
        "curb_distance_m": rng.uniform(0.2, 2.0, n),
        "cw_distance_m": cw,
        "ped_speed_mps": rng.uniform(0.0, 1.5, n),
        "accepted": accepted,
    })
    assert list(df.columns[5:12]) == list(GAP_FEATURES)
    return df


@pytest.fixture
def gaps_csv(tmp_path: Path) -> Path:
    path = tmp_path / "gaps.csv"
    synthetic_gaps().to_csv(path, index=False)
    return path


VAVI = "vavi/vavi_gaps_p01-p10.csv"


@pytest.fixture(autouse=True)
def _single_thread():
    """Single-threaded BLAS/OpenMP, as the train stage runs (thread pools crawl on busy CPUs)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield
