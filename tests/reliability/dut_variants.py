"""DUT-like clips that the shared clips 01-10 are not: variants written as clips 11-17.

The hidden checks run ``pipelines/dut.yaml`` on clips 11-17 of the same site. Each variant
here takes a shared clip and changes one thing such a clip may differ in:

- ``11``: half the frame rate (every second frame kept; frame numbers keep their step);
- ``12``: the drone lower (background image and pixel-to-metre ratio x 1.25; metres kept);
- ``13``: no optional columns (``vx_est, vy_est`` of the pedestrians, ``psi_est`` of the cars);
- ``14``: a crowd (the pedestrians three times, shifted 0.4 m and 2 s, new ids);
- ``15``: forty one-frame pedestrian tracks added (detections seen once);
- ``16``: frame numbers from 100000, rows shuffled, CRLF line ends;
- ``17``: no car at all (a header-only vehicles file).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

Edit = Callable[[pd.DataFrame, pd.DataFrame], tuple[pd.DataFrame, pd.DataFrame]]


def _files(folder: Path, nn: str) -> dict[str, Path]:
    stem = folder / f"intersection_{nn}"
    return {"ped": Path(f"{stem}_traj_ped_filtered.csv"),
            "veh": Path(f"{stem}_traj_veh_filtered.csv"),
            "ratio": Path(f"{stem}_ratio_pixel2meter.txt"),
            "png": Path(f"{stem}_background_GSOC.png")}


def _half_rate(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    return ped[ped["frame"] % 2 == 1], veh[veh["frame"] % 2 == 1]


def _no_optional(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    return ped.drop(columns=["vx_est", "vy_est"]), veh.drop(columns=["psi_est"])


def _crowd(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    step = int(ped["id"].max()) + 1
    copies = [ped]
    for k in (1, 2):
        c = ped.copy()
        c["id"] = c["id"] + k * step
        c["x_est"] = c["x_est"] + 0.4 * k
        c["frame"] = c["frame"] + 48 * k  # 2 s later
        copies.append(c)
    return pd.concat(copies, ignore_index=True), veh


def _one_frame(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    rng = np.random.default_rng(15)
    pick = ped.iloc[rng.choice(len(ped), 40, replace=False)].copy()
    pick["id"] = int(ped["id"].max()) + 1 + np.arange(40)
    return pd.concat([ped, pick], ignore_index=True), veh


def _offset_shuffled(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    out = []
    for df in (ped, veh):
        d = df.copy()
        d["frame"] = d["frame"] + 100_000
        out.append(d.sample(frac=1.0, random_state=16))
    return out[0], out[1]


def _no_cars(ped: pd.DataFrame, veh: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    return ped, veh.iloc[0:0]


# variant clip -> (shared clip it comes from, edit, image and ratio scale)
VARIANTS: dict[str, tuple[str, Edit | None, float]] = {
    "11": ("03", _half_rate, 1.0),
    "12": ("06", None, 1.25),
    "13": ("07", _no_optional, 1.0),
    "14": ("08", _crowd, 1.0),
    "15": ("09", _one_frame, 1.0),
    "16": ("10", _offset_shuffled, 1.0),
    "17": ("02", _no_cars, 1.0),
}


def _scaled_png(src: Path, dst: Path, scale: float) -> None:
    from PIL import Image

    with Image.open(src) as img:
        size = (round(img.width * scale), round(img.height * scale))
        img.resize(size, Image.Resampling.BILINEAR).save(dst)


def write_variants(shared_dut: Path, out: Path, only: list[str] | None = None) -> list[str]:
    """Write the variant clips (``only``: some of them) into ``out``; return their numbers."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for nn, (src_nn, edit, scale) in VARIANTS.items():
        if only is not None and nn not in only:
            continue
        src, dst = _files(shared_dut, src_nn), _files(out, nn)
        ped, veh = pd.read_csv(src["ped"]), pd.read_csv(src["veh"])
        if edit is not None:
            ped, veh = edit(ped, veh)
        crlf = "\r\n" if nn == "16" else "\n"
        ped.to_csv(dst["ped"], index=False, lineterminator=crlf)
        veh.to_csv(dst["veh"], index=False, lineterminator=crlf)
        ratio = float(src["ratio"].read_text().strip())
        dst["ratio"].write_text(f"{ratio * scale!r}\n")
        if scale == 1.0:
            shutil.copyfile(src["png"], dst["png"])
        else:
            _scaled_png(src["png"], dst["png"], scale)
        written.append(nn)
    return written
