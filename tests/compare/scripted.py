"""Scripted crossings tables (schema CROSSINGS) with known speeds and gaps, for the tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.tables import CROSSINGS, validate


def scripted_crossings(gaps_s: np.ndarray | None = None, n_participants: int = 4,
                       per_participant: int = 5, sidewalk_mps: float = 1.45,
                       crossing_mps: float = 1.65, speed_step_mps: float = 0.02,
                       noise_mps: float = 0.0, seed: int = 0,
                       stopped: np.ndarray | None = None) -> pd.DataFrame:
    """Crossings of ``n_participants`` x ``per_participant`` rows.

    Participant k walks on the sidewalk at ``sidewalk_mps + k*speed_step_mps`` and crosses at
    ``crossing_mps + k*speed_step_mps`` (plus Gaussian noise of sd ``noise_mps``). Gaps are
    ``gaps_s`` in order (cycled to fill the table's rows), default 2, 3, 4, ... s.
    """
    rng = np.random.default_rng(seed)
    n = n_participants * per_participant
    if gaps_s is None:
        gaps_s = 2.0 + np.arange(n, dtype=float)
    gaps = np.resize(np.asarray(gaps_s, dtype=float), n)
    rows = []
    for i in range(n):
        k = i // per_participant
        pid = f"p{k:02d}"
        rows.append({
            "session_id": f"{pid}-{'ab'[i % 2]}", "participant_id": pid,
            "condition": "ab"[i % 2], "pedestrian_id": "ped0", "crossing_id": i,
            "start_s": 10.0 * i, "end_s": 10.0 * i + 5.0, "direction": 1 if i % 2 else -1,
            "wait_time_s": 1.0,
            "sidewalk_speed_before_mps": sidewalk_mps + k * speed_step_mps
            + rng.normal(0, noise_mps),
            "sidewalk_speed_after_mps": sidewalk_mps + k * speed_step_mps
            + rng.normal(0, noise_mps),
            "crossing_speed_mps": crossing_mps + k * speed_step_mps + rng.normal(0, noise_mps),
            "start_speed_mps": 0.3, "accepted_gap_s": gaps[i], "gap_vehicle_id": f"v{i}",
            "vehicle_stopped": False if stopped is None else bool(stopped[i]),
        })
    return validate(pd.DataFrame(rows), CROSSINGS)


def participants_for(gaps_s: np.ndarray, n_participants: int) -> pd.DataFrame:
    """A crossings table holding exactly ``gaps_s``, spread evenly over participants."""
    n = len(gaps_s)
    per = int(np.ceil(n / n_participants))
    df = scripted_crossings(np.asarray(gaps_s), n_participants=n_participants,
                            per_participant=per)
    return df.iloc[:n].reset_index(drop=True)
