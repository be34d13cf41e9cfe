"""Units told by physics: the speed-column check against the positions' speed."""

from __future__ import annotations

import numpy as np
import pytest

from pedcli.io.motion import speed_column_ratio, track_problems


def _slow_car(rate_hz: float, noise_m: float, scale: float, seed: int = 0
              ) -> tuple[np.ndarray, ...]:
    """A car creeping to a stop from 2 m/s over 20 s (a yielding car, a car park), its
    positions under white tracker noise, its speed column ``scale`` times the true m/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 20.0, 1 / rate_hz)
    v = np.clip(2.0 - 0.1 * t, 0.0, None)
    x = np.cumsum(v) / rate_hz + rng.normal(0.0, noise_m, t.size)
    y = rng.normal(0.0, noise_m, t.size)
    return t, np.zeros(t.size, dtype=np.int64), x, y, scale * v


@pytest.mark.parametrize("rate_hz", [10.0, 30.0, 60.0])
@pytest.mark.parametrize("noise_m", [0.05, 0.1, 0.2])
def test_a_noisy_slow_car_in_m_per_s_passes_and_in_km_per_h_does_not(rate_hz: float,
                                                                     noise_m: float) -> None:
    """Speeds from differences between frames: at 10 cm and 30 Hz the slow car's positions
    moved at three times its speed (ratio 0.33: refused as "other units"). Over a second
    the noise averages out: m/s read as m/s, km/h as 3.6 times."""
    t, ids, x, y, v = _slow_car(rate_hz, noise_m, 1.0)
    ratio = speed_column_ratio(t, ids, x, y, v)
    assert ratio is not None and 0.85 < ratio < 1.15
    assert track_problems("vehicle", t, ids, x, y, v) == []
    kmh = speed_column_ratio(t, ids, x, y, 3.6 * v)
    assert kmh is not None and 3.0 < kmh < 4.2
    found = track_problems("vehicle", t, ids, x, y, 3.6 * v)
    assert [level for level, _ in found] == ["error"] and "speed column" in found[0][1]


def test_too_few_moving_windows_say_nothing() -> None:
    t = np.arange(0.0, 5.0, 0.1)
    x = np.full(t.size, 3.0)  # parked
    assert speed_column_ratio(t, np.zeros(t.size, dtype=np.int64), x, 0 * x, 0 * x) is None
