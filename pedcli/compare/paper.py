"""The paper's comparison numbers (section V-C) and what may honestly stand beside them.

The paper's KL = 0.17 compares its VR study's accepted gaps with Yannis et al. (2013)'s
accepted-gap curve (a figure, not shipped). A number of ours stands beside it only when it is
like for like: a ``gap_cdf`` reference citing Yannis et al. (a digitised accepted-gap CDF); what
still differs is said. The walking-speed test is a finding only on recorded data: the
simulator's parameters were set to reproduce the paper's speeds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pedcli.compare import distributions as dist
from pedcli.compare.references import GapCdfReference

PAPER_KL_NATS = 0.17  # section V-C: VR study vs Yannis et al. (2013), accepted gaps
PAPER_KL_AGAINST = "Yannis et al. (2013) accepted-gap curve (a figure; not shipped)"
# Section V-C's text and the authors' Fig. 5b plotting script (QuickReferencetoPlots.m)
WALKING_SPEED_NOTE = {
    "real_world_sidewalk_text_mps": 1.48,
    "real_world_sidewalk_authors_plot_mps": 1.40,
    "real_world_crossing_mps": 1.58,
    "note": "the paper's text gives 1.48 m/s for the real-world sidewalk speed (its [33]); the "
            "authors' plotting script for Fig. 5b (QuickReferencetoPlots.m) draws 1.40 m/s. "
            "pedcli's reference realworld_speed_ref33 uses the text's value",
}


def _like_the_papers_curve(ref: GapCdfReference) -> bool:
    """A reference of kind gap_cdf whose citation is Yannis et al. and whose measure is the
    accepted gap: the curve the paper's 0.17 was computed against (its name is the user's)."""
    return (ref.kind == "gap_cdf" and "yannis" in ref.citation.lower()
            and "accepted" in ref.measure.lower())


def paper_kl_record(refs: Sequence[GapCdfReference], kl: dict[str, float],
                    binning: dist.Binning, origin: str, counts: dict[str, int]
                    ) -> dict[str, Any]:
    """comparison.json ``paper_kl``: the paper's 0.17, the like-for-like values, what differs."""
    beside = [r for r in refs if _like_the_papers_curve(r)]
    differs = [
        f"bins: ours {binning.n_bins} bins of {binning.width_s:g} s on [0, "
        f"{binning.max_s:g}] s with epsilon {binning.epsilon:g}; the paper publishes neither "
        "(the authors' MATLAB histograms accepted gaps in 1 s bins); KL depends on both "
        "(hdv_study.kl_sensitivity)",
        "direction: ours KL(P || Q), P = this study; the paper does not say which",
        f"study: this run's {origin} data ({counts['n_used']} accepted gaps of "
        f"{counts['n_participants']} participants); the paper's is its 30-participant VR "
        "study",
    ]
    if beside:
        differs.append("curve: " + "; ".join(
            f"{r.name} was {r.obtained} ({r.source})" for r in beside))
    return {
        "value_nats": PAPER_KL_NATS,
        "against": PAPER_KL_AGAINST,
        "beside": {r.name: dist.finite_or_none(kl.get(r.name, float("nan"))) for r in beside},
        "what_differs": differs if beside else [],
        "note": None if beside else (
            "no Yannis et al. (2013) accepted-gap curve was given (a digitised CDF: --reference "
            "FILE, docs/references.md), so nothing of ours is like for like with the paper's "
            "0.17; logit references are P(accept | gap) curves, compared in acceptance_curve"),
    }


def origin_label(origin: str) -> dict[str, Any]:
    """What the paired "crossing is faster" test means on data of this origin."""
    if origin == "simulated":
        label = ("built in: on simulated data the speeds are the simulator's parameters, set to "
                 "reproduce the paper's 1.52 / 1.68 m/s (pedcli/data/simulator_params.json); "
                 "the test checks the pipeline, it is no evidence about pedestrians")
    elif origin == "recorded":
        label = "measured: recorded pedestrians (no simulator truth in the logs)"
    else:
        label = "unknown origin (no features_report.json beside the tables)"
    return {"data_origin": origin, "label": label}
