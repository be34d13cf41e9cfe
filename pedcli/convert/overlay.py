"""Overlay figure of one DUT clip: trajectories and the measured geometry on the background.

Pedestrian tracks (red), the written vehicles (cyan, a dot at the start), the left-out parked
cars (white crosses) and cross-street cars (dashed blue) are drawn at pixel
``(x_est * px_per_m, y_est * px_per_m)``; the measured kerbs
(yellow), the crosswalk band (green) and the crosswalk frame's origin and x (direction of
travel, +heading) and y axes (magenta) are drawn from :class:`ClipGeometry`. A person checks
by eye that the tracks fall on the stripes and the road and the lines on the painted ones.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from pedcli.convert.geometry import ClipGeometry
from pedcli.io.atomic import atomic_path


def plot_overlay(background_png: str | Path, geom: ClipGeometry, pedestrians: pd.DataFrame,
                 vehicles: pd.DataFrame, left_out: pd.DataFrame, out_png: str | Path) -> None:
    """Write the overlay PNG of a clip.

    ``pedestrians`` (``pedestrian_id, x, y``), ``vehicles`` (``vehicle_id, x, y``) and
    ``left_out`` (``vehicle_id, x, y, kind``: ``parked`` or ``cross_street``) are in the
    dataset frame (m).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    img = mpimg.imread(background_png)
    r = geom.px_per_m
    h, w = img.shape[:2]
    fig, ax = plt.subplots(figsize=(w / 80, h / 80), dpi=80)
    ax.imshow(img)
    for _, g in pedestrians.groupby("pedestrian_id", sort=True):
        ax.plot(g["x"] * r, g["y"] * r, "-", color="red", lw=0.6, alpha=0.8)
    for _, g in vehicles.groupby("vehicle_id", sort=True):
        ax.plot(g["x"] * r, g["y"] * r, "-", color="cyan", lw=2)
        ax.plot(g["x"].iloc[0] * r, g["y"].iloc[0] * r, "o", color="cyan", ms=5)
    for _, g in left_out.groupby("vehicle_id", sort=True):
        if g["kind"].iloc[0] == "parked":
            ax.plot(g["x"].mean() * r, g["y"].mean() * r, "x", color="white", ms=12, mew=2)
        else:
            ax.plot(g["x"] * r, g["y"] * r, "--", color="royalblue", lw=2)
    rows = np.array([0.0, h - 1.0])
    mid = geom.band_centre_row_px
    for kerb in (geom.left_kerb_px, geom.right_kerb_px):
        ax.plot(kerb + geom.kerb_slope * (rows - mid), rows, "--", color="yellow", lw=1)
    cols = np.array([geom.left_kerb_px, geom.right_kerb_px])
    for row in (geom.band_top_px, geom.band_bottom_px):
        ax.plot(cols + geom.kerb_slope * (row - mid), [row, row], "-", color="lime", lw=1.5)
    ox, oy = geom.origin_xy_m
    hd = geom.road_heading_rad
    ax.plot(ox * r, oy * r, "o", color="magenta", ms=7)
    arrow = 3.0 * r
    ax.annotate("x", xy=(ox * r + arrow * math.cos(hd), oy * r + arrow * math.sin(hd)),
                xytext=(ox * r, oy * r), color="magenta",
                arrowprops={"arrowstyle": "->", "color": "magenta", "lw": 2})
    ax.annotate("y", xy=(ox * r + arrow * math.cos(hd + math.pi / 2),
                         oy * r + arrow * math.sin(hd + math.pi / 2)),
                xytext=(ox * r, oy * r), color="magenta",
                arrowprops={"arrowstyle": "->", "color": "magenta", "lw": 2})
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_title(f"{geom.clip}: origin ({ox:.2f}, {oy:.2f}) m, heading "
                 f"{hd:.3f} rad, road {geom.road_width_m:.2f} m, crosswalk "
                 f"{geom.crosswalk_width_m:.2f} m", fontsize=8)
    ax.set_xlabel("image column (px) = x_est * px_per_m")
    ax.set_ylabel("image row (px) = y_est * px_per_m")
    fig.tight_layout()
    out = Path(out_png)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=80, metadata={"Software": None})
    plt.close(fig)
