"""Walking speeds pooled from per-crossing speeds: sidewalk vs crossing, and the paired test.

Definitions (all speeds in m/s, per crossing as measured by
:func:`pedcli.compare.track_speeds.crossing_speeds`):

* **sidewalk** speed values are ``sidewalk_speed_before_mps`` (approach) and
  ``sidewalk_speed_after_mps`` (walk away), pooled: each non-empty value is one observation.
* **crossing** speed values are ``crossing_speed_mps``.
* The study means and sds (ddof = 1) pool all observations; per participant, the mean of
  that participant's observations.
* The paired test takes one pair per participant with both a sidewalk and a crossing mean:
  H1 "crossing is faster than the sidewalk", :func:`scipy.stats.ttest_rel` (one-sided,
  ``alternative="greater"``) and, as a check that needs no normality,
  :func:`scipy.stats.wilcoxon` on the same pairs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

SIDEWALK_COLUMNS = ("sidewalk_speed_before_mps", "sidewalk_speed_after_mps")
CROSSING_COLUMN = "crossing_speed_mps"


def _mean_sd(values: np.ndarray) -> tuple[float, float]:
    mean = float(np.mean(values)) if values.size else math.nan
    sd = float(np.std(values, ddof=1)) if values.size > 1 else math.nan
    return mean, sd


def sidewalk_values(crossings: pd.DataFrame) -> np.ndarray:
    """All non-empty sidewalk speed observations (m/s), before then after, shape (n,)."""
    parts = [crossings[c].to_numpy(dtype=float) for c in SIDEWALK_COLUMNS]
    vals = np.concatenate(parts) if parts else np.array([])
    return vals[np.isfinite(vals)]


def crossing_values(crossings: pd.DataFrame) -> np.ndarray:
    """All non-empty crossing speed observations (m/s), shape (n,)."""
    vals = crossings[CROSSING_COLUMN].to_numpy(dtype=float)
    return vals[np.isfinite(vals)]


def walking_speeds(crossings: pd.DataFrame) -> dict[str, Any]:
    """Study-level walking speeds (m/s): mean, sd and counts (see :func:`speed_record`)."""
    side = sidewalk_values(crossings)
    cross = crossing_values(crossings)
    s_mean, s_sd = _mean_sd(side)
    c_mean, c_sd = _mean_sd(cross)
    before = crossings[SIDEWALK_COLUMNS[0]].to_numpy(dtype=float)
    after = crossings[SIDEWALK_COLUMNS[1]].to_numpy(dtype=float)
    cs = crossings[CROSSING_COLUMN].to_numpy(dtype=float)
    return {
        "sidewalk": s_mean, "sidewalk_sd": s_sd,
        "crossing": c_mean, "crossing_sd": c_sd,
        "n_crossings": len(crossings),
        "n_participants": int(crossings["participant_id"].nunique()),
        "n_sidewalk_values": int(side.size),
        "n_sidewalk_before_values": int(np.isfinite(before).sum()),
        "n_sidewalk_after_values": int(np.isfinite(after).sum()),
        "n_crossing_values": int(cross.size),
        "n_crossings_without_crossing_speed": int((~np.isfinite(cs)).sum()),
        "n_crossings_without_sidewalk_speed": int((~np.isfinite(before) & ~np.isfinite(after))
                                                  .sum()),
    }


SPEED_KEYS = ("sidewalk", "crossing", "sidewalk_sd", "crossing_sd", "n_crossings",
              "n_participants")


def speed_record(speeds: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split :func:`walking_speeds` into comparison.json's ``walking_speed_mps`` (exactly
    SPEED_KEYS) and the remaining counts."""
    main = {k: speeds[k] for k in SPEED_KEYS}
    return main, {k: v for k, v in speeds.items() if k not in SPEED_KEYS}


def per_participant_speeds(crossings: pd.DataFrame) -> pd.DataFrame:
    """One row per participant: mean sidewalk and crossing speed (m/s) and their counts.

    Columns: participant_id, n_crossings, n_sidewalk_values, sidewalk_mps, n_crossing_values,
    crossing_mps, difference_mps (crossing - sidewalk); sorted by participant_id.
    """
    rows = []
    for pid, grp in crossings.groupby("participant_id", sort=True):
        side, cross = sidewalk_values(grp), crossing_values(grp)
        s = float(side.mean()) if side.size else math.nan
        c = float(cross.mean()) if cross.size else math.nan
        rows.append({"participant_id": str(pid), "n_crossings": len(grp),
                     "n_sidewalk_values": int(side.size), "sidewalk_mps": s,
                     "n_crossing_values": int(cross.size), "crossing_mps": c,
                     "difference_mps": c - s})
    cols = ["participant_id", "n_crossings", "n_sidewalk_values", "sidewalk_mps",
            "n_crossing_values", "crossing_mps", "difference_mps"]
    return pd.DataFrame(rows, columns=cols)


def paired_speed_test(per_participant: pd.DataFrame) -> dict[str, Any]:
    """One-sided paired tests across participants that crossing is faster than the sidewalk."""
    both = per_participant.dropna(subset=["sidewalk_mps", "crossing_mps"])
    n = len(both)
    out: dict[str, Any] = {
        "hypothesis": "H1: per-participant mean crossing speed > mean sidewalk speed "
                      "(one-sided; one pair per participant with both speeds)",
        "unit": "participant",
        "n_participants": n,
        "n_participants_without_pair": len(per_participant) - n,
        "mean_difference_mps": float(both["difference_mps"].mean()) if n else math.nan,
        "ttest_rel": {"statistic": math.nan, "pvalue": math.nan, "df": max(n - 1, 0)},
        "wilcoxon": {"statistic": math.nan, "pvalue": math.nan},
        "note": None,
    }
    if n < 2:
        out["note"] = f"needs at least 2 participants with both speeds; found {n}"
        return out
    cross = both["crossing_mps"].to_numpy(dtype=float)
    side = both["sidewalk_mps"].to_numpy(dtype=float)
    diff = cross - side
    if np.allclose(diff, diff[0]):
        out["note"] = "all paired differences are equal: the t statistic is undefined"
    else:
        t = stats.ttest_rel(cross, side, alternative="greater")
        out["ttest_rel"] = {"statistic": float(t.statistic), "pvalue": float(t.pvalue),
                            "df": n - 1}
    if np.any(diff != 0):
        w = stats.wilcoxon(cross, side, alternative="greater")
        out["wilcoxon"] = {"statistic": float(w.statistic), "pvalue": float(w.pvalue)}
    return out
