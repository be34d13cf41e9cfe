"""Round 8 of the hostile-input generator (docs/reliability.md, round 8).

What rounds 1-7 left out, added to ``hostile.cases``:

- files a command reads that no earlier round damaged (found by recording every file a
  valid run opens: ingest's truth CSVs, a ROS 2 bag's scene side file, features' truth
  tables, compare's actions table and features report, report's figures, CSVs and
  ``params.json``), with a compact set of the earlier rounds' damage (``EXTRA_FILES``, their
  format names end in ``8``: every case on them is round 8's);
- where the outputs go (target ``hostile.OUT``, ``OUT_PLACES``): a symbolic link inside the
  previous ``--out`` (an output file or folder pointing elsewhere), a manifest listing files
  outside it, another run writing the same ``--out`` (its staging folder locked);
- ids that are path pieces (``../x``, ``a/b``, ``.``, empty, a reserved device name) in
  scene files, MCAP scene messages, track tables and a ``convert tracks`` spec;
- pipelines: ``work`` the logs folder, a duplicated top-level key, anchors and aliases; a
  stage's outputs edited, cut or deleted between two runs (family ``rerun``: the second run
  must give a fresh run's outputs);
- ROS 2 bags whose pedestrian channel carries another type than its topic map reads (the
  vehicle's Odometry schema, std_msgs/String messages, the schema renamed, an IDL schema,
  two types on one topic);
- very wide CSVs (10 000 extra columns, a 100 000-column header), every value of a numeric
  column NaN or infinite (every table, every numeric column).

Families (``hostile.EXPECT``) besides the earlier ones: ``outside`` (any outcome, the point
is the check every case has: nothing outside ``--out`` changes), ``rerun`` (same).
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import re
import shutil
import struct
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from tests.reliability.hostile7 import _csv_rows, _csv_write

if TYPE_CHECKING:
    from tests.reliability.hostile import Case, Outcome

Mutate = Callable[[Path], None]

# files each command reads that rounds 1-7 never damaged: relative path -> format + "8"
EXTRA_FILES: dict[str, dict[str, str]] = {
    "ingest-csv": {"logs/session/truth_actions.csv": "csv8",
                   "logs/session/truth_gaps.csv": "csv8"},
    "ingest-ros2": {"logs/ros2/bag.scene.json": "json8"},
    "features": {"tracks/truth_actions.parquet": "parquet8",
                 "tracks/truth_gaps.parquet": "parquet8"},
    "predict": {"tracks/sessions.parquet": "parquet8"},
    "compare": {"features/actions.parquet": "parquet8",
                "features/features_report.json": "json8"},
    "report": {"results/comparison/gap_cdf.png": "png8",
               "results/comparison/walking_speed.csv": "csv8",
               "results/comparison/params.json": "json8",
               "results/evaluation/trajectory_metrics_by_state.json": "json8",
               "results/evaluation/error_vs_horizon.png": "png8"},
}

OUT_PLACES = (
    "--out holding a symlink to a file elsewhere in place of an output file",
    "--out holding a symlink to a folder elsewhere in place of an output folder",
    "--out whose manifest lists ../victim.txt",
    "--out whose manifest lists an absolute path outside it",
    "--out being written by another run (its staging folder locked)",
)
OUT_FAMILY = {OUT_PLACES[0]: "outside", OUT_PLACES[1]: "out", OUT_PLACES[2]: "out",
              OUT_PLACES[3]: "out", OUT_PLACES[4]: "out"}

_held: list[int] = []  # the lock of the "another run" case, released before the next case


def release() -> None:
    while _held:
        with contextlib.suppress(OSError):
            os.close(_held.pop())


def out_places(command: str, valid_dirs: bool) -> list[str]:
    """The round-8 --out places of ``command`` (``valid_dirs``: its outputs hold a folder)."""
    if command == "run":
        return []
    return [p for p in OUT_PLACES if p != OUT_PLACES[1] or valid_dirs]


def out_path(case: Case, root: Path, valid: Outcome) -> tuple[Path, tuple[str, ...]]:
    """Make the place ``case`` names under ``root`` (a previous run's outputs, damaged) and
    return ``--out`` with the names one of which a refusal must hold."""
    release()
    out = root / "out"
    for rel, data in valid.out_files.items():
        if data in (b"<dir>", b"<link>"):
            continue
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_bytes(data)
    files = sorted(k for k, v in valid.out_files.items() if v not in (b"<dir>", b"<link>")
                   and not k.startswith("."))
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    name = case.mutation
    if name == OUT_PLACES[0]:
        first = files[0]
        shutil.move(str(out / first), elsewhere / Path(first).name)
        (out / first).symlink_to(elsewhere / Path(first).name)
    elif name == OUT_PLACES[1]:
        sub = next(k.split("/")[0] for k in files if "/" in k)
        shutil.move(str(out / sub), elsewhere / sub)
        (elsewhere / sub / "the-users-notes.txt").write_text("kept\n")
        (out / sub).symlink_to(elsewhere / sub)
    elif name in (OUT_PLACES[2], OUT_PLACES[3]):
        victim = root / "victim.txt"
        victim.write_text("a file outside --out\n")
        manifest = out / ".pedcli-outputs.json"
        doc = json.loads(manifest.read_text())
        doc["files"].append("../victim.txt" if name == OUT_PLACES[2] else str(victim))
        manifest.write_text(json.dumps(doc))
        return out, (str(out), ".pedcli-outputs.json")
    elif name == OUT_PLACES[4]:
        staging = root / f".out.{os.getpid()}.abcd1234.partial"
        staging.mkdir()
        fd = os.open(staging, os.O_RDONLY)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _held.append(fd)
    return out, (str(out),)


# ---------------------------------------------------------------- compact damage
TEXT8 = ("csv", "json")


def _cut_inside_line(frac: float) -> Mutate:
    def apply(p: Path) -> None:
        b = p.read_bytes()
        k = max(1, min(len(b) - 1, int(len(b) * frac)))
        while k < len(b) - 1 and b[k - 1:k] in (b"\n", b"\r"):
            k += 1
        p.write_bytes(b[:k])
    return apply
def extra_mutations(path: Path, fmt: str) -> list[tuple[str, str, Mutate]]:
    """The earlier rounds' damage, compact, for a file no earlier round damaged."""
    from tests.reliability import hostile, hostile7

    out: list[tuple[str, str, Mutate]] = [
        ("bytes", n, hostile.BYTES[n]) for n in hostile.BYTES
        if n in ("empty", "one byte", "a folder in its place", "random bytes", "a NUL byte",
                 "one byte flipped at 50%")]
    # a text file cut at a line end is a shorter valid file (nothing tells): cut inside one
    out += [("bytes", f"truncated at {pct}%", _cut_inside_line(pct / 100) if fmt in TEXT8
             else hostile.BYTES[f"truncated at {pct}%"]) for pct in (30, 90)]
    special = hostile7.special7()
    out += [(special[n][0], n, special[n][1]) for n in
            ("a named pipe (FIFO) in its place", "a symlink to /dev/zero (endless)")]
    if fmt == "csv":
        bad = hostile.csv_mutations(path)
        keep = [n for n in bad if n.startswith(("column ", "header only", "one row",
                                                "every row twice"))
                or any(n.startswith(f"{v} in ") for v in ("NaN", "inf", "text"))]
        out += [("table", n, bad[n]) for n in keep]
        out += [("text", "UTF-16", hostile.TEXT["UTF-16"])] if "UTF-16" in hostile.TEXT else []
    elif fmt == "parquet":
        bad = hostile.parquet_mutations(path)
        keep = [n for n in bad if n.startswith(("column ", "no rows", "one row",
                                                "every row twice", "NaN", "inf", "-inf"))]
        out += [("table", n, bad[n]) for n in keep]
    elif fmt == "json":
        out += [("json", n, m) for n, m in hostile.json_mutations(path, limit=20).items()]
        dup = hostile.json_round6(path)
        out += [("json", n, dup[n]) for n in dup][:4]
    elif fmt == "png":
        out += [("dut", n, m) for n, m in hostile.png_mutations().items()]
    return out


# ---------------------------------------------------------------- ids as path pieces
PATH_IDS = {"../x": "../escaped", "a/b": "a/b", ".": ".", "empty": "",
            "a device name (NUL)": "NUL", "/absolute": "/tmp/pedcli-hostile-id"}


def _json_key(keys: tuple[str, ...], value: str) -> Mutate:
    def apply(p: Path) -> None:
        doc = json.loads(p.read_text(encoding="utf-8"))
        for k in keys:
            if k in doc:
                doc[k] = value
        p.write_text(json.dumps(doc), encoding="utf-8")
    return apply


def scene_ids() -> dict[str, tuple[str, Mutate]]:
    out = {}
    for kind, value in PATH_IDS.items():
        out[f"session_id {kind}"] = ("outside", _json_key(("session_id",), value))
        out[f"participant_id {kind}"] = ("outside", _json_key(("participant_id",), value))
    return out


def mcap_scene_ids() -> dict[str, tuple[str, Mutate]]:
    from tests.reliability.hostile import _mcap_rewrite

    def edit(value: str) -> Mutate:
        return _mcap_rewrite(edit_payload=lambda topic, o: {**o, "session_id": value}
                             if topic == "/scene" and isinstance(o, dict) else o)
    return {f"scene message session_id {k}": ("outside", edit(v))
            for k, v in PATH_IDS.items() if k != "empty"}


def table_ids() -> dict[str, tuple[str, Mutate]]:
    """Every session id of every track table (the folder's) a path piece."""
    def edit(value: str) -> Mutate:
        def apply(p: Path) -> None:
            for q in sorted(p.parent.glob("*.parquet")):
                t = pq.read_table(q)
                if "session_id" not in t.schema.names:
                    continue
                i = t.schema.get_field_index("session_id")
                ids = [None if v is None else value + v for v in
                       t.column("session_id").to_pylist()]
                pq.write_table(t.set_column(i, pa.field("session_id", pa.string()),
                                            pa.array(ids, pa.string())), q)
        return apply
    return {f"every session id prefixed {k}": ("outside", edit(v))
            for k, v in PATH_IDS.items() if k not in ("empty", ".")}


def spec_ids() -> dict[str, tuple[str, Mutate]]:
    def sub(value: str) -> Mutate:
        return lambda p: p.write_text(p.read_text().replace("  - id: c02",
                                                            f"  - id: {json.dumps(value)}"))
    # the spec's id pattern refuses path pieces; a reserved Windows device name is a name here
    return {f"a session id {k}": ("outside" if k.startswith("a device") else "pipeline", sub(v))
            for k, v in PATH_IDS.items()}


# ---------------------------------------------------------------- pipelines
def pipeline8(root_of: Callable[[Path], Path]) -> dict[str, tuple[str, Mutate]]:
    """Pipelines that must be refused, give the same outputs, or be rebuilt on a rerun."""
    def work_is_logs(p: Path) -> None:
        t = p.read_text()
        p.write_text(re.sub(r"^work: .*$", f"work: {root_of(p) / 'logs' / 'session'}", t,
                            count=1, flags=re.M))

    def anchors(p: Path) -> None:
        t = re.sub(r"^  logs: ", "  logs: &L ", p.read_text(), count=1, flags=re.M)
        p.write_text(t.replace('deps: ["${logs}"]', "deps: [*L]", 1))

    def rerun(edit: Callable[[Path], None]) -> Mutate:
        def apply(p: Path) -> None:
            from pedcli.cli import main
            from tests.reliability.hostile import _main, _silenced

            with _silenced():
                code = _main(main, ["run", str(p), "--quiet"])
            assert code == 0, "the first run of the rerun case failed"
            edit(p.parent / "work")
        return apply

    def half(rel: str) -> Callable[[Path], None]:
        def fn(work: Path) -> None:
            t = pq.read_table(work / rel)
            pq.write_table(t.slice(0, t.num_rows // 2), work / rel)
        return fn

    def cut(rel: str) -> Callable[[Path], None]:
        def fn(work: Path) -> None:
            b = (work / rel).read_bytes()
            (work / rel).write_bytes(b[: len(b) // 2])
        return fn

    def gone(rel: str) -> Callable[[Path], None]:
        return lambda work: (work / rel).unlink()

    def older(rel: str) -> Callable[[Path], None]:
        def fn(work: Path) -> None:
            st = (work / rel).stat()
            half(rel)(work)
            os.utime(work / rel, ns=(st.st_atime_ns, st.st_mtime_ns))
        return fn
    return {
        "work the logs folder (an input)": ("pipeline", work_is_logs),
        "work given twice (a duplicated top-level key)": ("pipeline", lambda p: p.write_text(
            p.read_text() + f"work: {root_of(p) / 'pipeline' / 'other'}\n")),
        "deps through an anchor and alias (same)": ("same", anchors),
        "a 5 MB comment (same)": ("same", lambda p: p.write_text(
            p.read_text() + "# " + "x" * 5_000_000 + "\n")),
        "rerun after tracks/pedestrians.parquet lost half its rows": ("rerun", rerun(
            half("tracks/pedestrians.parquet"))),
        "rerun after features/gaps.parquet lost half its rows": ("rerun", rerun(
            half("features/gaps.parquet"))),
        "rerun after tracks/vehicles.parquet was cut short": ("rerun", rerun(
            cut("tracks/vehicles.parquet"))),
        "rerun after tracks/pedestrians.parquet was deleted": ("rerun", rerun(
            gone("tracks/pedestrians.parquet"))),
        "rerun after tracks/pedestrians.parquet was edited, its time stamp kept": (
            "rerun", rerun(older("tracks/pedestrians.parquet"))),
    }


# ---------------------------------------------------------------- ROS 2 types
def _cdr_string(text: str) -> bytes:
    raw = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(raw)) + raw


def ros2_types() -> dict[str, tuple[str, Mutate]]:
    """The pedestrian topic (/ped/pose, geometry_msgs/PoseStamped) carrying other types."""
    def rewrite(edit: Callable[[Any, Any, Any, dict[str, Any]], list[tuple[Any, ...]]]) -> Mutate:
        def apply(p: Path) -> None:
            from mcap.reader import make_reader
            from mcap.writer import Writer

            with open(p, "rb") as fh:
                msgs = list(make_reader(fh).iter_messages(log_time_order=False))
            schemas = {c.topic: s for s, c, _ in msgs}
            buf = io.BytesIO()
            w = Writer(buf)
            w.start()
            ids: dict[tuple[Any, ...], int] = {}
            for schema, chan, msg in msgs:
                for (s_name, s_enc, s_data, topic, m_enc, data) in edit(schema, chan, msg,
                                                                        schemas):
                    key = (s_name, s_enc, s_data, topic, m_enc)
                    if key not in ids:
                        sid = w.register_schema(s_name, s_enc, s_data)
                        ids[key] = w.register_channel(topic, m_enc, sid)
                    w.add_message(ids[key], log_time=msg.log_time, data=data,
                                  publish_time=msg.publish_time, sequence=msg.sequence)
            w.finish()
            p.write_bytes(buf.getvalue())
        return apply

    def same(s: Any, c: Any, m: Any) -> tuple[Any, ...]:
        return (s.name, s.encoding, s.data, c.topic, c.message_encoding, m.data)

    def odom_schema(s: Any, c: Any, m: Any, schemas: dict[str, Any]) -> list[tuple[Any, ...]]:
        if c.topic != "/ped/pose":
            return [same(s, c, m)]
        o = schemas["/av/odom"]
        return [(o.name, o.encoding, o.data, c.topic, c.message_encoding, m.data)]

    def strings(s: Any, c: Any, m: Any, schemas: dict[str, Any]) -> list[tuple[Any, ...]]:
        if c.topic != "/ped/pose":
            return [same(s, c, m)]
        return [("std_msgs/msg/String", "ros2msg", b"string data\n", c.topic, "cdr",
                 _cdr_string("x=1.0 y=2.0"))]

    def renamed(s: Any, c: Any, m: Any, schemas: dict[str, Any]) -> list[tuple[Any, ...]]:
        if c.topic != "/ped/pose":
            return [same(s, c, m)]
        return [("std_msgs/msg/String", s.encoding, s.data, c.topic, c.message_encoding,
                 m.data)]

    def idl(s: Any, c: Any, m: Any, schemas: dict[str, Any]) -> list[tuple[Any, ...]]:
        if c.topic != "/ped/pose":
            return [same(s, c, m)]
        return [(s.name, "ros2idl", s.data, c.topic, c.message_encoding, m.data)]

    def two_types(s: Any, c: Any, m: Any, schemas: dict[str, Any]) -> list[tuple[Any, ...]]:
        if c.topic != "/av/odom":
            return [same(s, c, m)]
        # the vehicle's odometry also published on the pedestrian's topic
        return [same(s, c, m), (s.name, s.encoding, s.data, "/ped/pose",
                                c.message_encoding, m.data)]
    return {
        "the pedestrian topic on the vehicle's Odometry schema": ("ros2", rewrite(odom_schema)),
        "the pedestrian topic carrying std_msgs/String messages": ("ros2", rewrite(strings)),
        "the pedestrian schema named std_msgs/msg/String": ("ros2", rewrite(renamed)),
        "the pedestrian schema encoding ros2idl": ("ros2", rewrite(idl)),
        "two message types on the pedestrian topic": ("ros2", rewrite(two_types)),
    }


# ---------------------------------------------------------------- wide CSVs, whole columns
def wide_csv() -> dict[str, tuple[str, Mutate]]:
    def extra(p: Path) -> None:
        h, b = _csv_rows(p)
        _csv_write(p, h + [f"extra_{k}" for k in range(10_000)],
                   [r + ["0"] * 10_000 for r in b])

    def header(p: Path) -> None:
        p.write_text(",".join(f"c{k}" for k in range(100_000)) + "\n", encoding="utf-8")
    return {"10 000 extra columns": ("text", extra),
            "a 100 000-column header and no rows": ("bytes", header)}


def whole_columns_csv(p: Path) -> dict[str, tuple[str, Mutate]]:
    from tests.reliability.hostile import _numeric

    h, b = _csv_rows(p)
    cols = [i for i in range(len(h)) if _numeric([r[i] for r in b if i < len(r)])][:6]

    def every(i: int, value: str) -> Mutate:
        def apply(q: Path) -> None:
            hh, bb = _csv_rows(q)
            for r in bb:
                if i < len(r):
                    r[i] = value
            _csv_write(q, hh, bb)
        return apply
    out: dict[str, tuple[str, Mutate]] = {}
    for i in cols:
        out[f"every value NaN in column {h[i]}"] = ("table", every(i, "nan"))
        out[f"every value inf in column {h[i]}"] = ("table", every(i, "inf"))
    return out


def whole_columns_parquet(p: Path) -> dict[str, tuple[str, Mutate]]:
    schema = pq.read_schema(p)
    floats = [f.name for f in schema if pa.types.is_floating(f.type)]

    def every(name: str, value: float) -> Mutate:
        def apply(q: Path) -> None:
            t = pq.read_table(q)
            i = t.schema.get_field_index(name)
            field = t.schema.field(name)
            pq.write_table(t.set_column(i, field, pa.array([value] * t.num_rows, field.type)), q)
        return apply
    out: dict[str, tuple[str, Mutate]] = {}
    for n in floats:
        out[f"every value NaN in column {n}"] = ("table", every(n, float("nan")))
        out[f"every value inf in column {n}"] = ("table", every(n, float("inf")))
    return out


# ---------------------------------------------------------------- all of round 8
def round8_mutations(path: Path, fmt: str, root_of: Callable[[Path], Path] | None = None
                     ) -> list[tuple[str, str, Mutate]]:
    """(family, name, mutate) of round 8 for a file of format ``fmt`` (``csv8`` and the
    like: a file no earlier round damaged)."""
    if fmt.endswith("8"):
        return extra_mutations(path, fmt[:-1])
    found: dict[str, tuple[str, Mutate]] = {}
    if fmt == "csv":
        found.update(wide_csv())
        found.update(whole_columns_csv(path))
    elif fmt == "parquet":
        found.update(whole_columns_parquet(path))
        if path.name == "pedestrians.parquet" and path.parent.name == "tracks":
            found.update(table_ids())
    elif fmt == "json" and path.name == "scene.json":
        found.update(scene_ids())
    elif fmt == "mcap":
        found.update(mcap_scene_ids())
    elif fmt == "ros2":
        found.update(ros2_types())
    elif fmt == "yaml" and path.name == "spec.yaml":
        found.update(spec_ids())
    elif fmt == "pipeline":
        found.update(pipeline8(root_of or (lambda p: p.parent.parent)))
    return [(family, name, m) for name, (family, m) in found.items()]
