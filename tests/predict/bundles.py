"""A real (small) gap-model bundle for predictor tests, saved and loaded with skops."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.calibration import CalibratedClassifierCV
from sklearn.impute import SimpleImputer
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pedcli import __version__
from pedcli.gapmodel.bundle import GapModelBundle, load_bundle, save_bundle
from pedcli.gapmodel.svm import threshold_proba
from pedcli.tables import GAP_FEATURES


def synthetic_gaps(n: int = 300, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Gap features with acceptance driven by the time gap of the next vehicle (> ~4 s)."""
    rng = np.random.default_rng(seed)
    speed = rng.uniform(4, 16, n)
    dist = rng.uniform(5, 120, n)
    X = np.column_stack([dist, speed, rng.exponential(5, n), rng.uniform(0, 1, n),
                         rng.uniform(-0.5, 1.5, n), rng.uniform(0, 3, n), rng.uniform(0, 1.5, n)])
    tta = dist / speed
    y = rng.random(n) < 1 / (1 + np.exp(-3 * (tta - 4.0)))
    return X, y


def make_bundle(path: Path, seed: int = 0) -> GapModelBundle:
    """Train a cubic SVM with Platt scaling on synthetic gaps; save it to ``path``; reload."""
    X, y = synthetic_gaps(seed=seed)
    pipe = Pipeline([("impute", SimpleImputer(strategy="median")), ("scale", StandardScaler()),
                     ("svm", CalibratedClassifierCV(SVC(kernel="poly", degree=3),
                                                    method="sigmoid", cv=3, ensemble=False))])
    pipe.fit(pd.DataFrame(X, columns=list(GAP_FEATURES)), y)
    b = GapModelBundle(pipeline=pipe, feature_names=list(GAP_FEATURES),
                       protocol={"split": "synthetic test"}, training_summary={"n": len(y)},
                       pedcli_version=__version__, decision_threshold=0.0,
                       accept_proba_threshold=threshold_proba(pipe, 0.0) or 0.5,
                       t_cross_rate_per_s=1 / 0.7, t_cross_loc_s=0.5,
                       v_start_mean_mps=1.6, v_start_sd_mps=0.15)
    save_bundle(b, path)
    return load_bundle(path)
