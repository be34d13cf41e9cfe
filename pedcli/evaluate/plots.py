"""Fig. 6-style figures: prediction error against horizon, overall and by origin state."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from pedcli.io.atomic import atomic_path

COLORS = {"hybrid": "#1f77b4", "cv": "#d62728"}
LABELS = {"hybrid": "hybrid", "cv": "constant velocity"}


def _save(fig: plt.Figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120, metadata={"Software": None})
    plt.close(fig)


def _caption(protocol: dict) -> str:
    hist = protocol.get("history_s")
    return (f"dt {protocol['dt_s']} s, {protocol['n_origins']} origins with ground truth over "
            f"the full horizon" + (f", history >= {hist} s" if hist is not None else ""))


def data_source(sessions: Sequence[str]) -> str:
    """The data a figure shows, by the predictions' sessions: ``10 sessions dut-01 …
    dut-10`` (a few are listed; empty when unknown)."""
    names = sorted(sessions)
    if not names:
        return ""
    listed = ", ".join(names) if len(names) <= 3 else f"{names[0]} … {names[-1]}"
    return f"{len(names)} session{'s' if len(names) != 1 else ''} {listed}"


def _title(what: str, protocol: dict, sessions: Sequence[str], origin: str = "") -> str:
    source = data_source(sessions)
    kind = f"{origin} data" if origin in ("simulated", "recorded") else ""
    on = ", ".join(x for x in (kind, source) if x)
    # the protocol on a line of its own: on one line a long session list ran off the figure
    return f"{what}{f' on {on}' if on else ''}\n({_caption(protocol)})"


def plot_error_vs_horizon(rows: list[dict], protocol: dict, path: Path,
                          sessions: Sequence[str] = (), origin: str = "") -> None:
    """ADE, FDE and RMSE (m) against horizon (s), one line per model; minADE/minFDE dashed;
    the title names the data (``sessions``, :func:`data_source`; ``origin``: "simulated" or
    "recorded" when known)."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharex=True)
    models = sorted({r["model"] for r in rows}, key=lambda m: (m != "hybrid", m))
    for ax, key, title in zip(axes, ("ade_m", "fde_m", "rmse_m"), ("ADE", "FDE", "RMSE"),
                              strict=True):
        for m in models:
            rs = [r for r in rows if r["model"] == m]
            h = [r["horizon_s"] for r in rs]
            ax.plot(h, [r[key] for r in rs], marker="o", ms=4, color=COLORS.get(m),
                    label=LABELS.get(m, m))
            mk = {"ade_m": "min_ade_m", "fde_m": "min_fde_m"}.get(key)
            if mk and m == "hybrid":
                ax.plot(h, [r[mk] for r in rs], ls="--", color=COLORS.get(m), alpha=0.7,
                        label=f"hybrid min{title}$_K$")
        ax.set_title(title)
        ax.set_xlabel("prediction horizon [s]")
        ax.set_ylabel(f"{title} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(_title("Trajectory prediction error", protocol, sessions, origin), fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def plot_error_by_state(rows_by_state: list[dict], protocol: dict, path: Path,
                        sessions: Sequence[str] = (), origin: str = "") -> None:
    """ADE (solid) and FDE (dotted) against horizon for each discrete state at the origin;
    the title names the data (``sessions``, :func:`data_source`)."""
    states = list(dict.fromkeys(r["origin_state"] for r in rows_by_state))
    fig, axes = plt.subplots(1, max(1, len(states)), figsize=(3.4 * max(1, len(states)), 3.6),
                             sharey=True, squeeze=False)
    for ax, s in zip(axes[0], states, strict=False):
        rs_s = [r for r in rows_by_state if r["origin_state"] == s]
        models = sorted({r["model"] for r in rs_s}, key=lambda m: (m != "hybrid", m))
        n = max((r["n"] for r in rs_s), default=0)
        for m in models:
            rs = [r for r in rs_s if r["model"] == m]
            h = [r["horizon_s"] for r in rs]
            ax.plot(h, [r["ade_m"] for r in rs], marker="o", ms=3, color=COLORS.get(m),
                    label=f"{LABELS.get(m, m)} ADE")
            ax.plot(h, [r["fde_m"] for r in rs], ls=":", color=COLORS.get(m),
                    label=f"{LABELS.get(m, m)} FDE")
        ax.set_title(f"origin state: {s} (n={n})", fontsize=10)
        ax.set_xlabel("prediction horizon [s]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("error [m]")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(_title("Error by discrete state at the origin", protocol, sessions,
                        origin),
                 fontsize=10)
    fig.tight_layout()
    _save(fig, path)
