"""The training tasks: the drop-column refits reuse the part's preprocessing."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.gapmodel.svm import fit_front
from pedcli.gapmodel.tasks import DropTask, _dropped_rows, make_part, run_drop
from pedcli.tables import GAP_FEATURES
from tests.gapmodel.conftest import synthetic_gaps


def _part(missing: str | None = None):
    df = synthetic_gaps(n=200, seed=3)
    X = df[list(GAP_FEATURES)].copy()
    X.loc[X.index[::7], "gaze_ratio"] = np.nan  # the imputer has something to fill
    if missing:
        X[missing] = np.nan
    y = df["accepted"].to_numpy(bool)
    idx = np.arange(len(y))
    part, _ = make_part(X, y, None, 0, idx[:160], idx[160:])
    return part


def test_the_parts_preprocessing_without_a_column_is_the_refit_without_it():
    part = _part()
    front = fit_front(part.frame())
    for feature in GAP_FEATURES:
        refit = fit_front(part.frame(drop=feature))
        Z, Z_test = _dropped_rows(part, feature, front)
        np.testing.assert_allclose(Z, refit.transform(part.frame(drop=feature)),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            Z_test, refit.transform(part.frame(test=True, drop=feature)), rtol=0, atol=1e-12)
        params = {"C": 1.0, "gamma": "scale", "class_weight": None}
        assert run_drop(DropTask(part, feature, params, front)) == \
            run_drop(DropTask(part, feature, params))


@pytest.mark.filterwarnings("ignore:Skipping features without any observed values")
def test_a_column_the_imputer_dropped_falls_back_to_a_refit():
    part = _part(missing="curb_distance_m")
    front = fit_front(part.frame())
    assert front.transform(part.frame()).shape[1] == len(GAP_FEATURES) - 1
    Z, _ = _dropped_rows(part, "gaze_ratio", front)
    refit = fit_front(part.frame(drop="gaze_ratio"))
    np.testing.assert_array_equal(Z, refit.transform(part.frame(drop="gaze_ratio")))
