"""Accepted gaps entering the gap CDF: the gap policy, also written into comparison.json.

* a crossing with ``vehicle_stopped = True`` is excluded (the vehicle yielded: the pedestrian
  crossed in front of a stopped car, not into a traffic gap); counted;
* a crossing with no ``accepted_gap_s`` (empty) is excluded (no vehicle defined a gap);
  counted;
* ``vehicle_stopped`` empty (unknown) with a gap is included; counted;
* a negative or infinite ``accepted_gap_s`` is bad input (the stage's
  ``check_crossings`` names the crossing).

The same policy selects the other study's gaps (``--hdv``, :mod:`pedcli.compare.studies`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass
class GapSample:
    """The accepted gaps used for the CDF comparison and what was left out."""

    gaps: pd.DataFrame  # participant_id, accepted_gap_s (s)
    counts: dict[str, int]
    unit: str = "participant"  # what a participant_id stands for (:func:`participant_unit`)

    @property
    def values_s(self) -> np.ndarray:
        return self.gaps["accepted_gap_s"].to_numpy(dtype=float)

    def groups(self) -> list[np.ndarray]:
        """Gap arrays (s), one per participant, in participant order."""
        return [g["accepted_gap_s"].to_numpy(dtype=float)
                for _, g in self.gaps.groupby("participant_id", sort=True)]


def participant_unit(crossings: pd.DataFrame) -> str:
    """What the ``participant_id`` of a crossings table stands for: ``"session"`` when every
    session is its own participant id (clips of anonymous pedestrians: DUT, ``convert
    tracks``), else ``"participant"`` (a person, in one or more sessions). Figures and the
    report count what it is: "10 sessions" for ten clips, not "10 participants"."""
    if crossings.empty:
        return "participant"
    same = crossings["participant_id"].astype(str) == crossings["session_id"].astype(str)
    return "session" if bool(same.all()) else "participant"


def select_accepted_gaps(crossings: pd.DataFrame) -> GapSample:
    """Apply the gap policy (module docstring) to a validated crossings table."""
    gap = crossings["accepted_gap_s"].to_numpy(dtype=float)
    stopped = crossings["vehicle_stopped"]
    is_stopped = stopped.fillna(False).astype(bool).to_numpy()
    unknown = stopped.isna().to_numpy()
    has_gap = np.isfinite(gap)
    use = has_gap & ~is_stopped
    counts = {
        "n_crossings": len(crossings),
        "n_used": int(use.sum()),
        "excluded_vehicle_stopped": int(is_stopped.sum()),
        "excluded_no_accepted_gap": int((~has_gap & ~is_stopped).sum()),
        "included_vehicle_stopped_unknown": int((unknown & has_gap).sum()),
    }
    gaps = crossings.loc[use, ["participant_id", "accepted_gap_s"]].reset_index(drop=True)
    counts["n_participants"] = int(gaps["participant_id"].nunique())
    return GapSample(gaps=gaps, counts=counts, unit=participant_unit(crossings))
