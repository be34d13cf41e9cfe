"""Vehicle states at each prediction origin, from measurements up to the origin only.

A vehicle is known at an origin when its last measurement at or before the origin is at
most ``max_age_s`` old; its position is that measurement propagated at constant velocity
to the origin. The velocity is along the road (x): the measured ``speed_mps`` times the
cosine between the road and the vehicle's displacement over its samples in the trailing
``direction_window_s`` (``dx / hypot(dx, dy)``; +x at full speed when it did not move).
So a vehicle travels +x or -x, whatever the road's ``one_way``, and a car that turns into a
cross street stops approaching. One frame's displacement is not enough: a car creeping at
0.5 m/s moves 2 cm per frame, and tracking noise flips its sign (on the DUT clips up to 7 %
of the frames of a car driving steadily one way). Only vehicles
that have not yet passed the pedestrian (or passed by at most ``behind_m``) are kept, the
``max_vehicles`` nearest upstream first. A vehicle's lateral position is its last measured y
(vehicles move along x).
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def vehicles_at_origins(vehicles: pd.DataFrame, origin_s: np.ndarray, ped_x_m: np.ndarray,
                        max_vehicles: int = 6, max_age_s: float = 0.5,
                        behind_m: float = 2.0, direction_window_s: float = 1.0,
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vehicle x (m), x velocity (m/s) and y (m) at each origin, shapes (n_origins, max_vehicles).

    ``vehicles``: one session's rows of the VEHICLES table. Missing slots are NaN.
    """
    n = len(origin_s)
    if n == 0 or vehicles.empty:
        empty = np.full((n, max_vehicles), np.nan)
        return empty, empty.copy(), empty.copy()
    # sort once by (vehicle, time); then each vehicle is a contiguous slice
    codes, _ = pd.factorize(vehicles["vehicle_id"], sort=True)
    t_all = vehicles["t_s"].to_numpy(np.float64)
    order = np.lexsort((t_all, codes))
    codes = codes[order]
    t_all = t_all[order]
    x_all = vehicles["x_m"].to_numpy(np.float64)[order]
    y_all = vehicles["y_m"].to_numpy(np.float64)[order]
    sp_all = np.abs(vehicles["speed_mps"].to_numpy(np.float64))[order]
    bounds = np.flatnonzero(np.diff(codes)) + 1
    xs, vs, ys = [], [], []
    for a, b in zip(np.r_[0, bounds], np.r_[bounds, len(codes)], strict=True):
        t, x, y, sp = t_all[a:b], x_all[a:b], y_all[a:b], sp_all[a:b]
        idx = np.searchsorted(t, origin_s, side="right") - 1
        ok = idx >= 0
        j = np.where(ok, idx, 0)
        age = origin_s - t[j]
        ok &= age <= max_age_s
        i0 = np.searchsorted(t, t[j] - direction_window_s, side="left")
        i0 = np.minimum(i0, np.maximum(j - 1, 0))  # at least the last displacement
        dx, dy = x[j] - x[i0], y[j] - y[i0]
        dist = np.hypot(dx, dy)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.where(dist > 1e-6, dx / dist, 1.0)
        v = cos * np.nan_to_num(sp[j], nan=0.0)
        xo = x[j] + v * age
        xs.append(np.where(ok, xo, np.nan))
        vs.append(np.where(ok, v, np.nan))
        ys.append(np.where(ok, y[j], np.nan))
    X = np.column_stack(xs)
    V = np.column_stack(vs)
    Y = np.column_stack(ys)
    # upstream distance in the direction of travel: positive for vehicles still to come
    ahead = (ped_x_m[:, None] - X) * np.sign(np.where(np.isnan(V), 1.0, V) + 1e-12)
    keep = np.isfinite(X) & (ahead > -behind_m)
    key = np.where(keep, ahead, np.inf)
    order = np.argsort(key, axis=1, kind="stable")[:, :max_vehicles]
    Xs = np.take_along_axis(np.where(keep, X, np.nan), order, axis=1)
    Vs = np.take_along_axis(np.where(keep, V, np.nan), order, axis=1)
    Ys = np.take_along_axis(np.where(keep, Y, np.nan), order, axis=1)
    if Xs.shape[1] < max_vehicles:
        pad = ((0, 0), (0, max_vehicles - Xs.shape[1]))
        Xs, Vs, Ys = (np.pad(a, pad, constant_values=np.nan) for a in (Xs, Vs, Ys))
    return Xs, Vs, Ys
