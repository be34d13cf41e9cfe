"""Tune the tracking filter's noise on a simulated study (how pedcli's defaults were chosen).

    python benchmarks/tune_tracking.py TRACKS [--sessions 10]

Grid search of the white-noise-acceleration spectral density q (m^2/s^3) and the measurement
sd r (m) minimising the mean 1 s-ahead constant-velocity error of the filtered state
(:func:`pedcli.predict.tracking.tune_noise`) over the pedestrians of the first ``--sessions``
sessions of TRACKS (an ingested study; the defaults came from the default model's training
study, `pipelines/default-model.yaml`, seed 2021 - not from a study used for evaluation).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pedcli.io.parquet import find_table, read_table
from pedcli.predict.tracking import tune_noise
from pedcli.tables import PEDESTRIANS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tracks", type=Path)
    ap.add_argument("--sessions", type=int, default=10)
    a = ap.parse_args()
    peds = read_table(find_table(a.tracks, PEDESTRIANS), PEDESTRIANS)
    keep = sorted(peds["session_id"].unique())[: a.sessions]
    tracks = [(g["t_s"].to_numpy(), g["x_m"].to_numpy(), g["y_m"].to_numpy())
              for _, g in peds[peds["session_id"].isin(keep)].groupby(
                  ["session_id", "pedestrian_id"], sort=True)]
    t = time.perf_counter()
    best, scores = tune_noise(tracks, accel_psd_grid=(0.1, 0.3, 1.0, 3.0, 10.0),
                              meas_sd_grid=(0.01, 0.03, 0.1, 0.3))
    print(f"{len(tracks)} tracks, {sum(len(x[0]) for x in tracks)} samples, "
          f"{time.perf_counter() - t:.0f} s")
    qs = sorted({q for q, _ in scores})
    rs = sorted({r for _, r in scores})
    print("1 s-ahead CV error of the filtered state [m]; rows q [m^2/s^3], columns r [m]")
    print("q \\ r   " + "".join(f"{r:>8g}" for r in rs))
    for q in qs:
        print(f"{q:<8g}" + "".join(f"{scores[(q, r)]:8.4f}" for r in rs))
    print(f"best: accel_psd_m2ps3={best.accel_psd_m2ps3}, meas_sd_m={best.meas_sd_m}")


if __name__ == "__main__":
    main()
