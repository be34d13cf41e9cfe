"""The DUT site's crosswalk geometry, measured per clip from its background image.

Frames
------
*Image*: column ``u`` to the right, row ``v`` down, in pixels of
``intersection_NN_background_GSOC.png``. *Dataset (world)*: ``x_est = u / px_per_m``,
``y_est = v / px_per_m`` (metres; x to the right, y down the image), where ``px_per_m`` is
the clip's ``intersection_NN_ratio_pixel2meter.txt``. This was established by overlaying the
trajectories on the images (docs/dut.md): pedestrians cross on the zebra stripes, moving cars
stay between the kerbs, and the two parked cars' tracks sit on the parked cars. The drone's
framing differs between clips (the crosswalk centre moves by up to 3 m in the dataset frame),
so every clip gets its own geometry.

Measurement (:func:`pedcli.convert.combine.measure_background`)
---------------------------------------------------------------
The road runs along the image's vertical axis, the zebra crossing across it.

1. Kerbs, from the rows above the crossing (the top 22 % of the image), in bands of 30 rows:
   the left kerb is the strongest bright-to-dark step of the (5-column smoothed) brightness
   profile in the left half (the light kerb stone between the plaza and the asphalt; a step
   survives blur where the stone's brightest column does not); the right kerb is the
   strongest dark-to-bright step in 50-85 % of the width (asphalt to the red brick
   sidewalk). A straight line (column against row) is fitted to the left kerb's band
   positions after discarding bands more than 6 px from their median (a car or a tree in the
   band); the right kerb, a less crisp edge, gets the same direction and the median offset
   of its inlying bands. The fitted tilt (within 2 degrees of the image's vertical in
   the ten clips) gives the road heading.
2. Crossing band: the zebra stripes by a matched filter over the rows between the kerbs
   (:mod:`pedcli.convert.stripes`; robust to a car standing on them, faded or blurred
   stripes), and which candidate band is the crosswalk decided with the pedestrians'
   crossings, or placed on them where the image shows none
   (:mod:`pedcli.convert.combine`).
3. The crosswalk origin is the centre of the band on the road centre line (midway between the
   kerbs at the band's centre row); the road heading is the kerbs' mean direction pointing
   down the image (about +pi/2 in the dataset frame); the road width is the kerb-to-kerb
   distance perpendicular to that direction; the crosswalk width is the band's height.

Sanity bounds (:data:`ROAD_WIDTH_BOUNDS_M`, :data:`CROSSWALK_WIDTH_BOUNDS_M`) reject a
measurement that found something else (a :class:`SceneError` naming the clip and the image).
:func:`check_ratio` checks the pixel-to-metre ratio against the image and the trajectories
before anything is measured (an inverted ratio file is named as such).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.ndimage import uniform_filter1d

from pedcli.errors import InputError
from pedcli.frames import world_to_crosswalk
from pedcli.io.files import check_regular

# Plausible sizes of this site (the ten clips measure 12.7-12.9 m and 6.0-6.4 m).
ROAD_WIDTH_BOUNDS_M = (11.0, 14.5)
CROSSWALK_WIDTH_BOUNDS_M = (4.5, 7.5)
# tracks at the ratio: within 25 % beyond the image's edges, spanning >= 25 % of it (on the
# image); within 2 image sizes beyond, spanning >= 5 % (not far off it)
RATIO_FIT = (0.25, 0.25)
RATIO_LOOSE = (2.0, 0.05)
LANES = 2  # two-way road without lane markings: one "lane" per direction, kerb to kerb

_KERB_BAND_PX = 30
_KERB_OUTLIER_PX = 6.0
# grey levels per column for an edge, not noise (clips 01-10: 0.021-0.034; blurred by 3 px:
# 0.007-0.009)
_KERB_MIN_STEP = 0.003


@dataclass(frozen=True)
class ClipGeometry:
    """One clip's measured crosswalk geometry: pixels of the background image and metres.

    Pixel values: ``left_kerb_px``/``right_kerb_px`` are kerb columns at the crossing band's
    centre row, ``band_top_px``/``band_bottom_px`` the rows of the stripes' ends,
    ``kerb_slope`` the kerbs' column change per row. Metre values are in the dataset frame.
    ``direction`` chooses which way along the road the crosswalk frame's x points (the
    direction of the clip's traffic, :func:`traffic_direction`).
    """

    clip: str
    px_per_m: float
    image_width_px: int
    image_height_px: int
    left_kerb_px: float
    right_kerb_px: float
    band_top_px: float
    band_bottom_px: float
    kerb_slope: float
    direction: int = 1  # +1: the crosswalk frame's x points down the image, -1: up

    @property
    def band_centre_row_px(self) -> float:
        return (self.band_top_px + self.band_bottom_px) / 2.0

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        """Crosswalk centre on the road centre line, dataset frame (m)."""
        u = (self.left_kerb_px + self.right_kerb_px) / 2.0
        return (u / self.px_per_m, self.band_centre_row_px / self.px_per_m)

    @property
    def road_heading_rad(self) -> float:
        """The crosswalk frame's x direction along the road, dataset frame (rad).

        About +pi/2 (down the image, southbound) for ``direction = +1``, about -pi/2 (up the
        image, northbound) for ``direction = -1``.
        """
        d = 1.0 if self.direction >= 0 else -1.0
        return math.atan2(d, d * self.kerb_slope)

    @property
    def road_width_m(self) -> float:
        """Kerb to kerb, perpendicular to the road (m)."""
        tilt = math.atan(self.kerb_slope)
        return (self.right_kerb_px - self.left_kerb_px) * math.cos(tilt) / self.px_per_m

    @property
    def crosswalk_width_m(self) -> float:
        """Length of the stripes along the road (m)."""
        return (self.band_bottom_px - self.band_top_px) / self.px_per_m

    @property
    def lane_width_m(self) -> float:
        return self.road_width_m / LANES

    def to_dict(self) -> dict[str, Any]:
        """Pixel measurements and the derived metre geometry (for dut_site.json and reports)."""
        d: dict[str, Any] = asdict(self)
        d.update(origin_xy_m=list(self.origin_xy_m), road_heading_rad=self.road_heading_rad,
                 road_width_m=self.road_width_m, crosswalk_width_m=self.crosswalk_width_m,
                 lanes=LANES, lane_width_m=self.lane_width_m)
        return d


FloatArray = npt.NDArray[np.float64]


def read_px_per_m(path: str | Path) -> float:
    """Read ``intersection_NN_ratio_pixel2meter.txt`` (one positive number, pixels per metre)."""
    p = Path(path)
    check_regular(p)
    if not p.is_file():
        raise InputError("missing pixel-to-metre ratio file", p)
    text = p.read_text(encoding="utf-8-sig", errors="replace").strip()
    try:
        ratio = float(text)
    except ValueError:
        raise InputError(f"expected one number (pixels per metre), found {text[:40]!r}",
                         p) from None
    if not math.isfinite(ratio) or ratio <= 0:
        raise InputError(f"pixels per metre must be a positive number, found {ratio}", p)
    return ratio


def read_grey(path: str | Path) -> FloatArray:
    """The background image as grey levels in [0, 1], shape (rows, columns)."""
    import matplotlib.image as mpimg

    p = Path(path)
    if not p.is_file():
        raise InputError("missing background image", p)
    try:
        img = np.asarray(mpimg.imread(p), dtype=np.float64)
    except Exception as exc:  # PIL/matplotlib raise many types for a broken image
        raise InputError(f"not a readable PNG image: {exc}", p) from exc
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    if img.ndim != 2 or min(img.shape) < 100:
        raise InputError(f"expected a colour or grey image of at least 100x100 pixels, "
                         f"found shape {img.shape}", p)
    if img.max() > 1.0:  # 16-bit or integer PNGs
        img = img / img.max()
    return img


def _fit_kerb(rows: FloatArray, cols: FloatArray) -> tuple[float, float, int]:
    """Robust line col = a + b * row; returns (a, b, bands used)."""
    keep = np.abs(cols - np.median(cols)) <= _KERB_OUTLIER_PX
    r, c = rows[keep], cols[keep]
    if len(r) < 2:
        return float(np.median(cols)), 0.0, int(keep.sum())
    b, a = np.polyfit(r, c, 1)
    return float(a), float(b), int(keep.sum())


def measure_kerbs(grey: FloatArray, rows_end: int) -> tuple[float, float, float] | None:
    """Kerb lines from rows ``0..rows_end`` (module docstring, step 1), or None.

    Returns ``(left_a, slope, right_a)``: the kerbs' columns at row 0 and their common column
    change per row. None when the rows hold fewer than two bands, the kerbs' steps are too
    weak to be edges (median below :data:`_KERB_MIN_STEP`) or they come out crossed.
    """
    H, W = grey.shape
    band_rows = np.arange(0, max(min(rows_end, H) - _KERB_BAND_PX, 1), _KERB_BAND_PX)
    centres, left, right, contrast = [], [], [], []
    lo_r, hi_r = W // 2, int(W * 0.85)
    for r0 in band_rows:
        prof = grey[r0:r0 + _KERB_BAND_PX].mean(axis=0)
        step = np.diff(uniform_filter1d(prof, 5))
        i, j = int(np.argmin(step[: W // 2])), int(lo_r + np.argmax(step[lo_r:hi_r]))
        left.append(i + 0.5)
        right.append(float(j))
        contrast.append(min(-step[i], step[j]))
        centres.append(r0 + _KERB_BAND_PX / 2.0)
    if len(centres) < 2 or hi_r - lo_r < 2 or np.median(contrast) < _KERB_MIN_STEP:
        return None
    rows = np.asarray(centres)
    la, slope, _ = _fit_kerb(rows, np.asarray(left))
    # the right kerb shares the left kerb's direction; its offset is the inliers' median
    offsets = np.asarray(right) - slope * rows
    near = np.abs(offsets - np.median(offsets)) <= _KERB_OUTLIER_PX
    ra = float(np.median(offsets[near] if near.any() else offsets))
    if not (math.isfinite(la) and math.isfinite(ra) and math.isfinite(slope)) or ra <= la:
        return None
    return la, slope, ra


def check_ratio(px_per_m: float, image_shape: tuple[int, int], x_m: np.ndarray,
                y_m: np.ndarray, ratio_path: str | Path) -> None:
    """Check that the trajectories at ``px_per_m`` fall on the image (cropped to them).

    ``x_m``, ``y_m``: every position of the clip (dataset frame, m). In clips 01-10 the
    tracks span 74-82 % of the image's width and 48-86 % of its height, inside it. Raises
    :class:`InputError` naming the ratio file when the tracks lie far off the image
    (:data:`RATIO_LOOSE`), or off it (:data:`RATIO_FIT`) while they lie on it at the
    reciprocal ratio: then the message says the file holds metres per pixel.
    """
    H, W = image_shape

    def fits(r: float, far: float, small: float) -> bool:
        u0, u1 = float(np.min(x_m)) * r, float(np.max(x_m)) * r
        v0, v1 = float(np.min(y_m)) * r, float(np.max(y_m)) * r
        inside = (u0 >= -far * W and v0 >= -far * H and u1 <= (1 + far) * W
                  and v1 <= (1 + far) * H)
        return inside and max((u1 - u0) / W, (v1 - v0) / H) >= small

    if not len(x_m) or fits(px_per_m, *RATIO_FIT) or (fits(px_per_m, *RATIO_LOOSE)
                                                      and not fits(1 / px_per_m, *RATIO_FIT)):
        return
    span = (f"the trajectories span x {np.min(x_m):.1f}..{np.max(x_m):.1f} m, "
            f"y {np.min(y_m):.1f}..{np.max(y_m):.1f} m and the image is {W}x{H} px")
    if fits(1.0 / px_per_m, *RATIO_LOOSE):
        raise InputError(f"the ratio {px_per_m:g} looks inverted: {span}, which fits "
                         f"{1.0 / px_per_m:.4g} px/m; the file must hold pixels per metre, "
                         "not metres per pixel", ratio_path)
    raise InputError(f"the ratio {px_per_m:g} px/m does not fit the clip: {span}, so at "
                     "this ratio the tracks would lie far off the image (wrong ratio file, "
                     "or the image belongs to another clip)", ratio_path)


def traffic_direction(geom: ClipGeometry, vehicles: pd.DataFrame) -> tuple[int, dict[str, int]]:
    """The direction of travel of the clip's vehicles past the crosswalk.

    ``vehicles``: ``vehicle_id, x, y`` of the moving vehicles (dataset frame, m). Each
    vehicle with samples inside the crosswalk band between the kerbs counts with the sign of
    its displacement down the image (+1) or up it (-1) while there. Returns the majority
    (+1 on a tie or without such vehicles: down the image, the site's more common
    direction) and each counted vehicle's direction.
    """
    down = replace(geom, direction=1)
    origin, heading = down.origin_xy_m, down.road_heading_rad
    dirs: dict[str, int] = {}
    for vid, g in vehicles.groupby("vehicle_id", sort=True):
        x, y = world_to_crosswalk(g["x"].to_numpy(), g["y"].to_numpy(), origin, heading)
        at = (np.abs(x) <= down.crosswalk_width_m / 2) & (np.abs(y) <= down.road_width_m / 2)
        if at.sum() >= 2:
            dirs[str(vid)] = int(np.sign(x[at][-1] - x[at][0]))
    total = sum(dirs.values())
    return (-1 if total < 0 else 1), dirs


# --- checks against the trajectories ----------------------------------------------------------

def check_clip(geom: ClipGeometry, pedestrians: pd.DataFrame,
               vehicles: pd.DataFrame) -> dict[str, Any]:
    """Check the measured geometry against the clip's own trajectories.

    ``pedestrians``: columns ``pedestrian_id, x, y`` (dataset frame, m); ``vehicles``:
    ``vehicle_id, x, y`` (moving vehicles only). Returns, in the crosswalk frame:

    - ``crossing_points``: for every pedestrian whose track crosses the road centre line,
      where along the road (x, m) it does so: count, median, quartiles, and the share
      inside the crosswalk band (|x| <= width/2) and within 1 m of it;
    - ``on_road``: of all pedestrian samples between the kerbs (1 m margin) and within 8 m
      of the crosswalk along the road, the share inside the band and the along-road
      position of the densest 0.5 m bin (where the crowd crosses);
    - ``vehicles_at_crosswalk``: of the moving vehicles' samples within the band
      (|x| <= width/2), the share between the kerbs (|y| <= road half width), and the
      vehicles' direction of travel along the road (+1 with the heading, -1 against it).
    """
    origin, heading = geom.origin_xy_m, geom.road_heading_rad
    half_cw, half_road = geom.crosswalk_width_m / 2.0, geom.road_width_m / 2.0
    xs: list[float] = []
    for _, g in pedestrians.groupby("pedestrian_id", sort=True):
        x, y = world_to_crosswalk(g["x"].to_numpy(), g["y"].to_numpy(), origin, heading)
        sign = np.sign(y)
        idx = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
        for i in idx:  # interpolate the along-road position where y changes sign
            f = y[i] / (y[i] - y[i + 1])
            xs.append(float(x[i] + f * (x[i + 1] - x[i])))
    arr = np.asarray(xs)
    crossing: dict[str, Any] = {"n": len(arr)}
    if len(arr):
        q1, med, q3 = np.percentile(arr, [25, 50, 75])
        crossing.update(
            median_x_m=float(med), q25_x_m=float(q1), q75_x_m=float(q3),
            share_in_band=float(np.mean(np.abs(arr) <= half_cw)),
            share_within_1m_of_band=float(np.mean(np.abs(arr) <= half_cw + 1.0)),
        )
    px, py = world_to_crosswalk(pedestrians["x"].to_numpy(), pedestrians["y"].to_numpy(),
                                origin, heading)
    near = (np.abs(py) <= half_road - 1.0) & (np.abs(px) <= 8.0)
    on_road: dict[str, Any] = {"samples": int(near.sum())}
    if near.any():
        counts, edges = np.histogram(px[near], bins=np.arange(-8.0, 8.01, 0.5))
        k = int(np.argmax(counts))
        on_road.update(share_in_band=float(np.mean(np.abs(px[near]) <= half_cw)),
                       densest_x_m=float((edges[k] + edges[k + 1]) / 2.0),
                       median_x_m=float(np.median(px[near])))
    veh: dict[str, Any] = {"n_vehicles": int(vehicles["vehicle_id"].nunique())
                           if len(vehicles) else 0}
    if len(vehicles):
        directions = {}
        in_band, between = 0, 0
        for vid, g in vehicles.groupby("vehicle_id", sort=True):
            x, y = world_to_crosswalk(g["x"].to_numpy(), g["y"].to_numpy(), origin, heading)
            band = np.abs(x) <= half_cw
            in_band += int(band.sum())
            between += int((np.abs(y[band]) <= half_road).sum())
            if band.any():
                dx = x[band][-1] - x[band][0]
                directions[str(vid)] = int(np.sign(dx))
        veh.update(samples_in_band=in_band,
                   share_between_kerbs=(between / in_band) if in_band else float("nan"),
                   direction_at_crosswalk=directions,
                   against_heading=sorted(k for k, v in directions.items() if v < 0))
    return {"crossing_points": crossing, "on_road": on_road, "vehicles_at_crosswalk": veh}


def axis_crossings_x(tracks: pd.DataFrame, id_column: str, origin_xy_m: tuple[float, float],
                     road_heading_rad: float) -> npt.NDArray[np.float64]:
    """Along-road x (m, crosswalk frame of ``origin_xy_m`` / ``road_heading_rad``) where each
    track of ``tracks`` (``id_column``, ``x``, ``y`` in the dataset frame) crosses the road's
    centre line, linearly interpolated between the two samples; shape (k,)."""
    xs: list[float] = []
    for _, g in tracks.groupby(id_column, sort=False):
        x, y = world_to_crosswalk(g["x"].to_numpy(), g["y"].to_numpy(), origin_xy_m,
                                  road_heading_rad)
        i = np.flatnonzero((y[:-1] >= 0) != (y[1:] >= 0))  # a sample on the line counts
        f = y[i] / (y[i] - y[i + 1])
        xs.extend((x[i] + f * (x[i + 1] - x[i])).tolist())
    return np.asarray(xs, dtype=np.float64)
