"""Small scripted sessions shared by the ingest tests (world frame, session time)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.io.log_writer import SessionLog
from pedcli.scene import Scene


def small_log(n: int = 50, heading: float = 0.5236, origin: tuple[float, float] = (112.4, -30.0),
              session_id: str = "p01-test") -> SessionLog:
    """A session with one pedestrian, two vehicles, gaze and truth streams."""
    t = np.round(np.arange(n) / 30.0, 6)
    rng = np.random.default_rng(1)
    ped = pd.DataFrame({"t_s": t, "pedestrian_id": "ped1",
                        "x": origin[0] + rng.normal(size=n), "y": origin[1] + rng.normal(size=n)})
    veh = pd.concat([
        pd.DataFrame({"t_s": t, "vehicle_id": vid, "x": origin[0] - 40 + 10 * t + k,
                      "y": origin[1] + k, "speed_mps": 10.0,
                      "lane": pd.array([k + 1] * n, dtype="Int32")})
        for k, vid in enumerate(("av1", "av2"))
    ]).sort_values("t_s", kind="stable").reset_index(drop=True)
    veh.loc[3, "lane"] = pd.NA
    gaze = pd.DataFrame({"t_s": t, "target_kind": ["vehicle", "road"] * (n // 2),
                         "target_id": ["av1", None] * (n // 2),
                         "confidence": np.linspace(0.5, 1.0, n)})
    actions = pd.DataFrame({"t_s": [0.0, 1.0], "pedestrian_id": "ped1",
                            "action": ["approach", "wait"]})
    gaps = pd.DataFrame({"pedestrian_id": ["ped1"], "gap_start_s": [1.2], "accepted": [True],
                         "vehicle_id": ["av1"], "p_accept": [0.7], "av_distance_m": [20.0]})
    scene = Scene(session_id, "p01", "aggressive", origin[0], origin[1], heading, 3.0, 2, 3.5)
    return SessionLog(scene, ped, veh, gaze, actions, gaps)
