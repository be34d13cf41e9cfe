"""Write sessions in the log contract: MCAP files and CSV session folders.

Used by the simulator, the dataset converters and the tests. Positions are in the WORLD
frame (metres), times are session time (s, zero at the scene). Writes are atomic and
deterministic: the same :class:`SessionLog` gives byte-identical files.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pandas as pd

from pedcli import __version__
from pedcli.io import log_schemas as ls
from pedcli.io.atomic import atomic_outputs, atomic_path, write_bytes_atomic
from pedcli.io.mcap_bulk import Options, Topic, write_mcap
from pedcli.scene import Scene

DEFAULT_T0_NS = 1_700_000_000_000_000_000  # session time zero as a log_time (ns)
DEFAULT_CHUNK_SIZE = 1 << 20  # bytes of uncompressed messages per MCAP chunk

_COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": "", "": ""}  # option -> chunk field

# CSV file of each stream and its columns (docs/design.md "CSV sessions").
CSV_FILES = {
    "pedestrians": "pedestrian.csv",
    "vehicles": "vehicles.csv",
    "gaze": "gaze.csv",
    "truth_actions": "truth_actions.csv",
    "truth_gaps": "truth_gaps.csv",
}
PEDESTRIAN_COLUMNS = ("t_s", "pedestrian_id", "x", "y")
VEHICLE_COLUMNS = ("t_s", "vehicle_id", "x", "y", "speed_mps", "lane")
GAZE_COLUMNS = ("t_s", "target_kind", "target_id", "confidence")
TRUTH_ACTION_COLUMNS = ("t_s", "pedestrian_id", "action")
TRUTH_GAP_COLUMNS = ("pedestrian_id", "gap_start_s", "accepted", "vehicle_id", "p_accept",
                     "av_distance_m", "av_speed_mps", "wait_time_s", "gaze_ratio",
                     "curb_distance_m", "cw_distance_m", "ped_speed_mps")


@dataclass
class SessionLog:
    """One session's recorded streams, world frame, session time.

    - ``pedestrians``: ``t_s, pedestrian_id, x, y`` (s, -, m, m)
    - ``vehicles``: ``t_s, vehicle_id, x, y, speed_mps[, lane]`` (lane nullable int)
    - ``gaze``: ``t_s, target_kind, target_id[, confidence]`` (target_id nullable)
    - ``truth_actions``: ``t_s, pedestrian_id, action``
    - ``truth_gaps``: ``pedestrian_id, gap_start_s, accepted`` + optional latent inputs
      (``vehicle_id, p_accept, av_distance_m, av_speed_mps, wait_time_s, gaze_ratio,
      curb_distance_m, cw_distance_m, ped_speed_mps``); written at ``gap_start_s``.
    """

    scene: Scene
    pedestrians: pd.DataFrame
    vehicles: pd.DataFrame
    gaze: pd.DataFrame | None = None
    truth_actions: pd.DataFrame | None = None
    truth_gaps: pd.DataFrame | None = None


# --- payload encoding ------------------------------------------------------------------------

def _col_values(df: pd.DataFrame, name: str, kind: str) -> list[Any]:
    """A column as a list of plain Python values (None for missing)."""
    s = df[name]
    if kind == "num":
        arr = s.to_numpy(dtype=np.float64, na_value=np.nan)
        return arr.tolist()  # NaN stays NaN: orjson writes null
    if kind == "int":
        num = pd.to_numeric(s, errors="coerce").astype("Float64")
        return [None if v is pd.NA else int(v) for v in num.tolist()]
    if kind == "bool":
        return [bool(v) for v in s.to_numpy()]
    # strings (nullable)
    return [None if (v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA)
            else str(v) for v in s.astype(object).tolist()]


def _encode(values: list[Any], kind: str) -> list[bytes]:
    """JSON text of each value (null for missing; NaN/inf -> null, as orjson writes them)."""
    dumps = orjson.dumps
    if kind in ("num", "int", "bool"):
        # one orjson call for the column, split at the commas (numbers hold none)
        return dumps(values)[1:-1].split(b",") if values else []
    cache: dict[Any, bytes] = {}
    out = []
    for v in values:
        enc = cache.get(v)
        if enc is None:
            enc = cache[v] = dumps(v)
        out.append(enc)
    return out


def _payloads(df: pd.DataFrame, fields: Sequence[tuple[str, str]],
              optional: Sequence[tuple[str, str]] = ()) -> list[bytes]:
    """JSON payloads (one per row) with ``fields`` always and ``optional`` when not null.

    Each value is encoded once by orjson (shortest round-trip floats, escaped strings) and
    the objects are assembled by byte formatting: no dict per row.
    """
    template = b"{" + b",".join(orjson.dumps(f) + b":%s" for f, _ in fields) + b"%s}"
    cols = [_encode(_col_values(df, f, k), k) for f, k in fields]
    opt_cols = []
    for f, k in optional:
        if f not in df.columns:
            continue
        key = b"," + orjson.dumps(f) + b":"
        opt_cols.append([b"" if v == b"null" else key + v
                         for v in _encode(_col_values(df, f, k), k)])
    if opt_cols:
        tails = [b"".join(parts) for parts in zip(*opt_cols, strict=True)]
    else:
        tails = [b""] * len(df)
    return [template % row for row in zip(*cols, tails, strict=True)]


_STREAMS: tuple[tuple[str, str, str, tuple[tuple[str, str], ...], tuple[tuple[str, str], ...]],
                ...] = (
    # (SessionLog attribute, topic, time column, always-fields, optional fields)
    ("pedestrians", ls.PEDESTRIAN_STATE, "t_s",
     (("pedestrian_id", "str"), ("x", "num"), ("y", "num")), ()),
    ("vehicles", ls.VEHICLE_STATE, "t_s",
     (("vehicle_id", "str"), ("x", "num"), ("y", "num"), ("speed_mps", "num")),
     (("lane", "int"),)),
    ("gaze", ls.GAZE_TOPIC, "t_s",
     (("target_kind", "str"), ("target_id", "str")), (("confidence", "num"),)),
    ("truth_actions", ls.TRUTH_ACTION, "t_s",
     (("pedestrian_id", "str"), ("action", "str")), ()),
    ("truth_gaps", ls.TRUTH_GAP, "gap_start_s",
     (("pedestrian_id", "str"), ("gap_start_s", "num"), ("accepted", "bool")),
     tuple((c, "str" if c == "vehicle_id" else "num") for c in TRUTH_GAP_COLUMNS[3:])),
)


def _log_times(t_s: pd.Series, t0_ns: int, what: str) -> np.ndarray:
    t = t_s.to_numpy(dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{what}: times must be finite")
    if np.any(t < 0):
        raise ValueError(f"{what}: times must not be negative (session time starts at the scene)")
    return t0_ns + np.rint(t * 1e9).astype(np.int64)


def write_mcap_session(log: SessionLog, path: str | Path, *, compression: str = "zstd",
                       chunk_size: int = DEFAULT_CHUNK_SIZE,
                       t0_ns: int = DEFAULT_T0_NS, summary: bool = True) -> None:
    """Write ``log`` as one MCAP file at ``path`` (atomically, deterministically).

    Messages are JSON (``message_encoding="json"``) with the JSON Schemas of
    :mod:`pedcli.io.log_schemas`. ``/scene`` is the first message at ``log_time = t0_ns``
    (session time zero); every other message is at ``t0_ns + round(t_s * 1e9)`` ns, written
    in log-time order (stable). ``summary=False`` writes a file without summary or index
    (for tests of the sequential reader).
    """
    if compression not in _COMPRESSION:
        raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, "
                         f"found {compression!r}")
    present = [(attr, topic, tcol, fields, opt) for attr, topic, tcol, fields, opt in _STREAMS
               if getattr(log, attr) is not None]
    times: list[np.ndarray] = []
    chans: list[np.ndarray] = []
    payloads: list[bytes] = []
    channel_ids: dict[str, int] = {}
    for k, (attr, topic, tcol, fields, opt) in enumerate(present):
        df: pd.DataFrame = getattr(log, attr)
        channel_ids[topic] = k + 2  # channel 1 is /scene
        if len(df) == 0:
            continue
        times.append(_log_times(df[tcol], t0_ns, attr))
        chans.append(np.full(len(df), k + 2, dtype=np.int64))
        payloads.extend(_payloads(df, fields, opt))
    all_t = np.concatenate(times) if times else np.zeros(0, np.int64)
    all_c = np.concatenate(chans) if chans else np.zeros(0, np.int64)
    order = np.argsort(all_t, kind="stable")

    topics = [ls.SCENE] + [p[1] for p in present]
    channel = np.concatenate(([1], all_c[order]))  # /scene first, at session time zero
    log_time = np.concatenate(([t0_ns], all_t[order]))
    messages = [orjson.dumps(log.scene.to_dict()),
                *np.asarray(payloads, dtype=object)[order].tolist()]
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        write_mcap(fh, [Topic(t, ls.schema_name(t), ls.SCHEMA_ENCODING,
                              ls.schema_text(t).encode("utf-8"), ls.MESSAGE_ENCODING)
                        for t in topics],
                   channel, log_time, messages,
                   Options(f"pedcli {__version__}", chunk_size, _COMPRESSION[compression],
                           summary))


# --- CSV session folders ---------------------------------------------------------------------

def _csv_frame(df: pd.DataFrame, columns: Sequence[str], required: Sequence[str]) -> pd.DataFrame:
    cols = [c for c in columns if c in df.columns or c in required]
    return df.loc[:, cols]


def _csv_bytes(df: pd.DataFrame) -> bytes:
    # pandas writes floats with the shortest round-trip repr; missing values as empty cells
    return df.to_csv(index=False, lineterminator="\n", na_rep="").encode("utf-8")


def write_csv_session(log: SessionLog, folder: str | Path) -> None:
    """Write ``log`` as a CSV session folder (docs/design.md "CSV sessions"), atomically.

    ``scene.json``, ``pedestrian.csv``, ``vehicles.csv``, ``gaze.csv`` (when given),
    ``truth_actions.csv`` and ``truth_gaps.csv`` (when given). Floats are written with
    Python's shortest round-trip repr, so reading back gives the same numbers.
    """
    parts: list[tuple[str, pd.DataFrame]] = [
        (CSV_FILES["pedestrians"], _csv_frame(log.pedestrians, PEDESTRIAN_COLUMNS,
                                              PEDESTRIAN_COLUMNS)),
        (CSV_FILES["vehicles"], _csv_frame(log.vehicles, VEHICLE_COLUMNS, VEHICLE_COLUMNS[:5])),
    ]
    if log.gaze is not None:
        parts.append((CSV_FILES["gaze"], _csv_frame(log.gaze, GAZE_COLUMNS, GAZE_COLUMNS[:3])))
    if log.truth_actions is not None:
        parts.append((CSV_FILES["truth_actions"],
                      _csv_frame(log.truth_actions, TRUTH_ACTION_COLUMNS, TRUTH_ACTION_COLUMNS)))
    if log.truth_gaps is not None:
        parts.append((CSV_FILES["truth_gaps"],
                      _csv_frame(log.truth_gaps, TRUTH_GAP_COLUMNS, TRUTH_GAP_COLUMNS[:3])))
    scene_text = orjson.dumps(log.scene.to_dict(), option=orjson.OPT_INDENT_2) + b"\n"
    with atomic_outputs(folder) as stage:
        write_bytes_atomic(stage / "scene.json", scene_text)
        for name, df in parts:
            write_bytes_atomic(stage / name, _csv_bytes(df))
