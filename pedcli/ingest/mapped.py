"""Ingest one MCAP session of another system through a topic map (``ingest --topics``).

Messages are decoded by the decoders made for their encodings: ROS 2 CDR with
``mcap-ros2-support``, protobuf with ``mcap-protobuf-support``, JSON with :mod:`json`; the
map (:mod:`pedcli.ingest.topicmap`) says which fields are the contract's. From there the
samples take the regular path: world -> crosswalk frame, session time, the stream writers'
repairs and counts (:mod:`pedcli.ingest.session`). Session time zero (``start_time_ns``):
the scene message's log_time when the scene comes from a topic; else the side file's
``start_time_ns`` when it has one; else the time of the first mapped sample in file order.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from pedcli.errors import McapError, SceneError, SchemaError
from pedcli.ingest.decode import TOPIC_FIELDS, check_fields
from pedcli.ingest.session import (
    BY_TOPIC,
    SessionResult,
    _finish,
    _writers,
    check_same_scene,
    stream_table,
)
from pedcli.ingest.streams import StreamWriter
from pedcli.ingest.topicmap import STREAM_TOPICS, Path_, Rule, TopicMap, Value
from pedcli.io.clock import ClockWatch, step_message
from pedcli.io.files import check_regular
from pedcli.io.mcap_reader import _DAMAGE_OR_OS
from pedcli.scene import Scene, parse_scene

FLUSH_ROWS = 8_192
Decoder = Callable[[bytes], Any]


class JsonDecoderFactory:
    """JSON messages (``message_encoding == "json"``), as :mod:`mcap.decoder` factories do."""

    def decoder_for(self, message_encoding: str, schema: Any) -> Decoder | None:
        return json.loads if message_encoding == "json" else None


def _factories() -> list[Any]:
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
    from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

    return [Ros2DecoderFactory(), ProtobufDecoderFactory(), JsonDecoderFactory()]


def _messages(path: Path, display: str, topics: list[str] | None,
              damage: list[str] | None = None) -> Iterator[Any]:
    """``(schema, channel, message)`` in file order; damage -> :class:`McapError`.

    The seeking reader needs the summary at the end of the file. A bag whose recorder was
    killed (no summary, the last chunk cut) is read again record by record: its complete
    chunks' messages are yielded and ``damage`` gets one note of what was lost (the default
    contract's reader recovers such files the same way); with ``damage`` None, or when not
    one message can be read, it is refused as before."""
    from mcap.exceptions import McapError as LibMcapError
    from mcap.reader import NonSeekingReader, make_reader

    check_regular(path, display)
    damaged: tuple[type[BaseException], ...] = (LibMcapError, ValueError, KeyError,
                                                *_DAMAGE_OR_OS)
    yielded = 0
    try:
        with open(path, "rb") as fh:
            for item in make_reader(fh).iter_messages(topics=topics, log_time_order=False):
                yielded += 1
                yield item
        return
    except FileNotFoundError as exc:
        raise McapError("no such file; expected an MCAP file", display) from exc
    except damaged as exc:
        error = McapError(f"cannot read this MCAP file ({type(exc).__name__}: {exc})", display)
        if yielded or damage is None:
            raise error from exc
    recovered = 0
    try:
        with open(path, "rb") as fh:
            for item in NonSeekingReader(fh).iter_messages(topics=topics,
                                                           log_time_order=False):
                recovered += 1
                yield item
    except damaged as exc2:
        if not recovered:
            raise error from exc2
        damage.append(f"{display}: truncated or corrupt MCAP: recovered {recovered} complete "
                      "message(s) (the file ends in a truncated or corrupt record after "
                      f"them: {type(exc2).__name__}{f': {exc2}' if str(exc2) else ''})")
        return
    if not recovered:
        raise error


def _get(obj: Any, path: Path_) -> Any:
    """The value at ``path`` in a decoded message (dict for JSON, attributes otherwise)."""
    for key in path:
        obj = obj[key] if isinstance(key, int) or isinstance(obj, dict) else getattr(obj, key)
    return obj


def _resolve(v: Value, msg: Any) -> Any:
    if v.path is None and v.norm is None:
        return v.constant
    if v.norm is not None:
        return math.hypot(*(float(_get(msg, p)) for p in v.norm))
    assert v.path is not None
    raw = _get(msg, v.path)
    if v.mapping is not None:
        table = dict(v.mapping)
        if raw not in table and str(raw) not in table:
            raise ValueError(f"value {raw!r} is not in its map ({', '.join(map(str, table))})")
        raw = table[raw] if raw in table else table[str(raw)]
    return raw


def _time_ns(rule: Rule, msg: Any, message: Any) -> int:
    if rule.time == "log_time":
        return int(message.log_time)
    if rule.time == "publish_time":
        return int(message.publish_time)
    assert not isinstance(rule.time, str)
    t = _get(msg, rule.time)
    if rule.time_unit_ns is not None:
        if isinstance(t, int) and not isinstance(t, bool):
            return t * rule.time_unit_ns  # exact (a float of epoch ns keeps ~0.25 us)
        return round(float(t) * rule.time_unit_ns)
    for sec, frac in (("sec", "nanosec"), ("sec", "nsec"), ("seconds", "nanos")):
        if hasattr(t, sec) or (isinstance(t, dict) and sec in t):
            return int(_get(t, (sec,))) * 1_000_000_000 + int(_get(t, (frac,)))
    raise ValueError("time field is not a Time (sec + nanosec); give {field: ..., unit: ...}")


@dataclass
class _Buffer:
    """Mapped samples of one stream waiting to be written (message order)."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    times_ns: list[int] = field(default_factory=list)
    first: int = 1  # 1-based number of rows[0] among the stream's mapped messages


def _check(name: str, value: Any, typ: pa.DataType) -> Any:
    """A mapped value in the contract's type (ids may be integers: made strings)."""
    if value is None:
        return None
    if pa.types.is_string(typ):
        if isinstance(value, int) and not isinstance(value, bool):
            return str(value)
        if isinstance(value, str):
            return value
    elif pa.types.is_boolean(typ):
        if isinstance(value, bool):
            return value
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        if pa.types.is_integer(typ) and float(value) != int(value):
            raise ValueError(f"{name} must be an integer, found {value!r}")
        return int(value) if pa.types.is_integer(typ) else float(value)
    raise ValueError(f"{name} must be {typ}, found {value!r}")


class _Session:
    """The state of one mapped read: scene, writers, buffers, counts."""

    def __init__(self, tmap: TopicMap, display: str, scene: Scene, t0_ns: int | None,
                 writers: dict[str, StreamWriter]) -> None:
        self.tmap, self.display, self.scene, self.t0_ns = tmap, display, scene, t0_ns
        self.writers = writers
        self.rules = {r.topic: r for r in tmap.rules}
        self.buffers = {name: _Buffer() for name in STREAM_TOPICS}
        self.mapped: dict[str, int] = {}
        self.ignored: dict[str, int] = {}
        self.decoders: dict[int, Decoder] = {}
        self.factories = _factories()
        self.clock = ClockWatch()  # the streams' times in file order (pedcli.io.clock)
        self._order: tuple[list[int], list[int]] = ([], [])
        self._codes = {r.topic: k for k, r in enumerate(tmap.rules)}

    def decoder(self, schema: Any, channel: Any) -> Decoder:
        dec = self.decoders.get(channel.id)
        if dec is None:
            # the ROS 2 schema parser prints a line on stderr before raising: the error
            # it raises is the one pedcli reports
            with contextlib.redirect_stderr(io.StringIO()):
                for factory in self.factories:
                    dec = factory.decoder_for(channel.message_encoding, schema)
                    if dec is not None:
                        break
            if dec is None:
                raise McapError(
                    f"topic {channel.topic}: message encoding {channel.message_encoding!r} "
                    f"(schema encoding {getattr(schema, 'encoding', None)!r}) has no decoder; "
                    "supported: cdr (ROS 2 .msg schemas), protobuf, json", self.display)
            self.decoders[channel.id] = dec
        return dec

    def add(self, schema: Any, channel: Any, message: Any) -> None:
        rule = self.rules.get(channel.topic)
        if rule is None:
            self.ignored[channel.topic] = self.ignored.get(channel.topic, 0) + 1
            return
        n = self.mapped.get(rule.topic, 0) + 1
        self.mapped[rule.topic] = n
        where = f"{rule.topic} message {n}"
        mapping = f" (topic map {Path(self.tmap.source).name})"  # the bag and map disagree
        spec = TOPIC_FIELDS[STREAM_TOPICS[rule.stream]].schema
        try:
            msg = self.decoder(schema, channel)(message.data)
            row = {name: _check(name, _resolve(v, msg), spec.field(name).type)
                   for name, v in rule.fields}
            t_ns = _time_ns(rule, msg, message)
        except McapError:
            raise
        except (AttributeError, KeyError, IndexError, TypeError) as exc:
            raise SchemaError(f"{where}: the topic map names a field the message does not "
                              f"have ({type(exc).__name__}: {exc}); constants are written "
                              "{value: ...}" + mapping, self.display) from exc
        except Exception as exc:  # the decoders' own errors, bad values
            raise SchemaError(f"{where}: {exc}{mapping}", self.display) from exc
        if self.t0_ns is None:
            self.t0_ns = t_ns
        self._order[0].append(self._codes[rule.topic])
        self._order[1].append(t_ns)
        if len(self._order[0]) >= FLUSH_ROWS:
            self.flush_clock()
        buf = self.buffers[rule.stream]
        buf.rows.append(row)
        buf.times_ns.append(t_ns)
        if len(buf.rows) >= FLUSH_ROWS:
            self.flush(rule.stream)

    def flush_clock(self) -> None:
        keys, times = self._order
        if keys:
            self.clock.add(np.asarray(keys, np.int64),
                           {k: name for name, k in self._codes.items()},
                           np.asarray(times, np.int64))
        self._order = ([], [])

    def flush(self, stream: str) -> None:
        buf = self.buffers[stream]
        if not buf.rows:
            return
        topic = STREAM_TOPICS[stream]
        spec = TOPIC_FIELDS[topic].schema
        table = pa.table({f.name: pa.array([r.get(f.name) for r in buf.rows], type=f.type)
                          for f in spec})
        what = f"{stream} (mapped) message"
        check_fields(topic, table, buf.first, self.display, what)
        assert self.t0_ns is not None
        t_s = (np.asarray(buf.times_ns, dtype=np.int64) - self.t0_ns).astype(np.float64) / 1e9
        sd = BY_TOPIC[topic]
        self.writers[stream].add(stream_table(sd, table, t_s, self.scene, buf.first, what,
                                              self.display))
        self.buffers[stream] = _Buffer(first=buf.first + len(buf.rows))


def _scene(tmap: TopicMap, path: Path, display: str) -> tuple[Scene, int | None]:
    """The session's scene and, when known before reading, its time zero (ns)."""
    if tmap.scene_topic is not None:
        for _schema, _channel, message in _messages(path, display, [tmap.scene_topic], []):
            try:
                obj = json.loads(message.data)
            except (UnicodeDecodeError, ValueError, RecursionError) as exc:
                raise SceneError(f"{tmap.scene_topic} message: not valid JSON ({exc})",
                                 display) from exc
            scene = parse_scene(obj, display)
            return replace(scene, notes=tuple(f"{display}: {tmap.scene_topic} message: {n}"
                                              for n in scene.notes)), int(message.log_time)
        raise SceneError(f"no {tmap.scene_topic} message (the scene topic of the topic map "
                         f"{tmap.source})", display)
    side = tmap.scene_path(path)
    check_regular(side)
    if not side.is_file():
        raise SceneError(f"no scene side file {side} (topic map {tmap.source}: scene.file)",
                         display)
    try:
        obj = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise SceneError(f"not a readable JSON scene: {exc}", side) from exc
    start = obj.get("start_time_ns") if isinstance(obj, dict) else None
    if start is not None and (isinstance(start, bool) or not isinstance(start, int)):
        raise SceneError(f"scene: start_time_ns must be an integer (ns), found {start!r}", side)
    scene = parse_scene(obj, side, extra_keys=("start_time_ns",))
    return replace(scene, notes=tuple(f"{side}: {n}" for n in scene.notes)), start


def ingest_mapped(index: int, path: Path, display: str, part_prefix: Path, tmap: TopicMap,
                  strict: bool = False) -> SessionResult:
    """Read one MCAP session through ``tmap`` into part files (``part_prefix``: see
    :func:`pedcli.ingest.session.part_file`)."""
    scene, t0 = _scene(tmap, path, display)
    writers = _writers(scene, part_prefix)
    state = _Session(tmap, display, scene, t0, writers)
    scenes = 0
    damage: list[str] = []
    for schema, channel, message in _messages(path, display, None, damage):
        if channel.topic != tmap.scene_topic:
            state.add(schema, channel, message)
            continue
        scenes += 1
        if scenes > 1:  # the first is the scene read above
            check_same_scene(message.data, scene, f"{channel.topic} message {scenes}",
                             (message.log_time - (t0 if t0 is not None else 0)) / 1e9, display)
    for stream in STREAM_TOPICS:
        state.flush(stream)
    state.flush_clock()
    step = step_message(state.clock, [r.topic for r in tmap.rules], state.t0_ns or 0)
    if step is not None:
        raise SchemaError(f"{step} (streams of the topic map {Path(tmap.source).name})",
                          display)
    result = SessionResult(index, display, "mcap", scene, {}, {}, reader={
        "mode": "topic map", "topic_map": tmap.source,
        "mapped_messages": dict(sorted(state.mapped.items()))},
        ignored={"topics": dict(sorted(state.ignored.items()))}, start_time_ns=state.t0_ns)
    result.warnings += list(scene.notes)
    result.warnings += damage
    for topic in sorted(tmap.topics - set(state.mapped)):
        result.warnings.append(f"{display}: no message on topic {topic} (named in the topic "
                               f"map {tmap.source})")
    for topic, n in sorted(state.ignored.items()):
        result.warnings.append(f"{display}: ignored {n} message(s) on topic {topic}, which the "
                               "topic map does not name")
    if scenes > 1:
        result.warnings.append(f"{display}: ignored {scenes - 1} {tmap.scene_topic} message(s) "
                               "after the first (the same scene)")
    _finish(result, writers, strict)
    return result
