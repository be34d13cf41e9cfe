"""Hostile-input generator (reliability round 4): valid inputs of every command, mutated.

``base(root)`` writes one valid input of every command under ``root`` (from the repo's
sample logs, the shipped gap model and, for ``convert dut``, a DUT clip when
``../shared/data`` is there). ``cases()`` lists every ``Case``: a command, the input file it
damages (a path relative to the inputs) and a named mutation. ``run_case`` copies the
inputs, applies the mutation, runs ``pedcli`` in-process and returns an ``Outcome``:
exit code, stderr lines, whether a traceback or a stray line was printed, whether the
inputs or anything outside ``--out`` changed, and the output folder's files.

Mutations are generic (they know the file's format, not its meaning): truncation at many
offsets, byte flips, empty files, a folder in the file's place, other text encodings
(UTF-16, Latin-1, a BOM, CRLF), NUL bytes; for tables each column dropped, renamed,
duplicated, set to NaN / inf / text / 1e308 / empty in one row, rows repeated, reversed,
repeated time stamps, a header only; Parquet columns of the wrong type; JSON leaves of the
wrong type, unknown and missing keys; MCAP schema and message encodings changed, an
unknown chunk compression, JSON messages with fields of the wrong type; a ROS 2 bag whose
topic map points at fields of the wrong type; pipelines with cycles, unknown keys and
paths escaping their folder.

``EXPECT`` says what each mutation may lead to (``refused``: one line, exit 2; ``warned``:
exit 0 with a ``warning:`` line; ``same``: exit 0 with outputs identical to the valid
input's; ``ok``: exit 0). Anything else -- a traceback, an exit code other than 0 or 2, a
refusal that is not one line naming the file, output left after a refusal, a write outside
``--out`` -- is a failure whatever the mutation.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import shutil
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parents[2]
SAMPLE_LOGS = REPO / "sample_logs"
DUT_CLIP = REPO.parent / "shared" / "data" / "dut"
DUT_NN = "02"  # the smallest shared clip (538 pedestrian rows): quick to convert

# ---------------------------------------------------------------- valid inputs


def _pipeline_text(root: Path) -> str:
    """A two-stage pipeline (ingest, features) of ``root/logs/session`` in
    ``root/pipeline/work``."""
    return (f"description: a tiny pipeline\nwork: {root / 'pipeline' / 'work'}\n"
            f"vars:\n  logs: {root / 'logs' / 'session'}\n"
            "stages:\n"
            "  ingest:\n    command: ingest ${logs} --out ${out}\n"
            "    out: ${work}/tracks\n    deps: [\"${logs}\"]\n"
            "  features:\n    command: features ${work}/tracks --out ${out}\n"
            "    out: ${work}/features\n    deps: [\"${work}/tracks\"]\n")


def base(root: Path) -> dict[str, Path]:
    """Write the valid inputs under ``root``; return the folder of each command's input."""
    from pedcli.cli import main

    logs = root / "logs"
    shutil.copytree(SAMPLE_LOGS / "csv" / "p01-normal", logs / "session")
    shutil.copy(SAMPLE_LOGS / "mcap" / "p01-aggressive.mcap", logs / "run.mcap")
    _ros2(logs / "ros2")
    quiet = ["--quiet"]
    with _silenced():
        _main(main, ["ingest", str(logs / "session"), str(logs / "run.mcap"),
                     "--out", str(root / "tracks"), *quiet])
        _main(main, ["features", str(root / "tracks"), "--out", str(root / "features"),
                     *quiet])
        (root / "gaps").mkdir()
        _gaps_table(root / "features" / "gaps.parquet", root / "gaps")
        (root / "model").mkdir()
        shutil.copy(REPO / "pedcli" / "data" / "default_gap_model.skops",
                    root / "model" / "gap_model.skops")
        _main(main, ["predict", str(root / "tracks"), "--out", str(root / "predictions"),
                     *PREDICT_OPTIONS, *quiet])
        _main(main, ["evaluate", str(root / "predictions"), "--out",
                     str(root / "results" / "evaluation"), *quiet])
        _main(main, ["compare", str(root / "features"), "--out",
                     str(root / "results" / "comparison"), "--bootstrap", "0", *quiet])
    (root / "reference").mkdir()
    shutil.copy(REPO / "pedcli" / "data" / "references" / "brewer2006.yaml",
                root / "reference" / "ref.yaml")
    (root / "pipeline").mkdir()
    (root / "pipeline" / "pipe.yaml").write_text(_pipeline_text(root))
    (root / "params").mkdir()
    shutil.copy(REPO / "pedcli" / "data" / "simulator_params.json",
                root / "params" / "params.json")
    if (DUT_CLIP / f"intersection_{DUT_NN}_traj_ped_filtered.csv").exists():
        (root / "dut").mkdir()
        for p in DUT_CLIP.glob(f"intersection_{DUT_NN}_*"):
            shutil.copy(p, root / "dut" / p.name)
            (root / "dut" / p.name).chmod(0o644)
        # round 6: the same clip as a generic top-view dataset for `convert tracks`
        (root / "tracks-src").mkdir()
        for kind in ("ped", "veh"):
            src = DUT_CLIP / f"intersection_{DUT_NN}_traj_{kind}_filtered.csv"
            shutil.copy(src, root / "tracks-src" / f"{kind}.csv")
            (root / "tracks-src" / f"{kind}.csv").chmod(0o644)
        (root / "tracks-src" / "spec.yaml").write_text(TRACKS_SPEC)
    return {p.name: p for p in root.iterdir()}


# a `convert tracks` spec of DUT clip 02's two files (docs/convert-tracks.md)
TRACKS_SPEC = """columns: {frame: frame, id: id, x: x_est, y: y_est}
fps: 23.98
condition: hdv
scene: {crosswalk_centre_m: [14.0, 12.0], road_heading_rad: 1.5708, lanes: 2,
        lane_width_m: 3.5, crosswalk_width_m: 4.0}
sessions:
  - id: c02
    sources:
      - {files: ped.csv, agent: pedestrian}
      - {files: veh.csv, agent: vehicle}
"""


def _gaps_table(features_gaps: Path, folder: Path) -> None:
    """gaps.csv and gaps.parquet for train: the sample logs' gaps and a copy of them as a
    second participant (train needs 10 gaps and both classes; the sample logs hold ~10)."""
    import pandas as pd

    one = pq.read_table(features_gaps).to_pandas()
    two = one.assign(session_id=one["session_id"] + "-copy", participant_id="p02")
    both = pd.concat([one, two], ignore_index=True)
    both.to_csv(folder / "gaps.csv", index=False)
    both.to_parquet(folder / "gaps.parquet", index=False)


def _ros2(folder: Path) -> None:
    from tests.ingest.ros2_bag import TOPIC_MAP, write_bag

    folder.mkdir(parents=True)
    write_bag(folder / "bag.mcap", seconds=2.0, ped_hz=10.0)
    (folder / "topics.yaml").write_text(TOPIC_MAP)


PROGRESS = re.compile(r"^[\w -]+: (done )?\d")
PREDICT_OPTIONS = ["--horizon-s", "2", "--stride-s", "2", "--samples", "1"]

# command -> (input folders the case needs, argv builder from the case's root)
Argv = Callable[[Path], list[str]]
COMMANDS: dict[str, tuple[tuple[str, ...], Argv]] = {
    "ingest-csv": (("logs",), lambda r: ["ingest", str(r / "logs" / "session")]),
    "ingest-mcap": (("logs",), lambda r: ["ingest", str(r / "logs" / "run.mcap")]),
    "ingest-ros2": (("logs",), lambda r: ["ingest", str(r / "logs" / "ros2" / "bag.mcap"),
                                          "--topics", str(r / "logs" / "ros2" / "topics.yaml")]),
    "features": (("tracks",), lambda r: ["features", str(r / "tracks")]),
    "train-csv": (("gaps",), lambda r: ["train", str(r / "gaps" / "gaps.csv"), "--models",
                                        "logreg", "--no-ranking"]),
    "train-parquet": (("gaps",), lambda r: ["train", str(r / "gaps" / "gaps.parquet"),
                                            "--models", "logreg", "--no-ranking"]),
    "predict": (("tracks", "model"), lambda r: ["predict", str(r / "tracks"), "--model",
                                                str(r / "model"), *PREDICT_OPTIONS]),
    "evaluate": (("predictions",), lambda r: ["evaluate", str(r / "predictions")]),
    "compare": (("features",), lambda r: ["compare", str(r / "features"), "--bootstrap", "0"]),
    "compare-reference": (("features", "reference"), lambda r: [
        "compare", str(r / "features"), "--bootstrap", "0", "--reference",
        str(r / "reference" / "ref.yaml")]),
    "report": (("results",), lambda r: ["report", str(r / "results")]),
    "convert-dut": (("dut",), lambda r: ["convert", "dut", str(r / "dut")]),
    "convert-tracks": (("tracks-src",), lambda r: ["convert", "tracks",
                                                   str(r / "tracks-src" / "spec.yaml")]),
    "run": (("pipeline", "logs"), lambda r: ["run", str(r / "pipeline" / "pipe.yaml")]),
    "simulate": (("params",), lambda r: ["simulate", "-n", "1", "--conditions", "normal",
                                         "--crossings", "1", "--params",
                                         str(r / "params" / "params.json")]),
}

# ---------------------------------------------------------------- mutations

Mutate = Callable[[Path], None]


def _rewrite(fn: Callable[[bytes], bytes]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_bytes(fn(p.read_bytes()))
    return apply


def _truncate(frac: float) -> Mutate:
    return _rewrite(lambda b: b[:max(1, min(len(b) - 1, int(len(b) * frac)))])


def _flip(frac: float) -> Mutate:
    def fn(b: bytes) -> bytes:
        i = min(len(b) - 1, int(len(b) * frac))
        return b[:i] + bytes([b[i] ^ 0xFF]) + b[i + 1:]
    return _rewrite(fn)


def _to_folder(p: Path) -> None:
    p.unlink()
    p.mkdir()
    (p / "inside.txt").write_text("a folder where a file belongs\n")


def _garbage(b: bytes) -> bytes:
    x, out = 12345, bytearray()
    for _ in range(max(64, min(len(b), 4096))):
        x = (1103515245 * x + 12345) % 2**31
        out.append(x >> 16 & 0xFF)
    return bytes(out)


BYTES: dict[str, Mutate] = {
    "empty": _rewrite(lambda b: b""),
    "one byte": _rewrite(lambda b: b[:1]),
    "folder instead": _to_folder,
    "random bytes": _rewrite(_garbage),
    "NUL inside": _rewrite(lambda b: b[:len(b) // 2] + b"\x00" + b[len(b) // 2:]),
    **{f"truncated at {f:.0%}": _truncate(f) for f in (0.05, 0.3, 0.6, 0.9)},
    "last byte cut": _rewrite(lambda b: b[:-1]),
    **{f"byte flipped at {f:.0%}": _flip(f) for f in (0.02, 0.5, 0.97)},
}


def _text(fn: Callable[[str], str], encoding: str = "utf-8") -> Mutate:
    def apply(p: Path) -> None:
        p.write_bytes(fn(p.read_text(encoding="utf-8")).encode(encoding))
    return apply


def _sub(old: str, new: str) -> Mutate:
    """A text mutation replacing the first ``old`` with ``new``."""
    return _text(lambda t: t.replace(old, new, 1))


def _latin1(text: str) -> str:
    # an accented letter in the first line's first word (a name, a key): Latin-1 bytes
    i = next((k for k, c in enumerate(text) if c.isalpha()), 0)
    return text[:i] + "é" + text[i:]


def _accent_in_data(text: str) -> str:
    lines = text.split("\n")
    if len(lines) > 1:
        lines[1] = "é" + lines[1]
    return "\n".join(lines)


TEXT: dict[str, Mutate] = {
    "utf-16": _text(lambda t: t, "utf-16"),
    "utf-16-le without BOM": _text(lambda t: t, "utf-16-le"),
    "latin-1 accent in a name": _text(_latin1, "latin-1"),
    "latin-1 accent in the data": _text(_accent_in_data, "latin-1"),
}
# text a reader should take as it is (same output as the valid file)
TEXT_SAME: dict[str, Mutate] = {
    "utf-8 BOM": _text(lambda t: "\ufeff" + t),
    "CRLF line ends": _text(lambda t: t.replace("\r\n", "\n").replace("\n", "\r\n")),
}


# ---- CSV tables
def _csv_edit(fn: Callable[[list[str], list[list[str]]], tuple[list[str], list[list[str]]]]
              ) -> Mutate:
    def apply(p: Path) -> None:
        rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
        header, body = fn(rows[0], rows[1:])
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows([header, *body])
        p.write_text(buf.getvalue(), encoding="utf-8")
    return apply


def _cell(col: int, value: str, row: int | None = None) -> Mutate:
    def fn(h: list[str], b: list[list[str]]) -> tuple[list[str], list[list[str]]]:
        k = len(b) // 2 if row is None else row
        b[k][col] = value
        return h, b
    return _csv_edit(fn)


def _numeric(cells: list[str]) -> bool:
    try:
        [float(c) for c in cells if c != ""]
    except ValueError:
        return False
    return any(c != "" for c in cells)


BAD_CELLS = {"NaN": "nan", "inf": "inf", "text": "abc", "1e308": "1e308", "empty": "",
             "-1e308": "-1e308", "10**400": "1" + "0" * 400}


def csv_mutations(p: Path) -> dict[str, Mutate]:
    """Column and row mutations of one CSV table (its columns read from ``p``)."""
    rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    header, body = rows[0], rows[1:]
    out: dict[str, Mutate] = {}
    for i, name in enumerate(header):
        out[f"column {name} dropped"] = _csv_edit(
            lambda h, b, i=i: ([c for k, c in enumerate(h) if k != i],
                               [[c for k, c in enumerate(r) if k != i] for r in b]))
        out[f"column {name} renamed"] = _csv_edit(
            lambda h, b, i=i: ([c + "_renamed" if k == i else c for k, c in enumerate(h)], b))
        out[f"column {name} twice"] = _csv_edit(
            lambda h, b, i=i: ([*h, h[i]], [[*r, r[i]] for r in b]))
        kinds = BAD_CELLS if _numeric([r[i] for r in body]) else {"empty": "", "NaN": "nan"}
        for kind, value in kinds.items():
            out[f"{kind} in column {name}"] = _cell(i, value)
    out["every row twice"] = _csv_edit(lambda h, b: (h, [r for r in b for _ in (0, 1)]))
    out["rows reversed"] = _csv_edit(lambda h, b: (h, b[::-1]))
    out["header only"] = _csv_edit(lambda h, b: (h, []))
    out["one row"] = _csv_edit(lambda h, b: (h, b[:1]))
    out["semicolon separated"] = _text(lambda t: t.replace(",", ";"))
    out["short row"] = _csv_edit(lambda h, b: (h, [*b[:3], b[3][:-1], *b[4:]]))
    out["long row"] = _csv_edit(lambda h, b: (h, [*b[:3], [*b[3], "1"], *b[4:]]))
    time_col = next((i for i, n in enumerate(header) if n in ("t_s", "frame")), None)
    if time_col is not None:
        out["time stamps repeated"] = _csv_edit(
            lambda h, b: (h, [[*r[:time_col], b[k - k % 2][time_col], *r[time_col + 1:]]
                              for k, r in enumerate(b)]))
    return out


def csv_same(p: Path) -> dict[str, Mutate]:
    """Layout changes a CSV reader should not see: column order, an unknown column."""
    return {"columns reversed": _csv_edit(lambda h, b: (h[::-1], [r[::-1] for r in b])),
            "unknown column added": _csv_edit(
                lambda h, b: ([*h, "comment"], [[*r, "x"] for r in b])),
            **TEXT_SAME}


# ---- Parquet tables
def _pq_edit(fn: Callable[[pa.Table], pa.Table]) -> Mutate:
    def apply(p: Path) -> None:
        pq.write_table(fn(pq.read_table(p)), p)
    return apply


def _set(table: pa.Table, name: str, values: pa.Array) -> pa.Table:
    i = table.schema.get_field_index(name)
    return table.set_column(i, pa.field(name, values.type), values)


def _one_cell(name: str, value: Any) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        col = t.column(name).to_pylist()
        col[len(col) // 2] = value
        try:
            return _set(t, name, pa.array(col, type=t.schema.field(name).type))
        except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError):
            return _set(t, name, pa.array([str(v) for v in col]))
    return fn


def _retyped(name: str) -> Callable[[pa.Table], pa.Table]:
    def fn(t: pa.Table) -> pa.Table:
        typ = t.schema.field(name).type
        col = t.column(name)
        if pa.types.is_string(typ) or pa.types.is_large_string(typ):  # ids as numbers
            codes = {v: k for k, v in enumerate(dict.fromkeys(col.to_pylist()))}
            return _set(t, name, pa.array([codes[v] for v in col.to_pylist()], pa.int64()))
        return _set(t, name, pa.array([str(v) for v in col.to_pylist()]))
    return fn


def parquet_mutations(p: Path) -> dict[str, Mutate]:
    """Column and row mutations of one Parquet table."""
    table = pq.read_table(p)
    out: dict[str, Mutate] = {}
    for name in table.column_names:
        typ = table.schema.field(name).type
        out[f"column {name} dropped"] = _pq_edit(lambda t, n=name: t.drop_columns([n]))
        out[f"column {name} renamed"] = _pq_edit(
            lambda t, n=name: t.rename_columns([c + "_renamed" if c == n else c
                                                for c in t.column_names]))
        out[f"column {name} twice"] = _pq_edit(
            lambda t, n=name: t.append_column(n, t.column(n)))
        out[f"column {name} of another type"] = _pq_edit(_retyped(name))
        if table.num_rows:
            out[f"null in column {name}"] = _pq_edit(_one_cell(name, None))
        if pa.types.is_floating(typ) and table.num_rows:
            for kind, value in (("NaN", math.nan), ("inf", math.inf), ("1e308", 1e308),
                                ("-inf", -math.inf)):
                out[f"{kind} in column {name}"] = _pq_edit(_one_cell(name, value))
        if pa.types.is_integer(typ) and table.num_rows:
            out[f"-2**63 in column {name}"] = _pq_edit(_one_cell(name, -2**63))
    out["every row twice"] = _pq_edit(lambda t: pa.concat_tables([t, t]))
    out["rows reversed"] = _pq_edit(lambda t: t.take(list(range(t.num_rows))[::-1]))
    out["no rows"] = _pq_edit(lambda t: t.slice(0, 0))
    out["one row"] = _pq_edit(lambda t: t.slice(0, 1))
    out["CSV text instead"] = lambda q: q.write_text(
        pq.read_table(q).to_pandas().head(20).to_csv(index=False))
    return out


def parquet_same(p: Path) -> dict[str, Mutate]:
    """Storage changes a Parquet reader should not see."""
    return {"columns reversed": _pq_edit(lambda t: t.select(t.column_names[::-1])),
            "other compression and row groups": lambda q: pq.write_table(
                pq.read_table(q), q, compression="gzip", row_group_size=7)}


# ---- JSON documents
def _json_edit(fn: Callable[[Any], Any]) -> Mutate:
    def apply(p: Path) -> None:
        p.write_text(json.dumps(fn(json.loads(p.read_text(encoding="utf-8")))))
    return apply


def _leaves(obj: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(obj, list) and obj and not all(isinstance(v, (int, float)) for v in obj):
        for k, v in enumerate(obj[:3]):
            yield from _leaves(v, (*path, k))
    else:
        yield path, obj


def _at(path: tuple[Any, ...], value: Any) -> Callable[[Any], Any]:
    def fn(doc: Any) -> Any:
        node = doc
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        return doc
    return fn


def _without(path: tuple[Any, ...]) -> Callable[[Any], Any]:
    def fn(doc: Any) -> Any:
        node = doc
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
        return doc
    return fn


def _wrong_value(value: Any) -> list[tuple[str, Any]]:
    if isinstance(value, bool):
        return [("text", "yes"), ("number", 2)]
    if isinstance(value, (int, float)):
        return [("text", "abc"), ("null", None), ("list", [value, value]), ("1e308", 1e308),
                ("negative", -abs(value) - 1), ("bool", True)]
    if isinstance(value, str):
        return [("number", 7), ("null", None), ("empty text", ""), ("dict", {"a": 1})]
    if isinstance(value, list):
        more = [("one more item", [*value, value[-1]])] if value else []
        return [("text", "abc"), ("empty list", []), *more]
    return [("text", "abc")]


def json_mutations(p: Path, limit: int = 60) -> dict[str, Mutate]:
    """Unknown and missing keys, a list or null for the document, and leaves of the wrong
    type (up to ``limit`` mutations in all, spread evenly over the document's leaves)."""
    doc = json.loads(p.read_text(encoding="utf-8"))
    out: dict[str, Mutate] = {"a list instead": _json_edit(lambda d: [d]),
                              "null document": _json_edit(lambda d: None)}
    if isinstance(doc, dict):
        out["unknown top-level key"] = _json_edit(lambda d: {**d, "colour": "blue"})
        for k in doc:
            out[f"key {k} missing"] = _json_edit(_without((k,)))
    leaves = [(".".join(map(str, path)), kind, _at(path, bad))
              for path, value in _leaves(doc) if path and not str(path[0]).startswith("_")
              for kind, bad in _wrong_value(value)]
    room = max(0, limit - len(out))
    step = max(1.0, len(leaves) / room) if room else float("inf")
    for k in range(min(room, len(leaves))):
        name, kind, edit = leaves[int(k * step)]
        out[f"{name} {kind}"] = _json_edit(edit)
    return out


# ---- MCAP (the contract's JSON messages)
def _mcap_rewrite(edit_channel: Callable[[str, str, str], tuple[str, str]] | None = None,
                  edit_payload: Callable[[str, dict[str, Any]], Any] | None = None,
                  edit_time: Callable[[int, int], int] | None = None) -> Mutate:
    """Read every message and write a new MCAP (mcap's Writer) with edits: a channel's
    (schema encoding, message encoding), a message's payload, its log time."""
    def apply(p: Path) -> None:
        from mcap.reader import make_reader
        from mcap.writer import Writer

        with open(p, "rb") as fh:
            reader = make_reader(fh)
            msgs = [(s, c, m) for s, c, m in reader.iter_messages(log_time_order=False)]
        buf = io.BytesIO()
        w = Writer(buf)
        w.start()
        ids: dict[int, int] = {}
        for k, (schema, chan, msg) in enumerate(msgs):
            if chan.id not in ids:
                s_enc, m_enc = schema.encoding, chan.message_encoding
                if edit_channel:
                    s_enc, m_enc = edit_channel(chan.topic, s_enc, m_enc)
                sid = w.register_schema(schema.name, s_enc, schema.data)
                ids[chan.id] = w.register_channel(chan.topic, m_enc, sid)
            data = msg.data
            if edit_payload:
                new = edit_payload(chan.topic, json.loads(data))
                data = new if isinstance(new, bytes) else json.dumps(new).encode()
            t = edit_time(k, msg.log_time) if edit_time else msg.log_time
            w.add_message(ids[chan.id], log_time=t, data=data, publish_time=t,
                          sequence=msg.sequence)
        w.finish()
        p.write_bytes(buf.getvalue())
    return apply


PED = "/pedestrian/state"


def _ped_field(field_name: str, value: Any, every: bool = False) -> Mutate:
    count = [0]

    def fn(topic: str, obj: dict[str, Any]) -> Any:
        if topic == PED:
            count[0] += 1
            if every or count[0] == 50:
                if isinstance(value, bytes):  # the whole payload
                    return value
                if value is _DELETE:
                    obj.pop(field_name, None)
                else:
                    obj[field_name] = value
        return obj
    return _mcap_rewrite(edit_payload=fn)


_DELETE = object()


def _replace_once(old: bytes, new: bytes, count: int = -1) -> Mutate:
    return _rewrite(lambda b: b.replace(old, new, count))


def mcap_mutations(p: Path) -> dict[str, Mutate]:
    """MCAP-level mutations of a contract log (JSON messages, zstd chunks)."""
    first = json.loads(_first_message(p, PED))
    out: dict[str, Mutate] = {
        "pedestrian schema encoding protobuf": _mcap_rewrite(
            edit_channel=lambda t, s, m: ("protobuf", m) if t == PED else (s, m)),
        "pedestrian message encoding cdr": _mcap_rewrite(
            edit_channel=lambda t, s, m: ("ros2msg", "cdr") if t == PED else (s, m)),
        "every message encoding unknown": _mcap_rewrite(
            edit_channel=lambda t, s, m: (s, "x-unknown")),
        "scene schema encoding empty": _mcap_rewrite(
            edit_channel=lambda t, s, m: ("", m) if t == "/scene" else (s, m)),
        "unknown chunk compression": _replace_once(b"zstd", b"zzzz"),
        "chunk compression lz4 named but zstd data": _replace_once(b"zstd", b"lz4\x00"),
        "pedestrian message not JSON": _ped_field("", b"{not json"),
        "pedestrian message a JSON list": _mcap_rewrite(
            edit_payload=lambda t, o: [o] if t == PED else o),
        "log times reversed": _mcap_rewrite(edit_time=lambda k, t: 2_000_000_000_000_000_000
                                            - t),
        "every log time the same": _mcap_rewrite(edit_time=lambda k, t: 1_700_000_000 * 10**9),
        "log time 0 (1970)": _mcap_rewrite(edit_time=lambda k, t: 0 if k == 5 else t),
        "scene message not an object": _mcap_rewrite(
            edit_payload=lambda t, o: "scene" if t == "/scene" else o),
        "scene message without crosswalk": _mcap_rewrite(
            edit_payload=lambda t, o: {k: v for k, v in o.items() if k != "crosswalk"}
            if t == "/scene" else o),
    }
    for name, value in first.items():
        out[f"pedestrian field {name} missing in one message"] = _ped_field(name, _DELETE)
        out[f"pedestrian field {name} missing in every message"] = _ped_field(
            name, _DELETE, every=True)
        for kind, bad in (("text", "abc"), ("null", None), ("list", [1.0, 2.0]),
                          ("object", {"a": 1}), ("bool", True), ("10**400", 10**400),
                          ("NaN", math.nan)):
            if isinstance(value, str) and kind == "text":
                continue
            out[f"pedestrian field {name} {kind}"] = _ped_field(name, bad)
    out["pedestrian extra field"] = _ped_field("colour", "blue", every=True)
    return out


def _first_message(p: Path, topic: str) -> bytes:
    from mcap.reader import make_reader

    with open(p, "rb") as fh:
        for _, _chan, msg in make_reader(fh).iter_messages(topics=[topic]):
            return bytes(msg.data)
    raise LookupError(topic)


# ---- ROS 2 bag and its topic map
def ros2_map_mutations() -> dict[str, Mutate]:
    """Topic maps pointing at fields of the wrong type or at nothing."""
    sub = _sub
    return {
        "x from a text field": sub("x: pose.position.x", "x: header.frame_id"),
        "x from a message": sub("x: pose.position.x", "x: pose.position"),
        "x from a missing field": sub("x: pose.position.x", "x: pose.position.q"),
        "x from a list item past its end": sub("x: pose.pose.position.x",
                                               "x: pose.covariance[99]"),
        "speed from an array": sub("speed_mps: {norm: [twist.twist.linear.x, "
                                   "twist.twist.linear.y]}", "speed_mps: pose.covariance"),
        "time from a text field": sub("time: header.stamp", "time: header.frame_id"),
        "time from a number in an unknown unit": sub(
            "time: header.stamp", "time: {field: pose.position.x, unit: fortnight}"),
        "id from a message": sub("vehicle_id: child_frame_id", "vehicle_id: pose"),
        "unknown stream": sub("  vehicles:", "  bicycles:"),
        "unknown topic": sub("topic: /ped/pose", "topic: /nowhere"),
        "scene side file escaping": sub('file: "{stem}.scene.json"',
                                        'file: "../../../../etc/passwd"'),
        "map a list": _text(lambda t: "- " + t.replace("\n", "\n  ")),
    }


def ros2_bag_mutations() -> dict[str, Mutate]:
    """The bag's CDR payloads and schema text damaged."""
    return {
        "schema text damaged": _replace_once(b"float64 x", b"flaot64 x", 1),
        "payloads cut short": _mcap_raw_payloads(lambda d: d[:max(4, len(d) // 3)]),
        "payloads flipped": _mcap_raw_payloads(lambda d: d[:4] + bytes(c ^ 0x5A
                                                                      for c in d[4:])),
        "unknown chunk compression": _replace_once(b"zstd", b"zzzz"),
    }


def _mcap_raw_payloads(fn: Callable[[bytes], bytes]) -> Mutate:
    def apply(p: Path) -> None:
        mcap_copy(p, payload=fn)
    return apply


# ---- pipelines
def pipeline_mutations() -> dict[str, Mutate]:
    sub = _sub
    return {
        "cycle": sub('deps: ["${logs}"]', 'deps: ["${work}/features"]'),
        "unknown stage key": sub("    out: ${work}/tracks\n",
                                 "    out: ${work}/tracks\n    colour: blue\n"),
        "unknown top-level key": _text(lambda t: t + "colour: blue\n"),
        "out escaping work": sub("out: ${work}/tracks", "out: ${work}/../../tracks"),
        "out absolute elsewhere": sub("out: ${work}/tracks", "out: /tmp/pedcli-escaped"),
        "command --out elsewhere": sub("--out ${out}", "--out ${work}/../x"),
        "undefined variable": sub("${logs}", "${nowhere}"),
        "variable referring to itself": sub("logs: ", "logs: ${logs}/"),
        "stages a list": sub("stages:\n", "stages:\n  - x\nignored:\n"),
        "command a number": sub("command: ingest ${logs} --out ${out}", "command: 7"),
        "unknown command": sub("command: ingest", "command: frobnicate"),
        "stage name twice (YAML)": _text(lambda t: t + "  ingest:\n    command: features x "
                                         "--out ${out}\n    out: ${work}/o\n"),
        "deps not a list": sub('deps: ["${logs}"]', "deps: 5"),
        "dep missing": sub('deps: ["${logs}"]', 'deps: ["${logs}/nowhere.csv"]'),
        "YAML alias bomb": _text(lambda t: "a: &a [x, x, x, x, x, x, x, x, x]\n"
                                 + "".join(f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n"
                                           for p, c in zip("abcdefgh", "bcdefghi",
                                                           strict=True)) + t),
        "tab indentation": _text(lambda t: t.replace("    ", "\t")),
        "python object tag": _text(lambda t: t + "x: !!python/object/apply:os.system "
                                   "['true']\n"),
    }


# ---- DUT clips
def ratio_mutations() -> dict[str, Mutate]:
    return {f"ratio {k}": _text(lambda t, v=v: v) for k, v in {
        "zero": "0\n", "negative": "-28.1\n", "NaN": "nan\n", "inf": "inf\n",
        "1e308": "1e308\n", "text": "pixels\n", "two numbers": "28.1 28.2\n",
        "two lines": "28.1\n28.2\n", "comma decimal": "28,18\n", "tiny": "1e-300\n"}.items()}


def png_mutations() -> dict[str, Mutate]:
    def tiny(p: Path) -> None:
        from PIL import Image
        Image.new("RGB", (3, 3)).save(p)

    def huge_header(p: Path) -> None:
        b = bytearray(p.read_bytes())
        b[16:24] = struct.pack(">II", 2**30, 2**30)  # IHDR width, height
        p.write_bytes(bytes(b))
    return {"image 3x3 pixels": tiny, "image header claiming 2^30 x 2^30": huge_header}


# ---------------------------------------------------------------- round 6
# Damage a real user's files have (docs/reliability.md round 6): other CSV dialects and
# exports, units in headers, footers pyarrow cannot survive, MCAP files with other layouts,
# duplicated or reordered messages, mixed schemas, empty sessions, one-class gaps tables,
# DUT-style tracks in other units, symlinks.
def _lines(fn: Callable[[list[str]], list[str]]) -> Mutate:
    def apply(p: Path) -> None:
        text = p.read_text(encoding="utf-8")
        end = "\n" if text.endswith("\n") else ""
        p.write_text("\n".join(fn(text.rstrip("\n").split("\n"))) + end, encoding="utf-8")
    return apply


def _rows_csv(fn: Callable[[list[str], list[list[str]]], str]) -> Mutate:
    def apply(p: Path) -> None:
        rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
        p.write_text(fn(rows[0], rows[1:]), encoding="utf-8")
    return apply


def _dialect(sep: str, decimal: str = ".") -> Mutate:
    def fn(h: list[str], b: list[list[str]]) -> str:
        return "".join(sep.join(c.replace(".", decimal) if decimal != "." and _numeric([c])
                                else c for c in r) + "\n" for r in [h, *b])
    return _rows_csv(fn)


def _quoted(h: list[str], b: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n", quoting=csv.QUOTE_ALL).writerows([h, *b])
    return buf.getvalue()


def _numeric_columns(p: Path) -> list[int]:
    rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    return [i for i in range(len(rows[0])) if _numeric([r[i] for r in rows[1:] if i < len(r)])]


def _cell_edit(col: int, fn: Callable[[str], str]) -> Mutate:
    def edit(h: list[str], b: list[list[str]]) -> tuple[list[str], list[list[str]]]:
        k = len(b) // 2
        b[k][col] = fn(b[k][col])
        return h, b
    return _csv_edit(edit)


def csv_dialects() -> dict[str, Mutate]:
    """Whole-file dialects other tools write: read as they are or refused, never read as
    other numbers (family "text")."""
    return {
        "tab separated": _dialect("\t"),
        "pipe separated": _dialect("|"),
        "semicolons and decimal commas (European Excel)": _dialect(";", ","),
        "spaces after separators": _text(lambda t: t.replace(",", ", ")),
        "blank line in the middle": _lines(lambda ls: [*ls[:len(ls) // 2], "",
                                                        *ls[len(ls) // 2:]]),
        "trailing separator on every line": _lines(lambda ls: [ln + "," for ln in ls]),
        "header in upper case": _lines(lambda ls: [ls[0].upper(), *ls[1:]]),
        "units in the header": _lines(lambda ls: [",".join(
            f"{c} [m]" if c.startswith(("x", "y")) or c.endswith("_m") else c
            for c in ls[0].split(",")), *ls[1:]]),
        "Excel sep= line first": _lines(lambda ls: ["sep=,", *ls]),
        "comment line first": _lines(lambda ls: ["# exported by tracker 2.1", *ls]),
        "header repeated in the middle (two files joined)": _lines(
            lambda ls: [*ls[:len(ls) // 2], ls[0], *ls[len(ls) // 2:]]),
    }


def csv_same_round6() -> dict[str, Mutate]:
    """Layouts a CSV reader must read as the valid file."""
    return {"every cell quoted": _rows_csv(_quoted)}


def csv_cells_round6(p: Path) -> dict[str, Mutate]:
    """One cell of a numeric column written as other tools write numbers (family "table"),
    and two rows swapped (a time stamp out of order)."""
    rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    out: dict[str, Mutate] = {}
    for i in _numeric_columns(p)[:6]:
        name = rows[0][i]
        out[f"decimal comma in column {name}"] = _cell_edit(i, lambda c: c.replace(".", ",")
                                                            if "." in c else c + ",5")
        out[f"unit after the number in column {name}"] = _cell_edit(i, lambda c: c + " m")
        out[f"thousands separator in column {name}"] = _cell_edit(
            i, lambda c: "1,000" + (c[c.index("."):] if "." in c else ""))
        out[f"1e400 in column {name}"] = _cell(i, "1e400")
    out["two rows swapped"] = _csv_edit(lambda h, b: (h, [*b[:3], b[4], b[3], *b[5:]]))
    return out


def gaps_one_class() -> dict[str, Mutate]:
    """A gaps table of one class, labels spelled otherwise."""
    def label(fn: Callable[[int, str], str]) -> Mutate:
        def edit(h: list[str], b: list[list[str]]) -> tuple[list[str], list[list[str]]]:
            i = h.index("accepted")
            for k, r in enumerate(b):
                r[i] = fn(k, r[i])
            return h, b
        return _csv_edit(edit)
    return {"every gap accepted": label(lambda k, v: "True"),
            "every gap rejected": label(lambda k, v: "False"),
            "labels yes/no": label(lambda k, v: {"True": "yes", "False": "no", "1": "yes",
                                                 "0": "no"}.get(v, v))}


def gaps_one_class_parquet() -> dict[str, Mutate]:
    def fn(value: bool) -> Callable[[pa.Table], pa.Table]:
        return lambda t: _set(t, "accepted", pa.array([value] * t.num_rows, pa.bool_()))
    return {"every gap accepted": _pq_edit(fn(True)), "every gap rejected": _pq_edit(fn(False))}


def _footer_at(p: Path) -> tuple[int, int]:
    raw = p.read_bytes()
    (n,) = struct.unpack("<I", raw[-8:-4])
    return len(raw) - 8 - n, n


def _footer_set(frac: float, value: int) -> Mutate:
    def fn(b: bytes) -> bytes:
        (n,) = struct.unpack("<I", b[-8:-4])
        i = len(b) - 8 - n + min(n - 1, int(n * frac))
        return b[:i] + bytes([value]) + b[i + 1:]
    return _rewrite(fn)


def _chunk_type(value: int) -> Mutate:
    """The first column chunk's physical type set to ``value`` (BOOLEAN 0 hung pyarrow's
    filtered read, 127 aborted its statistics)."""
    def apply(p: Path) -> None:
        from pedcli.io.parquet_footer import FooterError, _Reader

        raw = bytearray(p.read_bytes())
        start, n = _footer_at(p)
        want = _Reader(bytes(raw[start:start + n])).struct()
        for off in range(n):
            b = bytearray(raw[start:start + n])
            b[off] = value
            try:
                got = _Reader(bytes(b)).struct()
                meta = got[4][0][1][0][3]
            except (FooterError, LookupError, TypeError):
                continue
            if meta.get(1) not in (None, want[4][0][1][0][3][1]):
                raw[start + off] = value
                p.write_bytes(bytes(raw))
                return
        raise LookupError(f"no type byte in {p}")
    return apply


def parquet_footer_mutations() -> dict[str, Mutate]:
    """Footers pyarrow cannot survive, and framing damage (family "bytes": refused, never
    a hang, an abort or other rows)."""
    def length(fn: Callable[[int, int], int]) -> Mutate:
        return _rewrite(lambda b: b[:-8] + struct.pack("<I", fn(len(b), struct.unpack(
            "<I", b[-8:-4])[0]) % 2**32) + b[-4:])
    return {
        "footer: first chunk's type BOOLEAN": _chunk_type(0),
        "footer: first chunk's type 127": _chunk_type(127),
        "footer length beyond the file": length(lambda size, n: size + 100),
        "footer length 0": length(lambda size, n: 0),
        "footer length one byte short": length(lambda size, n: n - 1),
        "encrypted-footer magic PARE": _rewrite(lambda b: b[:-4] + b"PARE"),
        "leading magic missing": _rewrite(lambda b: b"XXXX" + b[4:]),
        **{f"footer byte at {f:.0%} set to {v}": _footer_set(f, v)
           for f in (0.1, 0.3, 0.5, 0.7, 0.9) for v in (0, 127)},
    }


def parquet_same_round6(p: Path) -> dict[str, Mutate]:
    """Types other writers use for the same values: id columns dictionary-encoded or as
    large strings, integers narrower (family "same")."""
    table = pq.read_table(p)

    def recast(kind: str) -> Callable[[pa.Table], pa.Table]:
        def fn(t: pa.Table) -> pa.Table:
            for name in t.column_names:
                typ = t.schema.field(name).type
                if kind == "dict" and pa.types.is_string(typ):
                    t = _set(t, name, pc_dict(t.column(name)))
                elif kind == "large" and pa.types.is_string(typ):
                    t = _set(t, name, t.column(name).combine_chunks().cast(pa.large_string()))
            return t
        return fn
    out: dict[str, Mutate] = {}
    if any(pa.types.is_string(f.type) for f in table.schema):
        out["text columns dictionary-encoded"] = _pq_edit(recast("dict"))
        out["text columns as large strings"] = _pq_edit(recast("large"))
    return out


def pc_dict(col: pa.ChunkedArray) -> pa.Array:
    return col.combine_chunks().dictionary_encode()


def parquet_rows_round6(p: Path) -> dict[str, Mutate]:
    """Rows out of order, one session's rows gone (an empty session), positions in float32."""
    table = pq.read_table(p)
    out: dict[str, Mutate] = {}
    if table.num_rows > 5:
        out["two rows swapped"] = _pq_edit(lambda t: t.take(
            [0, 1, 2, 4, 3, *range(5, t.num_rows)]))
    if "session_id" in table.column_names and table.num_rows:
        first = table.column("session_id")[0].as_py()
        out["one session's rows removed (an empty session)"] = _pq_edit(
            lambda t: t.filter(pc.not_equal(t.column("session_id"), first)))
    floats = [f.name for f in table.schema if pa.types.is_float64(f.type)]
    if floats:
        out["float columns as float32"] = _pq_edit(lambda t: pa.table(
            {n: t.column(n).cast(pa.float32()) if n in floats else t.column(n)
             for n in t.column_names}))
    return out


def json_round6(p: Path) -> dict[str, Mutate]:
    """JSON other tools write: NaN / Infinity tokens, a key twice, a number beyond float."""
    doc = json.loads(p.read_text(encoding="utf-8"))
    numbers = [path for path, v in _leaves(doc) if path and isinstance(v, (int, float))
               and not isinstance(v, bool) and not str(path[0]).startswith("_")]
    out: dict[str, Mutate] = {}
    if numbers:
        path = numbers[len(numbers) // 2]
        name = ".".join(map(str, path))
        marker = "__pedcli_hostile__"
        for kind, token in (("NaN token", "NaN"), ("Infinity token", "Infinity"),
                            ("-Infinity token", "-Infinity"), ("1e400", "1e400")):
            def apply(q: Path, path: tuple[Any, ...] = path, token: str = token) -> None:
                d = json.loads(q.read_text(encoding="utf-8"))
                _at(path, marker)(d)
                q.write_text(json.dumps(d).replace(f'"{marker}"', token))
            out[f"{name} {kind}"] = apply
    if isinstance(doc, dict) and doc:
        key = next(iter(doc))

        def twice(q: Path, key: str = key) -> None:
            text = q.read_text(encoding="utf-8").rstrip()
            q.write_text(text[:-1].rstrip() + f', "{key}": {json.dumps("other")}' + "}")
        out[f"key {key} twice (the second another value)"] = twice
    return out


def mcap_copy(q: Path, edit: Callable[[Any, list[Any]], None] | None = None,
              payload: Callable[[bytes], bytes] | None = None, **writer: Any) -> None:
    """Rewrite the MCAP file ``q`` message by message with a Writer of ``writer`` options;
    ``payload(data)`` replaces each message's data; ``edit(writer, messages)`` may add to it
    before it is finished."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(q, "rb") as fh:
        msgs = list(make_reader(fh).iter_messages(log_time_order=False))
    buf = io.BytesIO()
    w = Writer(buf, **writer)
    w.start()
    ids: dict[int, int] = {}
    for schema, chan, msg in msgs:
        if chan.id not in ids:
            sid = w.register_schema(schema.name, schema.encoding, schema.data)
            ids[chan.id] = w.register_channel(chan.topic, chan.message_encoding, sid)
        data = payload(msg.data) if payload is not None else msg.data
        w.add_message(ids[chan.id], log_time=msg.log_time, data=data,
                      publish_time=msg.publish_time, sequence=msg.sequence)
    if edit is not None:
        edit(w, msgs)
    w.finish()
    q.write_bytes(buf.getvalue())


def mcap_round6(p: Path) -> dict[str, Mutate]:
    """MCAP files as other writers lay them out (family "same"), and messages duplicated,
    reordered, on mixed schemas, or none (family "mcap")."""
    from mcap.writer import CompressionType, IndexType

    def layout(**opts: Any) -> Mutate:
        def apply(q: Path) -> None:
            mcap_copy(q, None, **opts)
        return apply

    def messages(fn: Callable[[list[Any]], list[Any]], split_schema: bool = False,
                 extra_topic: bool = False) -> Mutate:
        def apply(q: Path) -> None:
            from mcap.reader import make_reader
            from mcap.writer import Writer

            with open(q, "rb") as fh:
                msgs = fn(list(make_reader(fh).iter_messages(log_time_order=False)))
            buf = io.BytesIO()
            w = Writer(buf)
            w.start()
            ids: dict[Any, int] = {}
            for k, (schema, chan, msg) in enumerate(msgs):
                alt = split_schema and chan.topic == PED and k % 2 == 1
                key = (chan.id, alt)
                if key not in ids:
                    data = schema.data if not alt else b'{"type": "object"}'
                    sid = w.register_schema(schema.name + ("_v2" if alt else ""),
                                            schema.encoding, data)
                    ids[key] = w.register_channel(chan.topic, chan.message_encoding, sid)
                w.add_message(ids[key], log_time=msg.log_time, data=msg.data,
                              publish_time=msg.publish_time, sequence=msg.sequence)
            if extra_topic:
                sid = w.register_schema("Weather", "jsonschema", b'{"type": "object"}')
                cid = w.register_channel("/weather", "json", sid)
                t0 = msgs[0][2].log_time
                for k in range(5):
                    w.add_message(cid, log_time=t0 + k * 10**8, data=b'{"rain": 0}',
                                  publish_time=t0 + k * 10**8)
            w.finish()
            q.write_bytes(buf.getvalue())
        return apply

    def swap(ms: list[Any]) -> list[Any]:
        peds = [k for k, (_, c, _m) in enumerate(ms) if c.topic == PED]
        a, b = peds[len(peds) // 2], peds[len(peds) // 2 + 1]
        ms = list(ms)
        (sa, ca, ma), (sb, cb, mb) = ms[a], ms[b]
        ms[a] = (sa, ca, _with_time(ma, mb.log_time))
        ms[b] = (sb, cb, _with_time(mb, ma.log_time))
        return ms

    return {
        "mcap: unchunked, no index (same)": layout(use_chunking=False,
                                                   index_types=IndexType.NONE,
                                                   use_summary_offsets=False,
                                                   repeat_channels=False, repeat_schemas=False,
                                                   use_statistics=False),
        "mcap: lz4 chunks (same)": layout(compression=CompressionType.LZ4),
        "mcap: uncompressed small chunks (same)": layout(compression=CompressionType.NONE,
                                                          chunk_size=512),
        "every pedestrian message twice": messages(
            lambda ms: [m for m in ms for _ in range(2 if m[1].topic == PED else 1)]),
        "two pedestrian messages' log times swapped": messages(swap),
        "pedestrian messages on two schemas": messages(lambda ms: ms, split_schema=True),
        "an unknown topic added": messages(lambda ms: ms, extra_topic=True),
        "no pedestrian messages (an empty session)": messages(
            lambda ms: [m for m in ms if m[1].topic != PED]),
        "wrong leading magic": _rewrite(lambda b: b"\x89MCAQ0\r\n" + b[8:]),
        "wrong trailing magic": _rewrite(lambda b: b[:-8] + b"\x89MCAQ0\r\n"),
        **{f"pedestrian field {n} {kind}": _ped_field(n, v)
           for n in ("x", "y") for kind, v in (("inf", math.inf), ("1e308", 1e308),
                                               ("-1e308", -1e308))},
    }


def _with_time(msg: Any, t: int) -> Any:
    import dataclasses
    return dataclasses.replace(msg, log_time=t, publish_time=t)


def dut_round6(p: Path) -> dict[str, Mutate]:
    """DUT-style track files as other trackers write them (family "dut")."""
    rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    header = rows[0]
    pos = [i for i, n in enumerate(header) if n in ("x_est", "y_est", "x", "y")]

    def scale(f: float) -> Mutate:
        def edit(h: list[str], b: list[list[str]]) -> tuple[list[str], list[list[str]]]:
            for r in b:
                for i in pos:
                    if r[i]:
                        r[i] = repr(float(r[i]) * f)
            return h, b
        return _csv_edit(edit)
    out: dict[str, Mutate] = {
        "positions in centimetres": scale(100.0),
        "positions in millimetres": scale(1000.0),
        "an index column first (pandas' default)": _csv_edit(
            lambda h, b: (["", *h], [[str(k), *r] for k, r in enumerate(b)])),
    }
    if "frame" in header:
        i = header.index("frame")
        out["frames as decimals (12.0)"] = _csv_edit(
            lambda h, b: (h, [[*r[:i], f"{float(r[i]):.1f}", *r[i + 1:]] for r in b]))
        out["time in seconds instead of frames"] = _csv_edit(
            lambda h, b: ([*h[:i], "t_s", *h[i + 1:]],
                          [[*r[:i], f"{int(r[i]) / 23.98:.4f}", *r[i + 1:]] for r in b]))
    if "id" in header:
        i = header.index("id")
        out["ids as text (ped_12)"] = _csv_edit(
            lambda h, b: (h, [[*r[:i], f"ped_{r[i]}", *r[i + 1:]] for r in b]))
    return out


def link_mutations() -> tuple[dict[str, Mutate], dict[str, Mutate]]:
    """The file as a symlink: (to itself (a loop), to a folder, dangling: refused) and (to
    the file moved elsewhere: the same outputs)."""
    def to_copy(p: Path) -> None:
        hidden = p.parent.parent / f".{p.parent.name}-{p.name}.real"
        shutil.move(str(p), hidden)
        p.symlink_to(hidden)

    def loop(p: Path) -> None:
        p.unlink()
        p.symlink_to(p.name)

    def dangling(p: Path) -> None:
        p.unlink()
        p.symlink_to(p.parent / "nowhere" / p.name)

    def to_folder(p: Path) -> None:
        p.unlink()
        p.symlink_to(p.parent)
    return {"symlink loop": loop, "dangling symlink": dangling, "symlink to its folder":
            to_folder}, {"symlink to the file elsewhere": to_copy}


# ---------------------------------------------------------------- cases
@dataclass(frozen=True)
class Case:
    """One hostile input: ``command`` (a key of COMMANDS), the damaged ``target`` (path
    relative to the inputs), the ``mutation`` name and what it may lead to (EXPECT)."""

    command: str
    target: str
    mutation: str
    family: str  # bytes, text, same, table, json, mcap, ros2, pipeline, dut

    @property
    def id(self) -> str:
        return f"{self.command}:{self.target}:{self.mutation}"


# family -> outcomes allowed ("same" always is: the damage did not change what was read)
EXPECT: dict[str, set[str]] = {
    "bytes": {"refused", "warned", "same"},  # damage: refused or recovered with a warning
    "text": {"refused", "warned", "same"},   # other encodings: refused or read as they are
    "same": {"same"},                        # layout a reader must not see
    "table": {"refused", "warned", "ok", "same"},  # a value's meaning: refused, repaired
    "json": {"refused", "warned", "ok", "same"},   # or valid (an unused column, a new value)
    "mcap": {"refused", "warned", "ok", "same"},
    "ros2": {"refused", "warned", "same"},
    "pipeline": {"refused"},
    "dut": {"refused", "warned", "ok", "same"},
    "oneclass": {"refused"},  # a gaps table of one class: no classifier to train
    # round 7 (hostile7.py)
    "out": {"refused"},  # --out where nothing can be written: refused before any work
    "units": {"refused", "warned"},  # positions / times in other units: told by physics
    # round 8 (hostile8.py)
    "outside": {"refused", "warned", "ok", "same"},  # judged by what changed outside --out
    "rerun": {"same"},  # a pipeline rerun after its outputs were edited: a fresh run's
    # round 9 (hostile9.py)
    "model_refuse": {"refused"},  # a gap model pedcli cannot use as it is
    "model_same": {"same"},  # a difference that does not matter (another pedcli_version)
    "model_tell": {"refused", "warned"},  # another scikit-learn: never read silently
    "model_any": {"refused", "warned", "ok", "same"},  # another valid classifier
    "replaced": {"refused", "warned", "same"},  # judged by hostile9.judge_replaced
    "args": {"refused"},  # an argument given twice or empty
    "names": {"same"},  # a path's name does not change what is read
    "perm": {"refused"},  # cannot read an input or write --out
    "stale": {"refused", "warned", "same", "ok"},  # judged by what it leaves
    "ok": {"ok", "same"},  # a valid override
}


def _files(root: Path, command: str) -> dict[str, str]:
    """The files a command's cases damage: relative path -> format."""
    c = {
        "ingest-csv": {f"logs/session/{n}": "csv" for n in
                       ("pedestrian.csv", "vehicles.csv", "gaze.csv")}
        | {"logs/session/scene.json": "json"},
        "ingest-mcap": {"logs/run.mcap": "mcap"},
        "ingest-ros2": {"logs/ros2/bag.mcap": "ros2", "logs/ros2/topics.yaml": "ros2map"},
        "features": {f"tracks/{n}": "parquet" for n in
                     ("pedestrians.parquet", "vehicles.parquet", "gaze.parquet",
                      "sessions.parquet")},
        "train-csv": {"gaps/gaps.csv": "csv"},
        "train-parquet": {"gaps/gaps.parquet": "parquet"},
        "predict": {"tracks/pedestrians.parquet": "parquet",
                    "tracks/vehicles.parquet": "parquet",
                    "model/gap_model.skops": "binary"},
        "evaluate": {"predictions/predictions.parquet": "parquet",
                     "predictions/params.json": "json"},
        "compare": {"features/crossings.parquet": "parquet",
                    "features/gaps.parquet": "parquet"},
        "compare-reference": {"reference/ref.yaml": "yaml"},
        "report": {"results/evaluation/trajectory_metrics.json": "json",
                   "results/comparison/comparison.json": "json"},
        "convert-dut": {f"dut/intersection_{DUT_NN}_traj_ped_filtered.csv": "csv",
                        f"dut/intersection_{DUT_NN}_traj_veh_filtered.csv": "csv",
                        f"dut/intersection_{DUT_NN}_ratio_pixel2meter.txt": "ratio",
                        f"dut/intersection_{DUT_NN}_background_GSOC.png": "png"},
        "convert-tracks": {"tracks-src/ped.csv": "csv", "tracks-src/veh.csv": "csv",
                           "tracks-src/spec.yaml": "yaml"},
        "run": {"pipeline/pipe.yaml": "pipeline"},
        "simulate": {"params/params.json": "json"},
    }[command]
    from tests.reliability import hostile8, hostile9
    c |= hostile8.EXTRA_FILES.get(command, {})  # round 8: files no earlier round damaged
    c |= hostile9.EXTRA_FILES.get(command, {})  # round 9: the same, found again
    return {k: v for k, v in c.items() if (root / k).exists()}


def mutations_of(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) for a file of format ``fmt``."""
    from tests.reliability import hostile8, hostile9
    if fmt.endswith("8"):  # a file no earlier round damaged: round 8's cases only
        return hostile8.round8_mutations(path, fmt)
    if fmt.endswith("9"):  # the same in round 9
        return hostile9.round9_mutations(path, fmt)
    m: list[tuple[str, str, Mutate]] = [("bytes", n, f) for n, f in BYTES.items()]
    text = fmt in {"csv", "json", "yaml", "pipeline", "ros2map", "ratio"}
    if text:
        m += [("text", n, f) for n, f in TEXT.items()]
        m += [("same", n, f) for n, f in TEXT_SAME.items()]
    family = "dut" if "intersection_" in path.name else "table"
    if fmt == "csv":
        m += [(family, n, f) for n, f in csv_mutations(path).items()]
        m += [("same", n, f) for n, f in csv_same(path).items() if n not in TEXT_SAME]
    elif fmt == "parquet":
        m += [("table", n, f) for n, f in parquet_mutations(path).items()]
        m += [("same", n, f) for n, f in parquet_same(path).items()]
    elif fmt == "json":
        m += [("json", n, f) for n, f in json_mutations(path).items()]
    elif fmt == "mcap":
        m += [("mcap", n, f) for n, f in mcap_mutations(path).items()]
    elif fmt == "ros2":
        m += [("ros2", n, f) for n, f in ros2_bag_mutations().items()]
    elif fmt == "ros2map":
        m += [("ros2", n, f) for n, f in ros2_map_mutations().items()]
    elif fmt == "pipeline":
        m += [("pipeline", n, f) for n, f in pipeline_mutations().items()]
    elif fmt == "ratio":
        m += [("dut", n, f) for n, f in ratio_mutations().items()]
    elif fmt == "png":
        m += [("dut", n, f) for n, f in png_mutations().items()]
    m += round6_mutations(path, fmt, family)
    from tests.reliability import hostile7
    m += hostile7.round7_mutations(path, fmt)
    m += hostile8.round8_mutations(path, fmt)
    m += hostile9.round9_mutations(path, fmt)
    return m


def round6_mutations(path: Path, fmt: str, family: str) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) of round 6 for a file of format ``fmt``."""
    m: list[tuple[str, str, Mutate]] = []
    broken, moved = link_mutations()
    m += [("bytes", n, f) for n, f in broken.items()]
    m += [("same", n, f) for n, f in moved.items()]
    if fmt == "csv":
        m += [("text", n, f) for n, f in csv_dialects().items()]
        m += [("same", n, f) for n, f in csv_same_round6().items()]
        m += [(family, n, f) for n, f in csv_cells_round6(path).items()]
        if path.name == "gaps.csv":
            m += [("oneclass" if n.startswith("every") else "table", n, f)
                  for n, f in gaps_one_class().items()]
        if (family == "dut" and "traj_" in path.name) or path.parent.name == "tracks-src":
            m += [("dut", n, f) for n, f in dut_round6(path).items()]
    elif fmt == "parquet":
        m += [("bytes", n, f) for n, f in parquet_footer_mutations().items()]
        m += [("same", n, f) for n, f in parquet_same_round6(path).items()]
        m += [("table", n, f) for n, f in parquet_rows_round6(path).items()]
        if path.name == "gaps.parquet" and path.parent.name == "gaps":
            m += [("oneclass", n, f) for n, f in gaps_one_class_parquet().items()]
    elif fmt == "json":
        m += [("json", n, f) for n, f in json_round6(path).items()]
    elif fmt == "mcap":
        m += [("same" if n.endswith("(same)") else "mcap", n, f)
              for n, f in mcap_round6(path).items()]
    return m


def is_round6(case: Case, root: Path) -> bool:
    """The case is one of round 6's (``convert tracks`` is new in round 6: all of its)."""
    if is_round9(case, root):
        return False
    if case.target == OUT or is_round7(case, root) or is_round8(case, root):
        return False
    if case.command == "convert-tracks":
        return True
    fmt = _files(root, case.command)[case.target]
    return any(n == case.mutation and f == case.family
               for f, n, _ in round6_mutations(root / case.target, fmt,
                                               "dut" if "intersection_" in case.target
                                               else "table"))


def is_round7(case: Case, root: Path) -> bool:
    """The case is one of round 7's (tests/reliability/hostile7.py)."""
    from tests.reliability import hostile7

    if is_round9(case, root) or is_round8(case, root):
        return False
    if case.target == OUT:
        return True
    fmt = _files(root, case.command)[case.target]
    return any(n == case.mutation and f == case.family
               for f, n, _ in hostile7.round7_mutations(root / case.target, fmt))


def is_round8(case: Case, root: Path) -> bool:
    """The case is one of round 8's (tests/reliability/hostile8.py)."""
    from tests.reliability import hostile8

    if is_round9(case, root):
        return False
    if case.target == OUT:
        return case.mutation in hostile8.OUT_PLACES
    fmt = _files(root, case.command)[case.target]
    if fmt.endswith("8"):
        return True
    return any(n == case.mutation and f == case.family
               for f, n, _ in hostile8.round8_mutations(root / case.target, fmt))


def is_round9(case: Case, root: Path) -> bool:
    """The case is one of round 9's (tests/reliability/hostile9.py)."""
    from tests.reliability import hostile9

    if case.target.startswith("@"):
        return True
    if case.target == OUT:
        return False
    fmt = _files(root, case.command)[case.target]
    if fmt.endswith("9"):
        return True
    return any(n == case.mutation and f == case.family
               for f, n, _ in hostile9.round9_mutations(root / case.target, fmt))


def cases(root: Path) -> list[Case]:
    """Every case for the valid inputs under ``root`` (see ``base``); round 7 adds, per
    command, the ``--out`` places that cannot be written (target :data:`OUT`)."""
    from tests.reliability import hostile7, hostile8, hostile9

    out = []
    for command in COMMANDS:
        for target, fmt in _files(root, command).items():
            for family, name, _ in mutations_of(root / target, fmt):
                out.append(Case(command, target, name, family))
        if _files(root, command):
            out += [Case(command, OUT, name, "out") for name in hostile7.OUT_PLACES
                    if command != "run" or name in hostile7.RUN_OUT_PLACES]
            out += [Case(command, OUT, name, hostile8.OUT_FAMILY[name])
                    for name in hostile8.out_places(command, command in SUB_FOLDERS)]
            out += [Case(command, target, name, family)
                    for target, name, family in hostile9.special_cases(command)]
    return out


OUT = "--out"  # the target of round 7's cases that damage where the outputs go
SUB_FOLDERS = {"convert-dut", "convert-tracks", "report"}  # commands writing sub-folders


def mutation(root: Path, case: Case) -> Mutate:
    """The mutate function of ``case`` (looked up again: closures are not stored)."""
    if case.target == OUT or case.target.startswith("@"):
        return lambda p: None  # the place is made by hostile7.out_path (@: by hostile9)
    fmt = _files(root, case.command)[case.target]
    for family, name, fn in mutations_of(root / case.target, fmt):
        if name == case.mutation and family == case.family:
            return fn
    raise LookupError(case.id)


# ---------------------------------------------------------------- running
@dataclass
class Outcome:
    """What one run did."""

    code: int
    err_lines: list[str]
    out_text: str
    out_files: dict[str, bytes] = field(default_factory=dict)
    outside_changed: list[str] = field(default_factory=list)

    @property
    def traceback(self) -> bool:
        return "Traceback" in "\n".join(self.err_lines) + self.out_text

    @property
    def stray(self) -> list[str]:
        """stderr lines that are neither pedcli's error line, a warning nor a progress
        line (``ingest: done 1/1 (100%) in 0.1 s``)."""
        return [ln for ln in self.err_lines
                if not ln.startswith(("pedcli: error: ", "warning: "))
                and not PROGRESS.match(ln)]

    @property
    def warned(self) -> bool:
        return any(ln.startswith("warning: ") for ln in self.err_lines)


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        yield


def _main(main: Callable[[list[str]], Any], argv: list[str]) -> int:
    try:
        main(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return 0


def _tree(root: Path, skip: Path) -> dict[str, bytes]:
    files: dict[str, bytes] = {}
    for p in sorted(root.rglob("*")):
        if p == skip or skip in p.parents:
            continue
        if p.is_symlink() or not p.is_file():
            files[str(p.relative_to(root))] = b"<dir>" if p.is_dir() else b"<link>"
        else:
            files[str(p.relative_to(root))] = p.read_bytes()
    return files


class _Overrun(BaseException):
    """A run that took longer than RUN_SECONDS (a read that blocks) or hit the memory bound
    (a read that never ends): ended by the harness."""


RUN_SECONDS = int(os.environ.get("PEDCLI_HOSTILE_SECONDS", "300"))  # the slowest valid run: ~20 s
MEMORY_BYTES = 3 * 2**30  # address space a run may add (the valid runs add < 1 GB)


@contextlib.contextmanager
def _bounded() -> Iterator[None]:
    """SIGALRM after RUN_SECONDS and an address-space limit (RLIMIT_AS) of the current size
    plus MEMORY_BYTES around one run, so that a case reading a FIFO or /dev/zero fails
    that case instead of hanging the suite or exhausting the machine."""
    import resource
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(_signum: int, _frame: Any) -> None:
        raise _Overrun(f"no answer in {RUN_SECONDS} s")
    old_handler = signal.signal(signal.SIGALRM, alarm)
    old_limit = resource.getrlimit(resource.RLIMIT_AS)
    try:
        with open("/proc/self/statm") as fh:
            size = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        want = size + MEMORY_BYTES
        if old_limit[1] == resource.RLIM_INFINITY or want < old_limit[1]:
            resource.setrlimit(resource.RLIMIT_AS, (want, old_limit[1]))
    except (OSError, ValueError):
        pass
    signal.alarm(RUN_SECONDS)
    try:
        yield
    except MemoryError as exc:
        raise _Overrun("memory bound reached (an endless read?)") from exc
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old_handler)
        resource.setrlimit(resource.RLIMIT_AS, old_limit)


def prepare(base_root: Path, case_root: Path, command: str) -> None:
    """Copy the inputs ``command`` reads from ``base_root`` to ``case_root``."""
    for name in COMMANDS[command][0]:
        shutil.copytree(base_root / name, case_root / name, symlinks=True)
    if command == "run":  # the pipeline names its folders: point them at this copy
        (case_root / "pipeline" / "pipe.yaml").write_text(_pipeline_text(case_root))


def run(case_root: Path, command: str, out: Path) -> Outcome:
    """Run ``command`` on the inputs under ``case_root`` with ``--out out`` (none for
    ``run``); the whole ``case_root`` is compared before and after."""
    from pedcli.cli import main

    before = _tree(case_root, out)
    argv = COMMANDS[command][1](case_root)
    if command != "run":
        argv += ["--out", str(out)]
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(std), contextlib.redirect_stderr(err), _bounded():
        try:
            code = _main(main, argv)
        except _Overrun as exc:  # a hang or an endless read: a failure, not the suite's
            code = 99
            print(f"hostile: {exc}", file=err)
    after = _tree(case_root, out)
    work = case_root / "pipeline" / "work"
    changed = sorted(k for k in set(before) | set(after)
                     if before.get(k) != after.get(k)
                     and not (command == "run" and (case_root / k).is_relative_to(work)))
    outs = _tree(out, out / "__none__") if _exists(out) and not _system(out) else {}
    if command == "run" and work.exists():
        outs = _tree(work, work / "__none__")
    return Outcome(code, [ln for ln in err.getvalue().splitlines() if ln.strip()],
                   std.getvalue(), outs, changed)


def check_case(inputs: Path, root: Path, case: Case, valid: Outcome
               ) -> tuple[str, list[str], Outcome]:
    """Damage a fresh copy of the inputs at ``root`` as ``case`` says, run its command and
    judge the outcome: (category, problems, outcome); a category its family does not allow
    is a problem too."""
    from tests.reliability import hostile7, hostile8, hostile9

    if case.target.startswith("@"):
        return hostile9.check_special(inputs, root, case, valid)
    mutation(inputs, case)(root / case.target)
    out, previous, named = root / "out", None, named_file(case)
    if case.target == OUT:
        make = hostile8.out_path if case.mutation in hostile8.OUT_PLACES else hostile7.out_path
        out, named = make(case, root, valid)
        if _exists(out) and out.is_dir() and not out.is_symlink() and not _system(out):
            previous = _tree(out, out / "__none__")
    try:
        outcome = run(root, case.command, out)
    finally:
        hostile8.release()
        hostile9.disarm()
    if case.family == "replaced":
        category, problems, outcome = hostile9.judge_replaced(inputs, root, case, outcome, valid)
    else:
        category, problems = verdict(case, outcome, valid, named, previous)
    if case.family == "model_tell" and category == "same" and outcome.warned:
        category = "warned"  # told, and the predictions are the same here
    if category not in EXPECT[case.family]:
        problems.append(f"{category}, expected {' or '.join(sorted(EXPECT[case.family]))}")
    return category, problems, outcome


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except OSError:  # a name too long for the file system
        return False


def _system(p: Path) -> bool:
    """``p`` resolves into /proc, /sys or /dev (never listed: endless, and not ours)."""
    return Path(os.path.realpath(p)).parts[1:2] in (("proc",), ("sys",), ("dev",))


def verdict(case: Case, outcome: Outcome, valid: Outcome | None,
            named: tuple[str, ...], previous: dict[str, bytes] | None = None
            ) -> tuple[str, list[str]]:
    """(category, problems): the outcome's category (refused, warned, same, ok) and every
    way it breaks the rules (empty: it keeps them). ``previous``: the ``--out`` folder's
    files before the run (a refusal must leave them as they were; else it leaves none)."""
    problems = []
    if outcome.code not in (0, 2):
        problems.append(f"exit code {outcome.code}")
    if outcome.traceback:
        problems.append("traceback")
    if outcome.stray:
        problems.append(f"stray stderr line {outcome.stray[0][:160]!r}")
    if outcome.outside_changed:
        problems.append(f"changed outside --out: {outcome.outside_changed[:3]}")
    if outcome.code == 2:
        errors = [ln for ln in outcome.err_lines if ln.startswith("pedcli: error: ")]
        if len(outcome.err_lines) != 1 or len(errors) != 1:
            problems.append(f"{len(outcome.err_lines)} stderr lines")
        elif not any(n in errors[0] for n in named):
            problems.append(f"error does not name {named[0]}: {errors[0][:200]!r}")
        if previous is not None:
            if outcome.out_files != previous:
                problems.append("--out changed by a refusal")
        elif outcome.out_files:
            problems.append("output left after a refusal")
        return "refused", problems
    if outcome.code != 0:
        return "failed", problems
    if outcome.out_files and not any(k.endswith(".pedcli-outputs.json")
                                     for k in outcome.out_files):
        problems.append("outputs without a manifest")
    if any(".partial" in k for k in outcome.out_files):
        problems.append("staging folder left")
    if valid is not None and _comparable(outcome.out_files) == _comparable(valid.out_files):
        return "same", problems
    if valid is not None and not outcome.warned and not case.mutation.startswith(FEWER_ROWS):
        problems += [f"silent drop: {k} has {n} row(s), {valid_n} from the valid input"
                     for k, n, valid_n in _fewer_rows(outcome.out_files, valid.out_files)]
    return ("warned" if outcome.warned else "ok"), problems


# mutations that take rows away themselves: fewer output rows are what they ask for
FEWER_ROWS = ("one row", "no rows", "header only", "truncated", "last byte cut", "one byte",
              "empty", "short row", "CSV text instead", "no pedestrian messages")


def _rows(raw: bytes) -> int | None:
    try:
        return int(pq.read_metadata(io.BytesIO(raw)).num_rows)
    except (OSError, pa.ArrowException):
        return None


def _fewer_rows(files: dict[str, bytes], valid: dict[str, bytes]) -> list[tuple[str, int, int]]:
    """Output tables with fewer rows than the valid input gave: something was dropped."""
    out = []
    for k, raw in valid.items():
        if k.endswith(".parquet") and k in files:
            n, valid_n = _rows(files[k]), _rows(raw)
            if n is not None and valid_n is not None and n < valid_n:
                out.append((k, n, valid_n))
    return out


def _comparable(files: dict[str, bytes]) -> dict[str, Any]:
    """The outputs without what names the inputs' bytes or places (checksums, sizes,
    absolute paths: each case has its own folder): a layout change changes those, not what
    was read."""
    return {k: _without_checksums(v) if k.endswith(".json") else
            _without_digest_lines(v) if k.endswith((".md", ".html")) else v
            for k, v in files.items()
            if not k.endswith(("_report.json", "pipeline_run.json", ".pedcli-state.json"))}


def _without_digest_lines(raw: bytes) -> bytes:
    """A report's text without the lines naming an input's SHA-256 (and its size)."""
    return b"\n".join(ln for ln in raw.split(b"\n") if not _DIGEST.search(ln))


_DIGEST = re.compile(rb"\b[0-9a-f]{64}\b")


def _without_checksums(raw: bytes) -> Any:
    def strip(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {k: strip(v) for k, v in obj.items()
                    if "sha256" not in k and k not in ("bytes", "size_bytes", "mtime")
                    and not (isinstance(v, str) and (_DIGEST.fullmatch(v.encode())
                                                     or os.path.isabs(v)))}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj
    try:
        return strip(json.loads(raw))
    except ValueError:
        return raw


def named_file(case: Case) -> tuple[str, ...]:
    """The names one of which the error line must hold: the damaged file's; for the
    sessions table, also what refers to it (a session the other tables name is unknown)."""
    name = Path(case.target).name
    return (name, "sessions table") if name == "sessions.parquet" else (name,)
