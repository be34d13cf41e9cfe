"""Geometry from image + trajectories on perturbed shared clips; overrides; bad clips.

The perturbations are what a hidden clip may hold: a car (or two) standing on the crosswalk
in the background image, blur, faded or missing stripes, another crop, an inverted ratio
file. The geometry must come out (or be a clear error naming the clip), never an internal
error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.ndimage import gaussian_filter

from pedcli.convert.combine import find_geometry, measure_grey
from pedcli.convert.dut import (
    PED_COLUMNS,
    VEH_COLUMNS,
    _parked_ids,
    convert_dut,
    find_clips,
    read_track_csv,
)
from pedcli.convert.geometry import ClipGeometry, read_grey, read_px_per_m
from pedcli.errors import InputError, PedcliError, SceneError
from tests.convert.synthetic import write_clip


def _clip(shared_data: Path, nn: str):
    f = next(c for c in find_clips(shared_data / "dut") if c.clip == f"intersection_{nn}")
    ped = read_track_csv(f.ped_csv, PED_COLUMNS)
    veh = read_track_csv(f.veh_csv, VEH_COLUMNS)
    veh = veh[~veh["id"].isin(_parked_ids(veh))]
    peds = pd.DataFrame({"pedestrian_id": ped["id"], "x": ped["x_est"], "y": ped["y_est"]})
    vehs = pd.DataFrame({"vehicle_id": veh["id"], "x": veh["x_est"], "y": veh["y_est"]})
    return read_grey(f.background_png), read_px_per_m(f.ratio_txt), peds, vehs


def _car(img: np.ndarray, row: int, col: int, px_per_m: float, shade: float) -> None:
    """A car along the road (2 m wide, 4.5 m long) painted into the image."""
    img[row:row + int(4.5 * px_per_m), col:col + int(2.0 * px_per_m)] = shade


def _perturbed(g: np.ndarray, geom: ClipGeometry, r: float) -> dict[str, tuple[np.ndarray, int]]:
    """name -> (image, rows cropped off the top)."""
    left, right = int(geom.left_kerb_px), int(geom.right_kerb_px)
    top, bottom = int(geom.band_top_px), int(geom.band_bottom_px)
    w = right - left
    out: dict[str, tuple[np.ndarray, int]] = {}
    x = g.copy()
    _car(x, top + 20, left + int(0.3 * w), r, 0.15)
    out["car on the crosswalk"] = (x, 0)
    x = g.copy()
    _car(x, top - 30, left + int(0.15 * w), r, 0.8)
    _car(x, top + 60, left + int(0.4 * w), r, 0.2)
    out["two cars"] = (x, 0)
    out["blurred"] = (gaussian_filter(g, 3), 0)
    crop = int(0.15 * g.shape[0])
    out["cropped at the top"] = (g[crop:], crop)
    out["cropped at the bottom"] = (g[: int(0.75 * g.shape[0])], 0)
    asphalt = np.median(g[bottom + 20:bottom + 80, left:right])
    x = g.copy()
    x[top:bottom, left:right] = asphalt + 0.3 * (x[top:bottom, left:right] - asphalt)
    out["faded stripes"] = (x, 0)
    return out


@pytest.mark.parametrize("nn", ["04", "09"])
def test_perturbed_backgrounds_give_the_crosswalk(shared_data: Path, nn: str) -> None:
    g, r, peds, vehs = _clip(shared_data, nn)
    base = find_geometry(g, r, nn, peds, vehs)
    assert base.source["crosswalk"].startswith("image stripes, confirmed")
    for name, (img, crop) in _perturbed(g, base.geometry, r).items():
        shift = crop / r  # cropping the top moves the dataset frame's origin
        f = find_geometry(img, r, nn, peds.assign(y=peds["y"] - shift),
                          vehs.assign(y=vehs["y"] - shift))
        centre = (f.geometry.band_centre_row_px + crop - base.geometry.band_centre_row_px) / r
        kerb = (f.geometry.left_kerb_px - base.geometry.left_kerb_px) / r
        tol = 2.7 if name == "faded stripes" else 0.6  # faded: the crowd's crossings
        assert abs(centre) <= tol, (name, centre, f.source["crosswalk"])
        assert abs(kerb) <= 0.6, (name, kerb)
        assert abs(f.geometry.road_width_m - base.geometry.road_width_m) <= 0.6, name


def test_stripes_painted_over_fall_back_to_the_crossings(shared_data: Path) -> None:
    g, r, peds, vehs = _clip(shared_data, "04")
    base = find_geometry(g, r, "04", peds, vehs).geometry
    x = g.copy()
    t, b = int(base.band_top_px), int(base.band_bottom_px)
    lo, hi = int(base.left_kerb_px), int(base.right_kerb_px)
    x[t:b, lo:hi] = np.median(g[b + 20:b + 80, lo:hi])
    f = find_geometry(x, r, "04", peds, vehs)
    assert f.source["crosswalk"].startswith("pedestrians' crossings")
    # the crowd crosses about 2 m south of the stripes' centre (docs/dut.md)
    assert 0.0 < (f.geometry.band_centre_row_px - base.band_centre_row_px) / r < 3.0
    assert f.source["agreement"]["crossings"] > 40


def test_no_stripes_and_few_crossings_is_an_error_naming_the_clip() -> None:
    rng = np.random.default_rng(1)
    img = np.full((700, 800), 0.45) + rng.normal(0, 0.005, (700, 800))
    img[:, :300] = 0.62
    img[:, 298:302] = 0.85
    img[:, 660:] = 0.6
    empty = pd.DataFrame({"pedestrian_id": [], "x": [], "y": []})
    with pytest.raises(SceneError, match=r"clip 07: the zebra stripes were not found.*"
                                         r"--geometry"):
        find_geometry(img, 28.0, "07", empty, empty.rename(columns={"pedestrian_id":
                                                                     "vehicle_id"}))
    with pytest.raises(SceneError):  # measure_grey: the same, never a ValueError
        measure_grey(img, 28.0, "07")


def test_measure_grey_never_ends_in_an_internal_error() -> None:
    rng = np.random.default_rng(3)
    for img in (np.zeros((300, 300)), np.ones((300, 300)), rng.random((300, 300)),
                np.tile(np.linspace(0, 1, 300), (300, 1))):
        with pytest.raises(SceneError):
            measure_grey(img, 28.0, "x")


def test_inverted_ratio_file_is_named_as_such(tmp_path: Path) -> None:
    paths = write_clip(tmp_path / "dut", "07")
    paths["ratio"].write_text(f"{1 / 28.0}\n")
    with pytest.raises(InputError, match=r"ratio_pixel2meter\.txt: the ratio 0\.0357143 looks "
                                         r"inverted.*fits 28 px/m"):
        convert_dut(tmp_path / "dut", tmp_path / "out")
    paths["ratio"].write_text("2800\n")
    with pytest.raises(InputError, match=r"ratio_pixel2meter\.txt: the ratio 2800 px/m does "
                                         "not fit"):
        convert_dut(tmp_path / "dut", tmp_path / "out")


def test_geometry_file_replaces_the_measurement(tmp_path: Path) -> None:
    write_clip(tmp_path / "dut", "07")
    geo = tmp_path / "geometry.yaml"
    geo.write_text("dut-07:\n  origin_xy_m: [17.0, 10.0]\n  road_width_m: 12.0\n"
                   "  crosswalk_width_m: 5.0\n")
    convert_dut(tmp_path / "dut", tmp_path / "out", geometry=geo)
    scene = json.loads((tmp_path / "out" / "dut-07" / "scene.json").read_text())
    assert scene["crosswalk"]["origin_xy"] == pytest.approx([17.0, 10.0])
    assert scene["crosswalk"]["width_m"] == pytest.approx(5.0)
    assert scene["road"]["lanes"] * scene["road"]["lane_width_m"] == pytest.approx(12.0)
    rep = json.loads((tmp_path / "out" / "convert_report.json").read_text())
    assert rep["clips"][0]["geometry_source"]["crosswalk"] == "--geometry"
    assert rep["geometry_file"] == str(geo)
    for text, key in (("dut-99:\n  origin_xy_m: [1, 2]\n  road_width_m: 1\n"
                       "  crosswalk_width_m: 1\n", "dut-99: names no clip"),
                      ("dut-07:\n  origin_xy_m: [1]\n  road_width_m: 1\n"
                       "  crosswalk_width_m: 1\n", "dut-07.origin_xy_m"),
                      ("dut-07:\n  road_width_m: 12\n  crosswalk_width_m: 5\n",
                       "'origin_xy_m' is a required property"),
                      ("dut-07: [\n", "not a readable YAML")):
        geo.write_text(text)
        with pytest.raises(InputError, match=key) as exc:
            convert_dut(tmp_path / "dut", tmp_path / "out2", geometry=geo)
        assert str(geo) in str(exc.value) and "\n" not in str(exc.value)


def test_skip_bad_clips_leaves_them_out_and_lists_them(tmp_path: Path, cli) -> None:
    write_clip(tmp_path / "dut", "07")
    bad = write_clip(tmp_path / "dut", "08")
    import matplotlib.image as mpimg

    mpimg.imsave(bad["png"], np.full((700, 800), 0.5), cmap="gray", vmin=0, vmax=1)
    (tmp_path / "dut" / "intersection_09_traj_ped_filtered.csv").write_text("id\n")
    with pytest.raises(PedcliError, match="intersection_09 is incomplete"):
        convert_dut(tmp_path / "dut", tmp_path / "out")
    (tmp_path / "dut" / "intersection_09_traj_ped_filtered.csv").unlink()
    with pytest.raises(SceneError, match="clip intersection_08: "):
        convert_dut(tmp_path / "dut", tmp_path / "out")
    assert not (tmp_path / "out").exists()
    (tmp_path / "dut" / "intersection_09_traj_ped_filtered.csv").write_text("id\n")
    res = cli("convert", "dut", tmp_path / "dut", "--out", tmp_path / "out", "--skip-bad-clips")
    assert res.code == 0, res.err
    rep = json.loads((tmp_path / "out" / "convert_report.json").read_text())
    assert [c["session_id"] for c in rep["clips"]] == ["dut-07"]
    assert [s["session_id"] for s in rep["skipped_clips"]] == ["dut-08", "dut-09"]
    assert "kerbs were not found" in rep["skipped_clips"][0]["reason"]
    assert "skipped dut-08" in res.out + res.err
    assert not (tmp_path / "out" / "dut-08").exists()
