"""A small simulated study shared by the simulator tests (in memory, built once)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pedcli.frames import world_to_crosswalk
from pedcli.simulate.study import SessionResult, SessionSpec, simulate_session

SEED = 5


@pytest.fixture(scope="session")
def small_study() -> dict[tuple[int, str], SessionResult]:
    """Participants 1-2 x the three conditions, seed 5."""
    return {(p, c): simulate_session(SessionSpec(p, c, SEED))
            for p in (1, 2) for c in ("defensive", "normal", "aggressive")}


def crosswalk_frame(res: SessionResult, df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """A logged table's x, y (world) mapped to the crosswalk frame with the session's scene."""
    sc = res.log.scene
    return world_to_crosswalk(df["x"], df["y"], sc.origin_xy_m, sc.road_heading_rad)


def action_at(res: SessionResult, t: np.ndarray) -> np.ndarray:
    """Truth action at times ``t`` (events hold from their time on)."""
    ev = res.log.truth_actions
    assert ev is not None
    idx = np.searchsorted(ev["t_s"].to_numpy(), t, side="right") - 1
    return np.asarray(ev["action"].to_numpy(dtype=object)[np.maximum(idx, 0)])


def crossing_starts(res: SessionResult) -> np.ndarray:
    """Start times of the completed crossings: ``cross`` messages followed by ``walkaway``
    (an aborted attempt's ``cross`` is followed by ``wait``: docs/simulator.md, Truth)."""
    ev = res.log.truth_actions
    assert ev is not None
    acts = ev["action"].tolist()
    t = ev["t_s"].to_numpy()
    return np.asarray([t[i] for i, a in enumerate(acts)
                       if a == "cross" and i + 1 < len(acts) and acts[i + 1] == "walkaway"])
