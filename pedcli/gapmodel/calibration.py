"""Reliability diagram: calibration of each model's P(accepted) on held-out gaps.

Probabilities are the out-of-sample ones of every test part of the protocol, pooled. Top panel:
observed share of accepted gaps per probability bin (10 equal-width bins; bins with fewer
than 5 gaps are not drawn) against the mean predicted probability, diagonal = perfect
calibration. Bottom panel: how many gaps fall into each bin, per model.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

N_BINS = 10
MIN_BIN_COUNT = 5


def reliability_table(y: np.ndarray, proba: np.ndarray,
                      n_bins: int = N_BINS) -> list[dict[str, float | int]]:
    """Per probability bin: count, mean predicted probability, observed accepted share."""
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.clip(np.digitize(proba, edges[1:-1], right=False), 0, n_bins - 1)
    rows: list[dict[str, float | int]] = []
    for b in range(n_bins):
        m = which == b
        n = int(m.sum())
        rows.append({
            "bin_lo": float(edges[b]), "bin_hi": float(edges[b + 1]), "n": n,
            "mean_predicted": float(proba[m].mean()) if n else float("nan"),
            "observed": float(y[m].mean()) if n else float("nan"),
        })
    return rows


def too_few_note(pooled: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> str | None:
    """The note the top panel shows when no model has a bin of :data:`MIN_BIN_COUNT` gaps
    (a tiny test part: nothing would be drawn there but the diagonal); None otherwise."""
    drawn = any(r["n"] >= MIN_BIN_COUNT for y, p in pooled.values()
                for r in reliability_table(y, p))
    if drawn:
        return None
    n = max((len(y) for y, _ in pooled.values()), default=0)
    return (f"no probability bin holds {MIN_BIN_COUNT} or more held-out gaps\n"
            f"({n} held-out gaps in all): too few to draw")


def render_reliability(pooled: Mapping[str, tuple[np.ndarray, np.ndarray]],
                       caption: str) -> bytes:
    """The reliability diagram of ``pooled[model] = (y_true, proba)`` as PNG bytes."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pedcli.gapmodel.models import MODEL_LABELS

    fig, (ax, axh) = plt.subplots(2, 1, figsize=(6.4, 8.4), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.2]})
    ax.plot([0, 1], [0, 1], color="0.6", linestyle="--", linewidth=1, label="perfect calibration")
    edges = np.linspace(0.0, 1.0, N_BINS + 1)
    width = (edges[1] - edges[0]) / (len(pooled) + 1)
    most = 0
    for k, (name, (y, p)) in enumerate(pooled.items()):
        rows = reliability_table(y, p)
        xs = [r["mean_predicted"] for r in rows if r["n"] >= MIN_BIN_COUNT]
        ys = [r["observed"] for r in rows if r["n"] >= MIN_BIN_COUNT]
        brier = float(np.mean((p - y.astype(float)) ** 2))
        line, = ax.plot(xs, ys, marker="o", linewidth=1.5,
                        label=f"{MODEL_LABELS.get(name, name)} (Brier {brier:.3f})")
        most = max([most, *(int(r["n"]) for r in rows)])
        axh.bar(edges[:-1] + (k + 0.5) * width, [r["n"] for r in rows], width=width,
                align="edge", color=line.get_color())
    note = too_few_note(pooled)
    if note is not None:
        ax.text(0.5, 0.8, note, ha="center", va="center", fontsize=9, color="0.3",
                bbox={"facecolor": "white", "edgecolor": "0.8"})
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_ylabel("observed share of accepted gaps")
    ax.set_title("Reliability of P(gap accepted), held-out gaps")
    ax.grid(alpha=0.3)
    if most > 10:  # log above 10 gaps a bin; a handful of gaps reads better counted
        axh.set_yscale("symlog", linthresh=10)
    else:
        axh.yaxis.get_major_locator().set_params(integer=True)
    axh.set_xlabel("predicted probability of accepting the gap")
    axh.set_ylabel("gaps per bin")
    axh.grid(alpha=0.3)
    # the legend and the caption sit below the panels, clear of the curves
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    fig.legend(*ax.get_legend_handles_labels(), loc="upper left", fontsize=7.5,
               bbox_to_anchor=(0.01, 0.185), frameon=False)
    fig.text(0.01, 0.005, caption, fontsize=7, ha="left", va="bottom", wrap=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
