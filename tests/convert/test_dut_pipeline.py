"""One real DUT clip end to end: convert -> ingest -> features -> predict -> evaluate.

Clip 10 (31 pedestrians, 13 s, one northbound car past the crosswalk, no gaze). Skipped with
the reason when the shared data is absent.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pedcli.convert.dut import convert_dut


def _one_clip(shared_data: Path, tmp_path: Path, nn: str) -> Path:
    src = tmp_path / "dut"
    src.mkdir()
    for p in (shared_data / "dut").glob(f"intersection_{nn}_*"):
        (src / p.name).symlink_to(p)
    return src


class _VaviGapModel:
    """A logistic gap model fitted on the shared VR gaps (what predict needs of a bundle)."""

    def __init__(self, vavi_csv: Path) -> None:
        from sklearn.impute import SimpleImputer
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        from pedcli.tables import GAP_FEATURES

        df = pd.read_csv(vavi_csv)
        self.feature_names = list(GAP_FEATURES)
        self.pipeline = make_pipeline(SimpleImputer(strategy="median"), StandardScaler(),
                                      LogisticRegression())
        self.pipeline.fit(df[self.feature_names].to_numpy(float),
                          df["accepted"].astype(bool).to_numpy())
        self.t_cross_rate_per_s = 1 / 2.33  # the VR gaps' mean gap-to-crossing delay
        self.t_cross_loc_s = 0.0
        self.v_start_mean_mps = 1.4
        self.v_start_sd_mps = 0.3

    def predict_accept_proba(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self.pipeline.predict_proba(np.asarray(X, float))[:, 1])

    def accepts(self, proba: np.ndarray) -> np.ndarray:
        return np.asarray(proba) > 0.5


def test_one_clip_end_to_end(shared_data: Path, tmp_path: Path) -> None:
    from pedcli.evaluate.stage import run_evaluate
    from pedcli.features.stage import run_features
    from pedcli.ingest.core import ingest
    from pedcli.predict.stage import run_predict

    logs, tracks = tmp_path / "logs", tmp_path / "tracks"
    convert_dut(_one_clip(shared_data, tmp_path, "10"), logs)
    raw = pd.read_csv(shared_data / "dut" / "intersection_10_traj_ped_filtered.csv")

    # ingest: a session without gaze, every sample kept, the clip's geometry
    ingest([logs], tracks)
    peds = pd.read_parquet(tracks / "pedestrians.parquet")
    assert len(peds) == len(raw) and peds["pedestrian_id"].nunique() == raw["id"].nunique()
    assert len(pd.read_parquet(tracks / "gaze.parquet")) == 0
    sess = pd.read_parquet(tracks / "sessions.parquet").iloc[0]
    scene = json.loads((logs / "dut-10" / "scene.json").read_text())
    assert sess["origin_x_m"] == pytest.approx(scene["crosswalk"]["origin_xy"][0])
    assert sess["road_heading_rad"] == pytest.approx(-np.pi / 2, abs=0.02)  # northbound
    assert not sess["one_way"]
    veh = pd.read_parquet(tracks / "vehicles.parquet")
    car = veh[(veh["vehicle_id"] == "veh-2") & (veh["x_m"].abs() < 3)]
    assert len(car) > 20 and np.all(np.diff(car["x_m"].to_numpy()) > 0)  # travels in +x
    assert np.all(car["y_m"].abs() < sess["lanes"] * sess["lane_width_m"] / 2)

    # features: several pedestrians, each labelled; the car opens gaps; gaze NaN
    run_features(tracks, tmp_path / "features")
    actions = pd.read_parquet(tmp_path / "features" / "actions.parquet")
    assert actions["pedestrian_id"].nunique() == raw["id"].nunique()
    gaps = pd.read_parquet(tmp_path / "features" / "gaps.parquet")
    assert len(gaps) > 0 and gaps["gaze_ratio"].isna().all()
    assert (gaps["av_speed_mps"].dropna() < 4.0).all()  # slow campus traffic
    assert set(gaps["opening_vehicle_id"].dropna()) <= {"veh-2"}  # the only crosswalk car

    # predict + evaluate: hybrid and CV, horizons 1-5 s, every pedestrian on its own
    model = _VaviGapModel(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    summary = run_predict(tracks, tmp_path / "pred", horizon_s=5.0, gap_model=model)
    assert summary.n_origins > 50
    pred = pd.read_parquet(tmp_path / "pred" / "predictions.parquet")
    assert set(pred["model"]) == {"hybrid", "cv"}
    assert pred["pedestrian_id"].nunique() >= 20
    ev = run_evaluate(tmp_path / "pred", tmp_path / "eval", max_horizon_s=5.0)
    rows = pd.DataFrame(ev.rows)
    assert sorted(rows["horizon_s"].unique()) == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert set(rows["model"]) == {"hybrid", "cv"}
    assert (rows["n"] > 0).all() and np.isfinite(rows["ade_m"]).all()
    # errors grow with the horizon for both models
    for _, g in rows.groupby("model"):
        assert g.sort_values("horizon_s")["ade_m"].is_monotonic_increasing
    assert (tmp_path / "eval" / "trajectory_metrics.json").exists()
    # the kerb guard on real data: on this campus nobody waits (median wait 0.04 s) and the
    # one car creeps; approaching pedestrians who reach the kerb mostly walk on (the paper's
    # instantaneous wait), only those with the car in conflict stop
    ml = pred[(pred["model"] == "hybrid") & (pred["sample"] == 0)
              & (pred["origin_state"] == "approach")]
    seq = ml.sort_values("horizon_s").groupby(["pedestrian_id", "origin_s"])["state"].agg(
        lambda s: ">".join(pd.unique(s)))
    walk_on = int((seq == "approach>cross").sum())
    stop = int(seq.str.startswith("approach>wait").sum())
    assert walk_on > 3 * stop
