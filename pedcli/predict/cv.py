"""The constant-velocity baseline: the same filter state, extrapolated without discrete states."""

from __future__ import annotations

import numpy as np

from pedcli.predict.origins import OriginBatch


def predict_cv(batch: OriginBatch, n_steps: int, dt_s: float) -> np.ndarray:
    """Positions ``x0 + v0 * k * dt`` for k = 1..N; shape (n_origins, N, 2) in metres."""
    tau = dt_s * np.arange(1, n_steps + 1)
    st = batch.state0
    out = np.empty((len(batch), n_steps, 2))
    out[..., 0] = st[:, 0:1] + st[:, 2:3] * tau[None, :]
    out[..., 1] = st[:, 1:2] + st[:, 3:4] * tau[None, :]
    return out
