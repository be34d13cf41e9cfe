"""Origin context the automaton's resets read: the sidewalk heading so far (leave_across)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pedcli.predict.origins import OriginParams, session_origins
from pedcli.predict.tracking import TrackingParams
from pedcli.tables import GAZE, VEHICLES
from tests.predict.synth import _session_row


def _walk(pid: str, x0: float, y0: float, vx: float, vy: float, t1: float = 4.0):
    t = np.arange(0.0, t1, 1 / 30)
    return pd.DataFrame({"session_id": "s1", "pedestrian_id": pid, "t_s": t,
                         "x_m": x0 + vx * t, "y_m": y0 + vy * t})


def test_leave_across_from_the_sidewalk_heading_so_far():
    # half road 3.5 m: "across" walks straight at the road from 9 m out, "along" walks along
    # the sidewalk towards the crosswalk, "road" is only ever seen on the road
    peds = pd.concat([_walk("across", -0.5, -9.0, 0.05, 1.4), _walk("along", -8.0, -5.0, 1.4, 0.05),
                      _walk("road", 0.2, -2.5, 0.0, 1.4, 3.0)], ignore_index=True)
    session = pd.Series(_session_row("s1-normal") | {"session_id": "s1"})
    b, _ = session_origins(peds, pd.DataFrame(columns=VEHICLES.columns),
                           pd.DataFrame(columns=GAZE.columns), session,
                           OriginParams(horizon_s=1.0), TrackingParams(), seed=0)
    by = {p: b.leave_across[b.pedestrian_id == p] for p in ("across", "along", "road")}
    assert len(by["across"]) and by["across"].all()
    assert len(by["along"]) and not by["along"].any()
    assert len(by["road"]) and by["road"].all()
