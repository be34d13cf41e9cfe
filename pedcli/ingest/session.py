"""Ingest one session (an MCAP file or a CSV session folder) into per-stream part files.

World positions are mapped to the crosswalk frame (:mod:`pedcli.frames`); times become session
time (s; zero at the ``/scene`` message in MCAP). The result carries the session's row of the
sessions table and its section of ``ingest_report.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import pyarrow as pa

from pedcli.errors import (
    InputError,
    McapError,
    PedcliError,
    SceneError,
    SchemaError,
    StrictModeError,
)
from pedcli.frames import world_to_crosswalk
from pedcli.ingest.decode import TOPIC_FIELDS, check_fields, decode_batch
from pedcli.ingest.streams import StreamBounds, StreamCounts, StreamWriter, merge_parts
from pedcli.io import arrays
from pedcli.io import log_schemas as ls
from pedcli.io.clock import ClockWatch, step_message
from pedcli.io.csv_reader import damage_note, iter_csv_batches
from pedcli.io.files import check_regular
from pedcli.io.mcap_reader import ChannelBatch, McapBatchReader, ReadStats, join_batches
from pedcli.plausible import LIMITS, describe
from pedcli.scene import Scene, load_scene_json, parse_scene
from pedcli.tables import (
    GAZE,
    PEDESTRIANS,
    TRUTH_ACTIONS,
    TRUTH_GAPS,
    VEHICLES,
    TableSpec,
)


@dataclass(frozen=True)
class StreamDef:
    """One output stream: its table, topic, CSV file, time and id columns, finite columns."""

    name: str
    spec: TableSpec
    topic: str
    time_col: str
    id_col: str | None
    finite_cols: tuple[str, ...]
    optional: bool  # may be absent from a session


STREAMS: tuple[StreamDef, ...] = (
    StreamDef("pedestrians", PEDESTRIANS, ls.PEDESTRIAN_STATE, "t_s", "pedestrian_id",
              ("t_s", "x_m", "y_m"), False),
    StreamDef("vehicles", VEHICLES, ls.VEHICLE_STATE, "t_s", "vehicle_id",
              ("t_s", "x_m", "y_m", "speed_mps"), True),
    StreamDef("gaze", GAZE, ls.GAZE_TOPIC, "t_s", None, ("t_s",), True),
    StreamDef("truth_actions", TRUTH_ACTIONS, ls.TRUTH_ACTION, "t_s", "pedestrian_id",
              ("t_s",), True),
    StreamDef("truth_gaps", TRUTH_GAPS, ls.TRUTH_GAP, "gap_start_s", "pedestrian_id",
              ("gap_start_s",), True),
)
BY_TOPIC = {s.topic: s for s in STREAMS}
BY_NAME = {s.name: s for s in STREAMS}
# a step back in time this large, of one entity's samples in file order, is a clock set back
# (a recorder's reordering moves samples by milliseconds)
CLOCK_STEP_S = 1.0

# CSV columns per stream: (types, required). Positions are read as world x, y.
_F, _S, _B = pa.float64(), pa.string(), pa.bool_()
CSV_COLUMNS: dict[str, tuple[dict[str, pa.DataType], tuple[str, ...]]] = {
    "pedestrians": ({"t_s": _F, "pedestrian_id": _S, "x": _F, "y": _F},
                    ("t_s", "pedestrian_id", "x", "y")),
    "vehicles": ({"t_s": _F, "vehicle_id": _S, "x": _F, "y": _F, "speed_mps": _F,
                  "lane": _F}, ("t_s", "vehicle_id", "x", "y", "speed_mps")),
    "gaze": ({"t_s": _F, "target_kind": _S, "target_id": _S, "confidence": _F},
             ("t_s", "target_kind", "target_id")),
    "truth_actions": ({"t_s": _F, "pedestrian_id": _S, "action": _S},
                      ("t_s", "pedestrian_id", "action")),
    "truth_gaps": ({"pedestrian_id": _S, "gap_start_s": _F, "accepted": _B, "vehicle_id": _S,
                    "p_accept": _F, "av_distance_m": _F, "av_speed_mps": _F,
                    "wait_time_s": _F, "gaze_ratio": _F, "curb_distance_m": _F,
                    "cw_distance_m": _F, "ped_speed_mps": _F},
                   ("pedestrian_id", "gap_start_s", "accepted")),
}


@dataclass
class SessionResult:
    """What one session's ingest produced: scene, part files, counts and warnings."""

    index: int
    source_path: str
    source_format: str
    scene: Scene
    parts: dict[str, list[str]]  # stream name -> part files in order (absent when empty)
    counts: dict[str, StreamCounts]
    reader: dict[str, Any] = field(default_factory=dict)
    ignored: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    start_time_ns: int | None = None  # session time zero on the log's clock (MCAP log_time)

    def report(self) -> dict[str, Any]:
        """This session's section of ``ingest_report.json``."""
        rejected = int(self.reader.get("messages_lost") or 0) + int(
            self.reader.get("orphan_messages") or 0)
        return {
            "session_id": self.scene.session_id,
            "participant_id": self.scene.participant_id,
            "condition": self.scene.condition,
            "source_path": self.source_path,
            "source_format": self.source_format,
            "reader": self.reader,
            "streams": {k: c.as_dict() for k, c in self.counts.items()},
            "repaired_records": sum(c.nonfinite + c.duplicates + c.unsorted + c.implausible
                                    for c in self.counts.values()),
            "rejected_records": rejected,
            "ignored": self.ignored,
            "warnings": list(self.warnings),
        }


# --- building stream tables -----------------------------------------------------------------

def _f64(col: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """A column as float64 values, a missing value as NaN (numbers converted as NumPy
    converts them, other types by Arrow's checked cast)."""
    if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
        return arrays.floats(col)
    return arrays.floats(col.cast(pa.float64()))


def _lane(col: pa.ChunkedArray | pa.Array, first: int, what: str,
          path: str | Path) -> pa.Array:
    v = _f64(col)
    finite = np.isfinite(v)  # NaN: no lane given; inf is no lane number
    bad = np.isinf(v) | (finite & ((v != np.round(v)) | (np.abs(v) >= 2**31)))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SchemaError(f"{what} {first + i}: lane must be an integer, found "
                          f"{float(v[i])!r}", path)
    out = np.where(finite, v, 0).astype(np.int32)
    return arrays.numeric(out, valid=finite)


def _check_share(col: pa.ChunkedArray | pa.Array, name: str, first: int, what: str,
                 path: str | Path) -> None:
    """A share (e.g. the eye tracker's confidence) is missing (NaN, empty) or in [0, 1]."""
    v = _f64(col)
    bad = ~np.isnan(v) & ~((v >= 0.0) & (v <= 1.0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SchemaError(f"{what} {first + i}: {name} must lie in [0, 1], found "
                          f"{float(v[i])!r} ({int(bad.sum())} such value(s))", path)


def stream_table(sd: StreamDef, fields: pa.Table, t_s: np.ndarray | None, scene: Scene,
                 first: int, what: str, path: str | Path) -> pa.Table:
    """Message/CSV fields (world frame) -> the stream's columns (crosswalk frame)."""
    cols: dict[str, Any] = {}
    if sd.time_col == "t_s":
        cols["t_s"] = arrays.numeric(np.asarray(t_s), pa.float64())
    if sd.name in ("pedestrians", "vehicles"):
        x, y = world_to_crosswalk(_f64(fields.column("x")), _f64(fields.column("y")),
                                  scene.origin_xy_m, scene.road_heading_rad)
        cols[sd.id_col or ""] = fields.column(sd.id_col or "")
        cols["x_m"] = arrays.numeric(x)
        cols["y_m"] = arrays.numeric(y)
        if sd.name == "vehicles":
            cols["speed_mps"] = arrays.numeric(_f64(fields.column("speed_mps")))
            lane = (fields.column("lane") if "lane" in fields.column_names
                    else pa.nulls(fields.num_rows, pa.float64()))
            cols["lane"] = _lane(lane, first, what, path)
    else:
        if "confidence" in fields.column_names:
            _check_share(fields.column("confidence"), "confidence", first, what, path)
        for f in sd.spec.schema:
            if f.name in ("session_id", "t_s"):
                continue
            if f.name in fields.column_names:
                cols[f.name] = fields.column(f.name).cast(f.type)
            else:
                cols[f.name] = pa.nulls(fields.num_rows, f.type)
    return pa.Table.from_arrays(list(cols.values()), names=list(cols))


def part_file(part_prefix: Path, name: str) -> Path:
    """A session's part file ``<part_prefix>.<name>.arrows``: the part files of every
    session share one folder (removing one folder per session costs ~3 ms each)."""
    return part_prefix.with_name(f"{part_prefix.name}.{name}.arrows")


def _writers(scene: Scene, part_prefix: Path) -> dict[str, StreamWriter]:
    return {sd.name: StreamWriter(sd.spec, scene.session_id, sd.time_col, sd.id_col,
                                  sd.finite_cols, part_file(part_prefix, sd.name),
                                  _limits(sd))
            for sd in STREAMS}


def _finish(result: SessionResult, writers: dict[str, StreamWriter], strict: bool) -> None:
    for name, w in writers.items():
        c = w.close()
        result.counts[name] = c
        if c.kept:
            result.parts[name] = [str(w.part_path)]
    _repair_warnings(result, strict)


def _limits(sd: StreamDef) -> dict[str, float]:
    return {c: LIMITS[c] for c in sd.finite_cols if c in LIMITS}


def _repair_warnings(result: SessionResult, strict: bool) -> None:
    path = result.source_path
    for name, c in result.counts.items():
        if c.nonfinite:
            result.warnings.append(f"{path}: {name}: dropped {c.nonfinite} sample(s) with a "
                                   "missing or non-finite time, position or speed")
        if c.implausible:
            limits = ", ".join(describe(col) for col in _limits(BY_NAME[name]))
            result.warnings.append(f"{path}: {name}: dropped {c.implausible} sample(s) with a "
                                   f"value no crosswalk scene holds (expected {limits}; "
                                   "metres, seconds)")
        if c.duplicates:
            result.warnings.append(f"{path}: {name}: removed {c.duplicates} duplicated "
                                   "sample(s) (same id and time; kept the first)")
        if c.unsorted:
            step = (f" (the times step back by up to {c.back_step_s:.3f} s in the file: a "
                    "clock set back?)" if c.back_step_s >= CLOCK_STEP_S else "")
            result.warnings.append(f"{path}: {name}: put {c.unsorted} out-of-order sample(s) "
                                   f"back in time order{step}")
    if strict and result.warnings:  # named by the file the warning names (e.g. scene.json)
        where, _, what = result.warnings[0].partition(": ")
        raise StrictModeError(what + " (--strict)", where or path)


# --- MCAP -----------------------------------------------------------------------------------

@dataclass
class McapRead:
    """What reading an MCAP session, or one chunk range of it, gave (before its warnings)."""

    scene: Scene | None
    counts: dict[str, StreamCounts]
    parts: dict[str, list[str]]
    bounds: dict[str, StreamBounds]
    stats: ReadStats
    ignored: dict[str, int]
    scene_messages: int  # /scene messages read (the session's scene included)
    error: PedcliError | None = None  # a chunk-range task returns its error (see combine)
    t0_ns: int | None = None  # log_time of the /scene message: session time zero


WINDOW_MESSAGES = 65_536  # messages of consecutive batches decoded together (per topic)
WINDOW_BYTES = 1 << 24  # and at most about this many payload bytes (16 MiB)


class _Decoder:
    """Decodes an MCAP session's batches into its stream writers, a window at a time.

    Consecutive batches (up to ``WINDOW_MESSAGES`` messages or ``WINDOW_BYTES`` payload
    bytes) are joined per topic and decoded with one call each (a normal session is one
    window). When a window holds an error, it is
    decoded again batch by batch, in file order, so that the error raised is the one a
    batch-by-batch read meets first; nothing of a window reaches the writers before all of
    it decoded.
    """

    def __init__(self, display: str, scene: Scene, t0_ns: int,
                 writers: dict[str, StreamWriter]) -> None:
        self.display, self.scene, self.t0_ns, self.writers = display, scene, t0_ns, writers
        self.window: list[ChannelBatch] = []
        self.messages = 0
        self.bytes = 0

    def add(self, batch: ChannelBatch) -> None:
        self.window.append(batch)
        self.messages += len(batch)
        self.bytes += len(batch.data)
        if self.messages >= WINDOW_MESSAGES or self.bytes >= WINDOW_BYTES:
            self.flush()

    def flush(self) -> None:
        """Decode the window's batches into the writers (raises the first error)."""
        batches, self.window, self.messages, self.bytes = self.window, [], 0, 0
        if len(batches) > 1:
            tables = self._joined(batches)
            if tables is not None:
                for name, table in tables:
                    self.writers[name].add(table)
                return
        for batch in batches:
            sd, table = self._table(batch)
            self.writers[sd.name].add(table)

    def _joined(self, batches: list[ChannelBatch]) -> list[tuple[str, pa.Table]] | None:
        """Each topic's batches joined and decoded; None if any of them raises."""
        by_topic: dict[str, list[ChannelBatch]] = {}
        for b in batches:
            by_topic.setdefault(b.topic, []).append(b)
        try:
            return [(sd.name, table) for sd, table in
                    (self._table(join_batches(group)) for group in by_topic.values())]
        except PedcliError:
            return None

    def _table(self, batch: ChannelBatch) -> tuple[StreamDef, pa.Table]:
        """One batch as its stream's rows; raises the batch's first error."""
        sd = BY_TOPIC[batch.topic]
        if batch.message_encoding != ls.MESSAGE_ENCODING:
            raise McapError(f"topic {batch.topic}: message encoding "
                            f"{batch.message_encoding!r}; expected 'json'", self.display)
        fields = decode_batch(batch.topic, batch.data, batch.bounds, batch.first_number,
                              self.display)
        t_s = ((batch.log_time_ns - self.t0_ns).astype(np.float64) / 1e9
               if sd.time_col == "t_s" else None)
        return sd, stream_table(sd, fields, t_s, self.scene, batch.first_number,
                                f"{batch.topic} message", self.display)


def read_mcap(path: Path | IO[bytes], display: str, part_prefix: Path,
              batch_messages: int = 8_192, scene_hint: tuple[Scene, int] | None = None,
              chunk_range: tuple[int, int] | None = None) -> McapRead:
    """Read an MCAP session (or, with ``chunk_range``, those chunks of it) into part files.

    ``scene_hint`` is ``(scene, t0_ns)`` of the session when it is already known (a chunk
    range need not hold the ``/scene`` message); every ``/scene`` message read is counted.
    """
    reader = McapBatchReader(path, name=display, batch_messages=batch_messages,
                             eager_topics=(ls.SCENE,), chunk_range=chunk_range)
    scene: Scene | None = None
    t0 = 0
    held: list[ChannelBatch] = []
    writers: dict[str, StreamWriter] = {}
    ignored: dict[str, int] = {}
    scene_messages = 0
    decoder: _Decoder | None = None
    if scene_hint is not None:
        scene, t0 = scene_hint
        writers = _writers(scene, part_prefix)
        decoder = _Decoder(display, scene, t0, writers)
    try:
        for batch in reader.batches():
            if batch.topic == ls.SCENE:
                scene_messages += len(batch)
                if scene is not None:
                    _same_scene(batch, scene, t0, display)
                    continue
                scene = _mcap_scene(batch, display)
                t0 = int(batch.log_time_ns[0])
                writers = _writers(scene, part_prefix)
                decoder = _Decoder(display, scene, t0, writers)
                for b in held:
                    decoder.add(b)
                held = []
                continue
            if batch.topic not in TOPIC_FIELDS:
                ignored[batch.topic] = ignored.get(batch.topic, 0) + len(batch)
                continue
            _one_schema(reader.stats, batch.topic, display)
            if decoder is None:
                held.append(batch)
            else:
                decoder.add(batch)
    except PedcliError:
        if decoder is not None:
            decoder.flush()  # an error of the batches read before comes first
        raise
    if decoder is not None:
        decoder.flush()
    if scene is None:
        if reader.stats.damaged:
            raise McapError("no /scene message could be read (file truncated or corrupt: "
                            f"{reader.stats.problems[0]})", display)
        raise SceneError("no /scene message; every MCAP session needs one (the scene object "
                         "of the log contract, first in the file)", display)
    counts = {name: w.close() for name, w in writers.items()}
    parts = {name: [str(w.part_path)] for name, w in writers.items() if w.counts.kept}
    return McapRead(scene, counts, parts, {name: w.bounds() for name, w in writers.items()},
                    reader.stats, ignored, scene_messages, t0_ns=t0)


def _one_schema(stats: ReadStats, topic: str, display: str) -> None:
    """Refuse a contract topic whose messages came on channels with different schemas:
    read under one topic's fields, the other schema's messages would be dropped as missing
    a field (or read with another field's meaning)."""
    clash = stats.schema_clash(topic)
    if clash is not None:
        raise McapError(f"topic {topic} is carried on channels with different schemas "
                        f"({clash}); pedcli reads one schema per topic of the log contract: "
                        "write each schema on its own topic, or keep one", display)


def ingest_mcap(index: int, path: Path | IO[bytes], display: str, part_prefix: Path,
                strict: bool = False, batch_messages: int = 8_192) -> SessionResult:
    """Read one MCAP session (a file, or a binary stream such as a pipe) into part files."""
    return mcap_result(index, display, read_mcap(path, display, part_prefix, batch_messages),
                       strict)


def mcap_result(index: int, display: str, rd: McapRead, strict: bool) -> SessionResult:
    """The session's result (report section, warnings) from what was read."""
    assert rd.scene is not None  # read_mcap raises without a scene
    st = rd.stats
    lost = (st.expected - st.messages) if st.expected is not None else None
    extra_scenes = rd.scene_messages - 1
    result = SessionResult(index, display, "mcap", rd.scene, {}, {}, reader={
        "mode": st.mode, "messages_recovered": st.messages, "messages_expected": st.expected,
        "messages_lost": lost, "skipped_chunks": st.skipped_chunks,
        "orphan_messages": st.orphan_messages}, ignored={
        "topics": dict(sorted(rd.ignored.items())), "extra_scene_messages": extra_scenes},
        start_time_ns=rd.t0_ns)
    assert rd.t0_ns is not None
    step = step_message(st.clock, [sd.topic for sd in STREAMS], rd.t0_ns)
    if step is not None:
        raise SchemaError(step, display)
    result.warnings += [f"{display}: /scene message: {n}" for n in rd.scene.notes]
    if st.damaged:
        announced = f" of {st.expected} announced" if st.expected is not None else ""
        result.warnings.append(
            f"{display}: truncated or corrupt MCAP: recovered {st.messages}{announced} "
            f"complete message(s) ({'; '.join(st.problems[:3])})")
    if st.orphan_messages:
        result.warnings.append(f"{display}: ignored {st.orphan_messages} message(s) of "
                               "undefined channels")
    for topic, n in sorted(rd.ignored.items()):
        result.warnings.append(f"{display}: ignored {n} message(s) on topic {topic}, which is "
                               "not in the log contract")
    if extra_scenes:
        result.warnings.append(f"{display}: ignored {extra_scenes} /scene message(s) after "
                               "the first")
    if rd.counts["pedestrians"].read == 0:
        result.warnings.append(f"{display}: no {ls.PEDESTRIAN_STATE} messages; the session "
                               "has no pedestrian samples")
    result.counts = dict(rd.counts)
    for sd in STREAMS:  # the step back in the file's order (not the reader's per channel)
        if sd.name in result.counts:
            result.counts[sd.name].back_step_s = st.clock.back.get(sd.topic, 0.0)
    result.parts = {k: list(v) for k, v in rd.parts.items()}
    _repair_warnings(result, strict)
    return result


# --- one MCAP session read as chunk ranges ---------------------------------------------------

def read_mcap_range(path: Path, display: str, part_prefix: Path, scene: Scene, t0_ns: int,
                    chunk_range: tuple[int, int]) -> McapRead:
    """One chunk range of an indexed MCAP session (a task of a parallel ingest).

    A :class:`PedcliError` is returned in :attr:`McapRead.error`, not raised, so that the
    session can be read again sequentially and fail exactly as it would have.
    """
    try:
        return read_mcap(path, display, part_prefix, scene_hint=(scene, t0_ns),
                         chunk_range=chunk_range)
    except PedcliError as exc:
        return McapRead(scene, {}, {}, {}, ReadStats(), {}, 0, error=exc)


def combine_ranges(display: str, scene: Scene, reads: list[McapRead], expected: int | None,
                   part_prefix: Path) -> McapRead | None:
    """Join the chunk ranges of one session (in file order) into what one reader would give.

    Parts are appended when each range's rows come after the previous ranges' rows
    (``(time, id)`` strictly greater); a stream whose ranges overlap is merged again into one
    part (:func:`part_file` of ``part_prefix``; sorted, first duplicate kept). Repair counts
    are summed; a sample earlier than the same entity's latest sample in a previous range
    would be counted differently, so then, and when a range failed or met undefined
    channels, ``None`` is returned: the caller reads the file sequentially (same output,
    warnings and errors).
    """
    if any(r.error is not None for r in reads):
        return None
    if any(r.stats.orphan_messages for r in reads[1:]):
        return None  # a channel may have been defined in an earlier range
    topics: dict[str, set[tuple[str, str, str]]] = {}
    for r in reads:
        for topic, seen in r.stats.schemas.items():
            topics.setdefault(topic, set()).update(seen)
    if any(len(sigs) > 1 for topic, sigs in topics.items() if topic in TOPIC_FIELDS):
        return None  # one topic, two schemas in different ranges: refused by one reader
    counts: dict[str, StreamCounts] = {}
    parts: dict[str, list[str]] = {}
    for sd in STREAMS:
        c = StreamCounts()
        latest: dict[Any, float] = {}
        last_key: tuple[Any, ...] | None = None
        ordered = True
        for r in reads:
            rc, b = r.counts[sd.name], r.bounds[sd.name]
            c.read += rc.read
            c.kept += rc.kept
            c.nonfinite += rc.nonfinite
            c.duplicates += rc.duplicates
            c.unsorted += rc.unsorted
            c.back_step_s = max(c.back_step_s, rc.back_step_s)
            c.implausible += rc.implausible
            for key, first in b.entity_first.items():
                if first < latest.get(key, -math.inf):
                    return None  # unsorted across the cut: counted only by one reader
            for key, t in b.entity_max.items():
                latest[key] = max(t, latest.get(key, -math.inf))
            if b.first_key is not None:
                if last_key is not None and not b.first_key > last_key:
                    ordered = False
                assert b.last_key is not None
                last_key = b.last_key if last_key is None else max(last_key, b.last_key)
        files = [p for r in reads for p in r.parts.get(sd.name, [])]
        if not ordered:
            w = StreamWriter(sd.spec, scene.session_id, sd.time_col, sd.id_col,
                             sd.finite_cols, part_file(part_prefix, f"{sd.name}.merged"),
                             _limits(sd))
            m = merge_parts(w, files)
            c.kept = m.kept
            c.duplicates += m.duplicates
            files = [str(w.part_path)] if m.kept else []
        counts[sd.name] = c
        if files:
            parts[sd.name] = files
    stats = ReadStats(mode="indexed", messages=sum(r.stats.messages for r in reads),
                      expected=expected,
                      skipped_chunks=sum(r.stats.skipped_chunks for r in reads),
                      orphan_messages=reads[0].stats.orphan_messages,
                      clock=ClockWatch.joined(r.stats.clock for r in reads),
                      problems=[p for r in reads for p in r.stats.problems])
    if stats.expected is not None and stats.messages < stats.expected and not stats.problems:
        stats.problems.append(f"{stats.expected - stats.messages} announced message(s) missing")
    ignored: dict[str, int] = {}
    for r in reads:
        for topic, n in r.ignored.items():
            ignored[topic] = ignored.get(topic, 0) + n
    return McapRead(scene, counts, parts, {}, stats, ignored,
                    sum(r.scene_messages for r in reads), t0_ns=reads[0].t0_ns)


def _flat(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, dict):
        return {k: v for key, val in obj.items() for k, v in _flat(val, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): obj}


def _same_scene(batch: ChannelBatch, scene: Scene, t0_ns: int, display: str) -> None:
    """Every later ``/scene`` message of a batch holds the session's scene
    (:func:`check_same_scene`)."""
    for k in range(len(batch)):
        a, b = batch.bounds[k].tolist()
        check_same_scene(batch.data[a:b], scene, f"{batch.topic} message {batch.first_number + k}",
                         (int(batch.log_time_ns[k]) - t0_ns) / 1e9, display)


def check_same_scene(payload: bytes, scene: Scene, what: str, at_s: float,
                     display: str) -> None:
    """A later scene message (a recorder re-publishing a latched topic) must hold the
    session's scene: one that moves the crosswalk or renames the session would leave the
    samples after it in the wrong frame, so it is refused, naming what changed (an
    unreadable one too: nothing tells what it held)."""
    try:
        obj = json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SceneError(f"{what}: not valid JSON ({exc})", display) from exc
    try:
        later = parse_scene(obj, display)
    except PedcliError as exc:
        raise SceneError(f"{what}: {exc.message}", display) from exc
    if later != scene:
        old, new = _flat(scene.to_dict()), _flat(later.to_dict())
        changed = ", ".join(f"{key} {old[key]!r} -> {new[key]!r}" for key in old
                            if old[key] != new[key])
        raise SceneError(f"{what} (t = {at_s:.3f} s) is another scene than the first "
                         f"({changed}); a session has one scene: split the log where the "
                         "scene changes", display)


def _mcap_scene(batch: ChannelBatch, display: str) -> Scene:
    try:
        obj = json.loads(batch.payloads[0])
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SceneError(f"/scene message: not valid JSON ({exc})", display) from exc
    return parse_scene(obj, display)


# --- CSV ------------------------------------------------------------------------------------

def ingest_csv(index: int, folder: Path, display: str, part_prefix: Path,
               strict: bool = False, block_bytes: int = 4 << 20) -> SessionResult:
    """Read one CSV session folder into part files (:func:`part_file` of ``part_prefix``)."""
    from pedcli.io.log_writer import CSV_FILES  # the writer's modules (pandas): CSV only

    for name in ("scene.json", *CSV_FILES.values()):  # a pipe blocks, /dev/zero never ends
        check_regular(folder / name, f"{display.rstrip('/')}/{name}")
    scene = load_scene_json(folder / "scene.json")
    writers = _writers(scene, part_prefix)
    result = SessionResult(index, display, "csv", scene, {}, {}, reader={"mode": "csv"})
    result.warnings += [f"{display.rstrip('/')}/scene.json: {n}" for n in scene.notes]
    for sd in STREAMS:
        file = folder / CSV_FILES[sd.name]
        shown = f"{display.rstrip('/')}/{CSV_FILES[sd.name]}"
        if file.is_symlink() and not file.exists():
            # present but unreadable: a broken link is not an absent optional stream
            raise InputError("broken symbolic link (its target does not exist)", shown)
        if not file.exists():
            if not sd.optional:
                raise SchemaError(f"no {CSV_FILES[sd.name]}; every CSV session needs one "
                                  f"(columns {','.join(CSV_COLUMNS[sd.name][0])})", display)
            result.reader.setdefault("absent_files", []).append(CSV_FILES[sd.name])
            continue
        types, required = CSV_COLUMNS[sd.name]
        if file.is_file() and (note := damage_note(file)):
            result.warnings.append(f"{shown}: {note}")
        for table, first_line in iter_csv_batches(file, types, required, block_bytes):
            check_fields(sd.topic, table, first_line, shown, "line")
            t_s = _f64(table.column("t_s")) if "t_s" in table.column_names else None
            writers[sd.name].add(stream_table(sd, table, t_s, scene, first_line, "line", shown))
    if writers["pedestrians"].counts.read == 0:
        result.warnings.append(f"{display.rstrip('/')}/{CSV_FILES['pedestrians']}: no rows; "
                               "the session has no pedestrian samples")
    _finish(result, writers, strict)
    return result

