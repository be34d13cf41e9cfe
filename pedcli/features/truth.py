"""Agreement of the extracted labels and gaps with simulator truth (when the tracks hold it).

Protocol (also written into the report):

- labels: each labelled pedestrian sample is compared with the truth action in force at its
  time (the last ``/truth/action`` message at or before it, per pedestrian); samples before
  the first truth message are not counted.
- gaps: per pedestrian, extracted and truth gap starts are paired one-to-one in time order
  when within ``tolerance_s``; reported are both counts, the pairs, the largest time
  difference of a pair and how many pairs agree on ``accepted``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd


def label_counts(actions: pd.DataFrame, truth: pd.DataFrame) -> dict[str, Any]:
    """Raw counts behind the label agreement: ``samples``, ``agree`` (the label equals the truth
    action in force) and, per truth action, ``[samples, agreeing]`` (additive over sessions)."""
    n = agree = 0
    per_action: dict[str, list[int]] = {}
    tg = dict(tuple(truth.sort_values("t_s", kind="stable").groupby(
        ["session_id", "pedestrian_id"], sort=True)))
    for key, a in actions.groupby(["session_id", "pedestrian_id"], sort=True):
        tr = tg.get(key)
        if tr is None or not len(tr):
            continue
        k = np.searchsorted(tr["t_s"].to_numpy(), a["t_s"].to_numpy(), side="right") - 1
        ok = k >= 0
        want = tr["action"].to_numpy(dtype=object)[np.maximum(k, 0)][ok]
        got = a["action"].to_numpy(dtype=object)[ok]
        n += int(ok.sum())
        agree += int((want == got).sum())
        for act in np.unique(want):
            m = want == act
            cnt = per_action.setdefault(str(act), [0, 0])
            cnt[0] += int(m.sum())
            cnt[1] += int((got[m] == act).sum())
    return {"samples": n, "agree": agree, "per_action": per_action}


def add_label_counts(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The sum of :func:`label_counts` of disjoint parts (e.g. sessions)."""
    per_action: dict[str, list[int]] = {}
    for c in parts:
        for act, (k, a) in c["per_action"].items():
            cnt = per_action.setdefault(act, [0, 0])
            cnt[0] += k
            cnt[1] += a
    return {"samples": sum(c["samples"] for c in parts),
            "agree": sum(c["agree"] for c in parts), "per_action": per_action}


def label_summary(counts: dict[str, Any]) -> dict[str, Any]:
    """The report's ``labels`` block from :func:`label_counts`."""
    n = counts["samples"]
    return {
        "samples": n,
        "agreement": counts["agree"] / n if n else float("nan"),
        "recall_by_truth_action": {k: v[1] / v[0]
                                   for k, v in sorted(counts["per_action"].items())},
    }


def match_gaps(gaps: pd.DataFrame, truth: pd.DataFrame, tolerance_s: float = 0.1
               ) -> pd.DataFrame:
    """Pairs (session, pedestrian, truth start, extracted start, both accepted flags)."""
    rows = []
    ours = dict(tuple(gaps.groupby(["session_id", "pedestrian_id"], sort=True)))
    for key, tr in truth.groupby(["session_id", "pedestrian_id"], sort=True):
        og = ours.get(key)
        if og is None:
            continue
        a = tr.sort_values("gap_start_s")
        b = og.sort_values("gap_start_s")
        ta, tb = a["gap_start_s"].to_numpy(), b["gap_start_s"].to_numpy()
        i = j = 0
        while i < len(ta) and j < len(tb):
            if abs(ta[i] - tb[j]) <= tolerance_s:
                rows.append({"session_id": key[0], "pedestrian_id": key[1],
                             "truth_start_s": ta[i], "gap_start_s": tb[j],
                             "truth_accepted": bool(a["accepted"].iloc[i]),
                             "accepted": bool(b["accepted"].iloc[j])})
                i += 1
                j += 1
            elif ta[i] < tb[j]:
                i += 1
            else:
                j += 1
    return pd.DataFrame(rows, columns=["session_id", "pedestrian_id", "truth_start_s",
                                       "gap_start_s", "truth_accepted", "accepted"])


def truth_block(labels: dict[str, Any] | None, pairs: pd.DataFrame | None, n_truth_gaps: int,
                n_gaps: int, tolerance_s: float = 0.1) -> dict[str, Any]:
    """The report's ``truth_check`` block (see the module docstring for the protocol) from
    its parts: label counts (``None``: no truth actions), the gap
    pairs of :func:`match_gaps` (``None``: no truth gaps) and the two gap counts."""
    out: dict[str, Any] = {"protocol": __doc__.split("Protocol (also written into the report):")
                           [1].strip() if __doc__ else ""}
    if labels is not None:
        out["labels"] = label_summary(labels)
    if pairs is not None:
        out["gaps"] = {
            "tolerance_s": tolerance_s,
            "truth": n_truth_gaps,
            "extracted": n_gaps,
            "matched": len(pairs),
            "max_abs_dt_s": float((pairs["gap_start_s"] - pairs["truth_start_s"]).abs().max())
            if len(pairs) else float("nan"),
            "accepted_agree": int((pairs["accepted"] == pairs["truth_accepted"]).sum()),
        }
    return out
