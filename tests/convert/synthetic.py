"""A tiny synthetic DUT clip (drawn background, a few tracks) for tests without shared data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

PX_PER_M = 28.0
LEFT_KERB_PX, RIGHT_KERB_PX = 300, 660
BAND_TOP_PX, BAND_BOTTOM_PX = 200, 370
WIDTH_PX, HEIGHT_PX = 800, 700


def background(slope: float = 0.0) -> np.ndarray:
    """RGB image: plaza (light) | kerb stone | asphalt with stripes | red brick sidewalk.

    ``slope``: the kerbs' column change per row (a drone rotated by atan(slope)).
    """
    img = np.full((HEIGHT_PX, WIDTH_PX, 3), 0.45)
    rows = np.arange(HEIGHT_PX)
    cols = np.arange(WIDTH_PX)
    mid = (BAND_TOP_PX + BAND_BOTTOM_PX) / 2.0
    for r in rows:
        shift = slope * (r - mid)
        left, right = LEFT_KERB_PX + shift, RIGHT_KERB_PX + shift
        img[r, cols < left] = 0.62  # plaza
        img[r, (cols >= left - 2) & (cols < left + 2)] = 0.85  # kerb stone
        img[r, cols >= right] = (0.62, 0.48, 0.45)  # red brick sidewalk
        if BAND_TOP_PX <= r < BAND_BOTTOM_PX:
            for c0 in range(380, 560, 28):  # stripes 14 px wide
                img[r, (cols >= c0 + shift) & (cols < c0 + 14 + shift)] = 0.62
    return img


def write_clip(folder: Path, nn: str = "01", slope: float = 0.0,
               northbound: bool = False) -> dict[str, Path]:
    """Write the four files of clip ``intersection_<nn>`` into ``folder``.

    Two pedestrians cross on the stripes; one car drives down the image (up it with
    ``northbound``) at 2 m/s; one car is parked; one drives along the cross street
    (y = 22 m) at 5 m/s.
    """
    import matplotlib.image as mpimg

    folder.mkdir(parents=True, exist_ok=True)
    stem = folder / f"intersection_{nn}"
    paths = {
        "ped": Path(f"{stem}_traj_ped_filtered.csv"),
        "veh": Path(f"{stem}_traj_veh_filtered.csv"),
        "ratio": Path(f"{stem}_ratio_pixel2meter.txt"),
        "png": Path(f"{stem}_background_GSOC.png"),
    }
    mpimg.imsave(paths["png"], background(slope))
    paths["ratio"].write_text(f"{PX_PER_M}\n")
    frames = np.arange(1, 241)
    y_band = (BAND_TOP_PX + BAND_BOTTOM_PX) / 2 / PX_PER_M
    peds = []
    for pid, (x0, vx) in enumerate([(8.0, 1.4), (25.0, -1.2)]):
        t = frames / 23.98
        peds.append(pd.DataFrame({"id": pid, "frame": frames, "label": "ped",
                                  "x_est": x0 + vx * t, "y_est": y_band + 0.1 * pid,
                                  "vx_est": vx, "vy_est": 0.0}))
    pd.concat(peds).to_csv(paths["ped"], index=False)
    veh = pd.concat([
        pd.DataFrame({"id": 0, "frame": frames, "label": "veh", "x_est": 13.0,
                      "y_est": (22.0 - 2.0 * frames / 23.98) if northbound
                      else (2.0 + 2.0 * frames / 23.98),
                      "psi_est": -np.pi / 2 if northbound else np.pi / 2,
                      "vel_est": 2.0}),
        pd.DataFrame({"id": 1, "frame": frames, "label": "veh", "x_est": 21.5,
                      "y_est": 5.3, "psi_est": np.pi, "vel_est": -0.004}),  # parked
        pd.DataFrame({"id": 2, "frame": frames, "label": "veh",  # on the cross street
                      "x_est": 4.0 + 5.0 * frames / 23.98, "y_est": 22.0, "psi_est": 0.0,
                      "vel_est": 5.0}),
    ])
    veh.to_csv(paths["veh"], index=False)
    return paths
