"""The position features' definitions (pedcli.features.geometry), by hand and on the
released VR table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pedcli.features.geometry import curb_distance, cw_distance


def test_hand_values() -> None:
    # road |y| < 3.5: 0.3 m onto the sidewalk, 0.5 m onto the road; 4 m along it
    assert np.allclose(curb_distance([3.8, -3.0], 3.5), [0.3, -0.5])
    assert np.allclose(cw_distance([4.0, 0.0, -0.4], [3.8, -3.0, 3.8], 3.5),
                       [np.hypot(4.0, 0.3), 0.5, 0.5])


def test_released_table_holds_the_kerb_point_distance(shared_data: Path) -> None:
    """In every row of vavi p01-p10 cw_distance_m >= |curb_distance_m|, as the distance to
    the crosswalk's kerb point must be; the longitudinal |x| is below it for a pedestrian
    on the crosswalk line farther from the kerb than from the line, and a third of the rows
    are within 5 % of |curb_distance_m|."""
    d = pd.read_csv(shared_data / "vavi" / "vavi_gaps_p01-p10.csv")
    curb = d["curb_distance_m"].abs()
    assert (d["cw_distance_m"] >= curb - 1e-3).all()
    assert (d["cw_distance_m"] < 1.05 * curb).mean() > 0.3
    x = np.sqrt(np.maximum(d["cw_distance_m"] ** 2 - curb ** 2, 0.0))
    assert np.allclose(cw_distance(x, d["curb_distance_m"] + 3.5, 3.5), d["cw_distance_m"])
