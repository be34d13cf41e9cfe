"""The scripted acceptance sessions of issue 2, with hand-computed crosswalk-frame positions.

Scene: crosswalk origin (112.4, -30.0) in the world frame, road heading atan2(3, 4)
(cos = 0.8, sin = 0.6 exactly), 2 lanes of 3.5 m. A crosswalk-frame point (x, y) is at world
(112.4 + 0.8 x - 0.6 y, -30.0 + 0.6 x + 0.8 y) -- written out by hand below, not with
pedcli.frames. The MCAP session has the pedestrian on the -y side; the CSV session is the same
scene with the pedestrian mirrored to the +y side of the road (y -> -y).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from pedcli.io.log_writer import SessionLog, write_csv_session, write_mcap_session
from pedcli.scene import Scene

ORIGIN = (112.4, -30.0)
HEADING = math.atan2(3.0, 4.0)

# pedestrian, crosswalk frame: (t_s, x_m, y_m): approach, wait at the kerb, cross
PED_CW = [
    (0.0, -6.0, -6.0), (0.5, -4.5, -5.5), (1.0, -3.0, -5.0), (1.5, -1.5, -4.5),
    (2.0, 0.0, -4.0), (2.5, 0.0, -4.0), (3.0, 0.0, -4.0), (3.5, 0.0, -3.0),
    (4.0, 0.0, -1.5), (4.5, 0.0, 0.0), (5.0, 0.5, 1.5), (5.5, 0.5, 3.0), (6.0, 0.5, 4.5),
]
# vehicles, crosswalk frame: (t_s, vehicle_id, x_m, y_m, speed_mps, lane)
VEH_CW = [
    (0.0, "av1", -40.0, -1.75, 10.0, 1), (0.0, "av2", -80.0, 1.75, 8.0, 2),
    (1.0, "av1", -30.0, -1.75, 10.0, 1), (1.0, "av2", -72.0, 1.75, 8.0, 2),
    (2.0, "av1", -20.0, -1.75, 10.0, 1), (2.0, "av2", -64.0, 1.75, 8.0, 2),
    (3.0, "av1", -10.0, -1.75, 10.0, 1), (3.0, "av2", -56.0, 1.75, 8.0, 2),
    (4.0, "av1", 0.0, -1.75, 10.0, 1), (4.0, "av2", -48.0, 1.75, 8.0, 2),
    (5.0, "av1", 10.0, -1.75, 10.0, 1), (5.0, "av2", -40.0, 1.75, 8.0, 2),
]
GAZE = [(0.0, "road", None), (0.25, "vehicle", "av1"), (0.5, "vehicle", "av1"),
        (0.75, "sidewalk", None), (1.0, "vehicle", "av2"), (1.25, "none", None)]


def to_world(x: float, y: float) -> tuple[float, float]:
    """By hand: origin + R(heading) (x, y) with cos = 0.8, sin = 0.6."""
    return ORIGIN[0] + 0.8 * x - 0.6 * y, ORIGIN[1] + 0.6 * x + 0.8 * y


def scene(session_id: str) -> Scene:
    return Scene(session_id, "p01", "aggressive", ORIGIN[0], ORIGIN[1], HEADING, 3.0, 2, 3.5)


def session(session_id: str, mirrored: bool) -> SessionLog:
    sign = -1.0 if mirrored else 1.0
    ped = pd.DataFrame(
        [(t, "ped1", *to_world(x, sign * y)) for t, x, y in PED_CW],
        columns=["t_s", "pedestrian_id", "x", "y"])
    veh = pd.DataFrame(
        [(t, v, *to_world(x, y), s, lane) for t, v, x, y, s, lane in VEH_CW],
        columns=["t_s", "vehicle_id", "x", "y", "speed_mps", "lane"])
    gaze = pd.DataFrame(GAZE, columns=["t_s", "target_kind", "target_id"])
    actions = pd.DataFrame([(0.0, "ped1", "approach"), (2.0, "ped1", "wait"),
                            (3.5, "ped1", "cross")], columns=["t_s", "pedestrian_id", "action"])
    gaps = pd.DataFrame([("ped1", 2.2, False, "av1"), ("ped1", 3.4, True, "av2")],
                        columns=["pedestrian_id", "gap_start_s", "accepted", "vehicle_id"])
    return SessionLog(scene(session_id), ped, veh, gaze, actions, gaps)


def expected_pedestrian(mirrored: bool) -> list[tuple[float, float, float]]:
    sign = -1.0 if mirrored else 1.0
    return [(t, x, sign * y) for t, x, y in PED_CW]


def write_fixtures(folder: Path) -> tuple[Path, Path]:
    """Write ``rotated.mcap`` and ``mirrored_csv/`` into ``folder``."""
    mcap = folder / "rotated.mcap"
    csv = folder / "mirrored_csv"
    write_mcap_session(session("p01-rotated", mirrored=False), mcap, chunk_size=512)
    write_csv_session(session("p01-mirrored", mirrored=True), csv)
    return mcap, csv


if __name__ == "__main__":  # regenerate tests/fixtures/ingest
    write_fixtures(Path(__file__).resolve().parents[1] / "fixtures" / "ingest")
