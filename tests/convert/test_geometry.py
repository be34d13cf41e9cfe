"""Measuring the crosswalk geometry from a background image (synthetic and real clips)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.convert.combine import measure_background, measure_grey
from pedcli.convert.dut import SITE_FILE
from pedcli.convert.geometry import (
    ClipGeometry,
    check_clip,
    read_px_per_m,
    traffic_direction,
)
from pedcli.errors import InputError, SceneError
from tests.convert import synthetic as syn


@pytest.mark.parametrize("slope", [0.0, 0.02, -0.025])
def test_measures_drawn_kerbs_and_stripes(slope: float) -> None:
    grey = syn.background(slope).mean(axis=2)
    g = measure_grey(grey, syn.PX_PER_M, "synthetic")
    assert g.left_kerb_px == pytest.approx(syn.LEFT_KERB_PX, abs=2.5)
    # the right kerb is a step: the brightness change lies half a pixel before it
    assert g.right_kerb_px == pytest.approx(syn.RIGHT_KERB_PX, abs=2.5)
    assert g.band_top_px == pytest.approx(syn.BAND_TOP_PX, abs=3)
    assert g.band_bottom_px == pytest.approx(syn.BAND_BOTTOM_PX, abs=3)
    assert g.kerb_slope == pytest.approx(slope, abs=0.01)
    assert g.road_heading_rad == pytest.approx(math.atan2(1.0, slope), abs=0.01)
    w_px = (syn.RIGHT_KERB_PX - syn.LEFT_KERB_PX) * math.cos(math.atan(slope))
    assert g.road_width_m == pytest.approx(w_px / syn.PX_PER_M, abs=0.2)  # 2 x 2.5 px
    assert g.crosswalk_width_m == pytest.approx(170 / syn.PX_PER_M, abs=0.2)
    ox, oy = g.origin_xy_m
    assert ox == pytest.approx((syn.LEFT_KERB_PX + syn.RIGHT_KERB_PX) / 2 / syn.PX_PER_M,
                               abs=0.1)
    assert oy == pytest.approx((syn.BAND_TOP_PX + syn.BAND_BOTTOM_PX) / 2 / syn.PX_PER_M,
                               abs=0.1)


def test_image_without_stripes_or_road_is_refused(tmp_path: Path) -> None:
    grey = np.full((600, 700), 0.5)
    with pytest.raises(SceneError, match="not found"):
        measure_grey(grey, 28.0, "flat", tmp_path / "flat.png")


def test_bad_ratio_and_image_files_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "r.txt"
    bad.write_text("twenty-eight")
    with pytest.raises(InputError, match=r"r\.txt: expected one number"):
        read_px_per_m(bad)
    bad.write_text("-3")
    with pytest.raises(InputError, match="positive"):
        read_px_per_m(bad)
    png = tmp_path / "x.png"
    png.write_text("not a png")
    with pytest.raises(InputError, match=r"x\.png: not a readable PNG"):
        measure_background(png, 28.0, "x")
    with pytest.raises(InputError, match="missing background image"):
        measure_background(tmp_path / "none.png", 28.0, "x")


def _geom() -> ClipGeometry:
    return ClipGeometry("g", 10.0, 300, 300, left_kerb_px=100.0, right_kerb_px=200.0,
                        band_top_px=120.0, band_bottom_px=180.0, kerb_slope=0.0)


def test_check_counts_crossings_in_the_band() -> None:
    g = _geom()  # origin (15, 15) m, heading +pi/2, road 10 m, crosswalk 6 m
    t = np.linspace(0, 1, 20)
    peds = pd.concat([
        pd.DataFrame({"pedestrian_id": "a", "x": 9 + 12 * t, "y": 15.5}),  # in the band
        pd.DataFrame({"pedestrian_id": "b", "x": 21 - 12 * t, "y": 20.0}),  # 5 m downstream
        pd.DataFrame({"pedestrian_id": "c", "x": 9.0 + 0 * t, "y": 15.0}),  # never crosses
    ])
    veh = pd.DataFrame({"vehicle_id": "v", "x": 13.0, "y": 5 + 20 * t})
    chk = check_clip(g, peds, veh)
    cp = chk["crossing_points"]
    assert cp["n"] == 2
    assert cp["share_in_band"] == 0.5
    # crosswalk frame x = world y - 15 (heading +pi/2)
    assert cp["median_x_m"] == pytest.approx((0.5 + 5.0) / 2)
    va = chk["vehicles_at_crosswalk"]
    assert va["share_between_kerbs"] == 1.0
    assert va["direction_at_crosswalk"] == {"v": 1}


def test_traffic_direction_is_the_majority_past_the_crosswalk() -> None:
    g = _geom()
    t = np.linspace(0, 1, 20)
    south = pd.DataFrame({"vehicle_id": "s", "x": 13.0, "y": 5 + 20 * t})
    north = pd.DataFrame({"vehicle_id": "n", "x": 16.0, "y": 25 - 20 * t})
    north2 = north.assign(vehicle_id="n2")
    cross = pd.DataFrame({"vehicle_id": "c", "x": 5 + 20 * t, "y": 26.0})  # cross street
    assert traffic_direction(g, pd.concat([south, cross])) == (1, {"s": 1})
    assert traffic_direction(g, pd.concat([south, north, north2]))[0] == -1
    assert traffic_direction(g, pd.concat([south, north]))[0] == 1  # tie: down the image
    assert traffic_direction(g, cross) == (1, {})
    up = replace(g, direction=-1)
    assert up.road_heading_rad == pytest.approx(-math.pi / 2)
    assert up.origin_xy_m == g.origin_xy_m
    chk = check_clip(up, pd.DataFrame({"pedestrian_id": [], "x": [], "y": []}),
                     pd.concat([south, north]))
    assert chk["vehicles_at_crosswalk"]["against_heading"] == ["s"]


def test_site_file_matches_the_measurement_of_every_shared_clip(shared_data: Path) -> None:
    site = json.loads(SITE_FILE.read_text())
    dut = shared_data / "dut"
    assert len(site["clips"]) == 10
    for sid, rec in site["clips"].items():
        clip = rec["clip"]
        r = read_px_per_m(dut / f"{clip}_ratio_pixel2meter.txt")
        g = measure_background(dut / f"{clip}_background_GSOC.png", r, clip)
        stored = rec["geometry"]
        assert g.origin_xy_m == pytest.approx(stored["origin_xy_m"], abs=1e-3), sid
        assert g.crosswalk_width_m == pytest.approx(stored["crosswalk_width_m"], abs=1e-3)
        # the site: 12.7-12.9 m kerb to kerb, 6.0-6.5 m stripes, heading within 2 deg
        assert 12.6 < g.road_width_m < 13.0, sid
        assert 5.9 < g.crosswalk_width_m < 6.5, sid
        assert abs(g.road_heading_rad - math.pi / 2) < math.radians(2), sid
        heading = replace(g, direction=stored["direction"]).road_heading_rad
        assert heading == pytest.approx(stored["road_heading_rad"], abs=1e-3)


@pytest.mark.parametrize("raw", [b"\xef\xbb\xbf28.25\n", b"28.25\r\n", b"  28.25  \n\n", b"28.25"],
                         ids=["utf-8 BOM", "CRLF", "spaces and blank lines", "no line break"])
def test_ratio_file_written_by_other_tools_is_read(tmp_path: Path, raw: bytes) -> None:
    # a BOM (Windows editors) was "expected one number, found '\ufeff28.25'"
    ratio = tmp_path / "intersection_11_ratio_pixel2meter.txt"
    ratio.write_bytes(raw)
    assert read_px_per_m(ratio) == 28.25
