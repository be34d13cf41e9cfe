"""One clip's crosswalk geometry from its background image and its trajectories.

The image gives the kerbs (:func:`pedcli.convert.geometry.measure_kerbs`) and candidate
crosswalk bands (:mod:`pedcli.convert.stripes`); the trajectories say which band is the
crosswalk and check the rest:

- **crosswalk**: where the pedestrians cross the road centre line (along the road). With at
  least :data:`MIN_CROSSINGS` crossings, the strongest image band within
  :data:`CROSSING_TOLERANCE_M` of their median is taken (the crowds of clips 01-10 cross 0.9-1.9 m
  from the stripes' centre); if none does (stripes hidden, faded or painted over), the band
  is placed on the crossings' median with the site's stripe length
  :data:`DEFAULT_CROSSWALK_WIDTH_M`. With fewer crossings the strongest image band is taken
  unchecked; with no band either, the clip's geometry is not found (a :class:`SceneError`
  naming the clip: give it with ``--geometry``).
- **road axis**: the moving cars' direction of travel against the kerbs' direction;
- **kerbs**: the share of the moving cars' samples at the crosswalk that lie between them.

:func:`find_geometry` returns the geometry and ``geometry_source`` (how each part was found
and how well image and trajectories agree) for ``convert_report.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pedcli.convert.geometry import (
    CROSSWALK_WIDTH_BOUNDS_M,
    ROAD_WIDTH_BOUNDS_M,
    ClipGeometry,
    FloatArray,
    axis_crossings_x,
    measure_kerbs,
    read_grey,
)
from pedcli.convert.stripes import Band, candidate_bands, row_profile
from pedcli.errors import InputError, SceneError
from pedcli.frames import world_to_crosswalk
from pedcli.io.files import check_regular, read_text

MIN_CROSSINGS = 5
CROSSING_MARGIN_M = 1.0
MIN_CROSSING_SHARE = 0.5
DEFAULT_CROSSWALK_WIDTH_M = 6.0  # the site's stripes: 5.96-6.46 m in clips 01-10
KERB_ROWS_FRACTION = 0.22
MIN_KERB_ROWS = 60
MOVING_STEP_M = 0.5
AXIS_REACH_M = 8.0


@dataclass
class Finding:
    """The geometry of one clip and how it was found (``source``, for the report)."""

    geometry: ClipGeometry
    source: dict[str, Any]


def _geometry(clip: str, px_per_m: float, shape: tuple[int, int],
              kerbs: tuple[float, float, float], top: float, bottom: float) -> ClipGeometry:
    la, slope, ra = kerbs
    mid = (top + bottom) / 2.0
    return ClipGeometry(clip=clip, px_per_m=px_per_m, image_width_px=int(shape[1]),
                        image_height_px=int(shape[0]), left_kerb_px=la + slope * mid,
                        right_kerb_px=ra + slope * mid, band_top_px=top, band_bottom_px=bottom,
                        kerb_slope=slope)


def crossing_points(geom: ClipGeometry, pedestrians: pd.DataFrame) -> FloatArray:
    """Along-road x (m, crosswalk frame of ``geom``) where tracks cross the road centre line.

    ``pedestrians``: ``pedestrian_id, x, y`` in the dataset frame.
    """
    return axis_crossings_x(pedestrians, "pedestrian_id", geom.origin_xy_m,
                            geom.road_heading_rad)


def vehicle_axis_rad(geom: ClipGeometry, vehicles: pd.DataFrame) -> float | None:
    """The moving cars' axis of travel on the road near the crosswalk (rad, in [0, pi)).

    From every step of at least :data:`MOVING_STEP_M` of each car while it is between the
    kerbs, from :data:`AXIS_REACH_M` before the crosswalk (up the image) to its far edge
    (the intersection below it, where cars turn, is left out): the mean of the doubled step
    angles in the dataset frame (an axis, not a direction), weighted by step length. None
    without such steps.
    """
    sx = sy = 0.0
    for _, g in vehicles.groupby("vehicle_id", sort=False):
        x, y = g["x"].to_numpy(), g["y"].to_numpy()
        cx, cy = world_to_crosswalk(x, y, geom.origin_xy_m, geom.road_heading_rad)
        on = ((np.abs(cy) <= geom.road_width_m / 2) & (cx >= -AXIS_REACH_M)
              & (cx <= geom.crosswalk_width_m / 2))
        x, y = x[on], y[on]
        keep = [0] if len(x) else []
        for i in range(1, len(x)):
            if math.hypot(x[i] - x[keep[-1]], y[i] - y[keep[-1]]) >= MOVING_STEP_M:
                keep.append(i)
        dx, dy = np.diff(x[keep]), np.diff(y[keep])
        ang = np.arctan2(dy, dx)
        w = np.hypot(dx, dy)
        sx += float(np.sum(w * np.cos(2 * ang)))
        sy += float(np.sum(w * np.sin(2 * ang)))
    if sx == 0.0 and sy == 0.0:
        return None
    return (math.atan2(sy, sx) / 2.0) % math.pi


def _vehicles_between_kerbs(geom: ClipGeometry, vehicles: pd.DataFrame) -> float | None:
    if vehicles.empty:
        return None
    x, y = world_to_crosswalk(vehicles["x"].to_numpy(), vehicles["y"].to_numpy(),
                              geom.origin_xy_m, geom.road_heading_rad)
    at = np.abs(x) <= geom.crosswalk_width_m / 2
    if not at.any():
        return None
    return float(np.mean(np.abs(y[at]) <= geom.road_width_m / 2))


def _kerbs(grey: FloatArray, rows_end: int, clip: str, px_per_m: float,
           source: str | Path | None) -> tuple[float, float, float]:
    kerbs = measure_kerbs(grey, rows_end)
    lo, hi = ROAD_WIDTH_BOUNDS_M
    if kerbs is None:
        raise SceneError(f"clip {clip}: the kerbs were not found in the background image; "
                         "give the clip's geometry with --geometry", source)
    la, slope, ra = kerbs
    width = (ra - la) * math.cos(math.atan(slope)) / px_per_m
    if not lo <= width <= hi:
        raise SceneError(f"clip {clip}: kerb-to-kerb width measured in the background image "
                         f"is {width:.2f} m, outside {lo}-{hi} m: the kerbs were not found; "
                         "give the clip's geometry with --geometry", source)
    return kerbs


def _along_m(row: float, slope: float, px_per_m: float) -> float:
    """Distance (m) along the kerbs from image row 0 to ``row``."""
    return row * math.sqrt(1.0 + slope * slope) / px_per_m


def _choose_band(bands: list[Band], slope: float, crossings: FloatArray,
                 px_per_m: float) -> tuple[float, float, str]:
    """(top, bottom, method) of the crosswalk band, rows of the image.

    ``crossings``: along-road positions (m from row 0) where pedestrians cross.
    """
    if len(crossings) >= MIN_CROSSINGS:
        def share(b: Band) -> float:  # crossings within 1 m of the band
            lo = _along_m(b.top_px, slope, px_per_m) - CROSSING_MARGIN_M
            hi = _along_m(b.bottom_px, slope, px_per_m) + CROSSING_MARGIN_M
            return float(np.mean((crossings >= lo) & (crossings <= hi)))

        ok = [b for b in bands if share(b) >= MIN_CROSSING_SHARE]
        if ok:
            best = max(ok, key=share)
            return (best.top_px, best.bottom_px,
                    "image stripes, confirmed by the pedestrians' crossings")
        med = float(np.median(crossings))
        centre = med * px_per_m / math.sqrt(1.0 + slope * slope)
        half = DEFAULT_CROSSWALK_WIDTH_M * px_per_m / 2
        return (centre - half, centre + half,
                "pedestrians' crossings (no image band holds them), site's stripe length")
    if bands:
        return bands[0].top_px, bands[0].bottom_px, "image stripes (too few crossings to check)"
    raise SceneError(f"the zebra stripes were not found in the background image and only "
                     f"{len(crossings)} pedestrian(s) cross the road (need {MIN_CROSSINGS})")


def find_geometry(grey: FloatArray, px_per_m: float, clip: str, pedestrians: pd.DataFrame,
                  vehicles: pd.DataFrame, source: str | Path | None = None) -> Finding:
    """Measure and check one clip's geometry (module docstring); ``vehicles``: moving ones.

    Raises :class:`SceneError` naming the clip when kerbs or crosswalk cannot be found.
    """
    H = grey.shape[0]
    kerbs = _kerbs(grey, max(int(H * KERB_ROWS_FRACTION), MIN_KERB_ROWS), clip, px_per_m,
                   source)
    bands = candidate_bands(row_profile(grey, *_at_row0(kerbs)), px_per_m)
    # crossings in the frame of the kerbs with its origin at image row 0 (direction down)
    crossings = crossing_points(_geometry(clip, px_per_m, grey.shape, kerbs, 0.0, 0.0),
                                pedestrians)
    try:
        top, bottom, method = _choose_band(bands, kerbs[1], crossings, px_per_m)
    except SceneError as exc:
        raise SceneError(f"clip {clip}: {exc.message}; give the clip's geometry with "
                         "--geometry", source) from None
    kerb_rows = f"top {100 * KERB_ROWS_FRACTION:.0f} % of the image"
    geom = _geometry(clip, px_per_m, grey.shape, kerbs, top, bottom)
    return Finding(geom, _source(geom, method, kerb_rows, bands, crossings, vehicles))


def override_geometry(clip: str, px_per_m: float, image_shape: tuple[int, int],
                      given: dict[str, Any]) -> ClipGeometry:
    """The clip's geometry from a ``--geometry`` entry (dataset frame, metres).

    ``given``: ``origin_xy_m`` (crosswalk centre on the road centre line),
    ``road_width_m``, ``crosswalk_width_m`` and optionally ``road_heading_rad`` (the road's
    axis; default along the image's vertical). Which way x points is still the clip's
    traffic direction.
    """
    heading = float(given.get("road_heading_rad", math.pi / 2))
    if math.sin(heading) < 0:  # the axis, pointing down the image
        heading += math.pi
    if abs(math.sin(heading)) < 0.5:
        raise SceneError(f"clip {clip}: road_heading_rad {heading:.3f} is more than 60 degrees "
                         "from the image's vertical; the DUT road runs along it")
    slope = math.cos(heading) / math.sin(heading)
    u, v = (float(c) * px_per_m for c in given["origin_xy_m"])
    half = float(given["road_width_m"]) * px_per_m / math.cos(math.atan(slope)) / 2
    half_cw = float(given["crosswalk_width_m"]) * px_per_m / 2
    return ClipGeometry(clip=clip, px_per_m=px_per_m, image_width_px=int(image_shape[1]),
                        image_height_px=int(image_shape[0]), left_kerb_px=u - half,
                        right_kerb_px=u + half, band_top_px=v - half_cw,
                        band_bottom_px=v + half_cw, kerb_slope=slope)


OVERRIDE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "additionalProperties": {
        "type": "object",
        "additionalProperties": False,
        "required": ["origin_xy_m", "road_width_m", "crosswalk_width_m"],
        "properties": {
            "origin_xy_m": {"type": "array", "items": {"type": "number"}, "minItems": 2,
                            "maxItems": 2},
            "road_width_m": {"type": "number", "exclusiveMinimum": 0},
            "crosswalk_width_m": {"type": "number", "exclusiveMinimum": 0},
            "road_heading_rad": {"type": "number"},
        },
    },
}


def read_overrides(path: str | Path) -> dict[str, dict[str, Any]]:
    """``--geometry FILE``: per-clip geometry (YAML mapping: session id or clip name -> entry).

    Validated with JSON Schema; a bad file is one :class:`InputError` naming the key.
    """
    import jsonschema
    import yaml

    from pedcli.io.yamlio import load_yaml, yaml_problem

    p = Path(path)
    check_regular(p)
    if not p.is_file():
        raise InputError("no such geometry file", p)
    try:
        data = load_yaml(read_text(p)) or {}
    except RecursionError:
        raise InputError("not a readable YAML file: nested too deeply", p) from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable YAML file: {yaml_problem(exc)}", p) from None
    err = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(OVERRIDE_SCHEMA).iter_errors(data))
    if err is not None:
        key = ".".join(str(k) for k in err.absolute_path) or "(top level)"
        raise InputError(f"{key}: {err.message}", p)
    return {str(k): v for k, v in data.items()}


def _at_row0(kerbs: tuple[float, float, float]) -> tuple[float, float, float]:
    la, slope, ra = kerbs
    return la, ra, slope


def _source(geom: ClipGeometry, method: str, kerb_rows: str, bands: list[Band],
            crossings: FloatArray, vehicles: pd.DataFrame) -> dict[str, Any]:
    """``geometry_source`` of the report: methods, image candidates, agreement.

    ``crossings``: along-road positions (m from image row 0) of the centre-line crossings.
    """
    axis = vehicle_axis_rad(replace(geom, direction=1), vehicles)
    kerb_axis = math.atan2(1.0, geom.kerb_slope) % math.pi
    d_axis = None if axis is None else math.degrees(
        abs((axis - kerb_axis + math.pi / 2) % math.pi - math.pi / 2))
    rel = crossings - _along_m(geom.band_centre_row_px, geom.kerb_slope, geom.px_per_m)
    half = geom.crosswalk_width_m / 2
    lo, hi = CROSSWALK_WIDTH_BOUNDS_M
    return {
        "kerbs": f"background image, {kerb_rows}",
        "road_axis": "background image (kerbs)",
        "crosswalk": method,
        "image_bands": [{"top_px": b.top_px, "bottom_px": b.bottom_px,
                         "width_m": (b.bottom_px - b.top_px) / geom.px_per_m,
                         "contrast": b.contrast} for b in bands],
        "agreement": {
            "road_axis_kerbs_vs_vehicles_deg": d_axis,
            "crossings": len(rel),
            "crossings_median_minus_crosswalk_centre_m":
                float(np.median(rel)) if len(rel) else None,
            "crossings_within_1m_of_crosswalk":
                float(np.mean(np.abs(rel) <= half + 1.0)) if len(rel) else None,
            "vehicles_between_kerbs_at_crosswalk":
                _vehicles_between_kerbs(replace(geom, direction=1), vehicles),
            "crosswalk_width_within_bounds": bool(lo <= geom.crosswalk_width_m <= hi),
        },
    }


def measure_grey(grey: FloatArray, px_per_m: float, clip: str,
                 source: str | Path | None = None) -> ClipGeometry:
    """Kerbs and the strongest crosswalk band of a grey image, without trajectories.

    :func:`find_geometry` with no pedestrians (method: :mod:`pedcli.convert.geometry`);
    :class:`SceneError` when the kerbs or the stripes are not found.
    """
    empty = pd.DataFrame({"pedestrian_id": [], "x": [], "y": []})
    return find_geometry(grey, px_per_m, clip, empty, empty.rename(
        columns={"pedestrian_id": "vehicle_id"}), source).geometry


def measure_background(png: str | Path, px_per_m: float, clip: str) -> ClipGeometry:
    """Measure one clip's geometry from its background image (:mod:`pedcli.convert.geometry`)."""
    return measure_grey(read_grey(png), px_per_m, clip, png)
