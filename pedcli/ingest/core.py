"""``pedcli ingest``: MCAP files and CSV session folders -> the track tables and a report.

Each session is read by one task (:func:`pedcli.parallel.map_tasks`: in-process, worker
processes or Dask) into Arrow part files in the staging folder; the parts are then appended
in input order to one Parquet file per table, in row groups of a fixed number of rows that
never span two sessions, so the output does not depend on ``workers`` and later stages can
read one session's row groups alone. With ``workers`` > 1, an indexed MCAP file larger than
its share of the study (a single long log, say) is split into contiguous ranges of its chunk
index (:func:`pedcli.io.mcap_reader.plan_chunk_ranges`), read by parallel tasks and joined in
file order (:func:`pedcli.ingest.session.combine_ranges`) into what one reader would give; a
file that cannot be joined exactly is read again sequentially.
Everything is staged with :func:`pedcli.io.atomic.atomic_outputs`: a failed ingest leaves
``--out`` as it was.
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from pedcli import __version__
from pedcli.errors import InputError, ParameterError, PedcliError, StrictModeError
from pedcli.ingest.session import (
    STREAMS,
    McapRead,
    SessionResult,
    combine_ranges,
    ingest_csv,
    ingest_mcap,
    mcap_result,
    read_mcap_range,
)
from pedcli.ingest.units import check_units
from pedcli.io import arrays
from pedcli.io import log_schemas as ls
from pedcli.io.atomic import atomic_outputs
from pedcli.io.files import check_regular, check_unchanged, fingerprint, walk
from pedcli.io.mcap_reader import ChunkPlan, plan_chunk_ranges
from pedcli.io.outdir import check_out
from pedcli.io.parquet import dictionary_columns, parquet_writer, write_table
from pedcli.parallel import map_tasks
from pedcli.provenance import library_versions
from pedcli.results import IngestReport
from pedcli.scene import Scene, parse_scene
from pedcli.tables import SESSIONS, TableSpec, check_arrow

if TYPE_CHECKING:  # --topics only: imported when a topic map is given
    from pedcli.ingest.topicmap import TopicMap

ROW_GROUP_ROWS = 65_536
RANGES_PER_WORKER = 8  # chunk ranges per worker for a long MCAP file (load balance)
STDIN = "-"  # an MCAP session read from standard input (a pipe: read sequentially)
STDIN_NAME = "<stdin>"
REPORT_NAME = IngestReport.FILE


@dataclass(frozen=True)
class Source:
    """One session to ingest: where it is, how to show it, its format."""

    path: Path
    display: str
    format: str  # "mcap" or "csv"


@dataclass
class IngestResult:
    """What :func:`ingest` wrote: the report (as written) and where."""

    out: Path
    report: IngestReport
    warnings: list[str] = field(default_factory=list)

    @property
    def sessions(self) -> list[dict[str, Any]]:
        return list(self.report.sessions)


# --- finding sessions -----------------------------------------------------------------------

def is_csv_session(folder: Path) -> bool:
    """A CSV session folder holds ``scene.json`` or ``pedestrian.csv``."""
    return (folder / "scene.json").is_file() or (folder / "pedestrian.csv").is_file()


# Files of a searched folder holding recordings that are not read as they are: said, since
# a session left out without a word makes a smaller study that looks whole.
_PACKED = (".zst", ".zstd", ".gz", ".lz4", ".xz", ".bz2", ".zip")
_OTHER_LOGS = {".db3": "a ROS 2 SQLite bag: convert it to MCAP with ros2 bag convert",
               ".bag": "a ROS 1 bag: convert it to MCAP with mcap convert"}
# pedcli.io.log_writer.CSV_FILES (not imported: it imports pandas; a test compares them)
_CONTRACT_CSV = frozenset({"pedestrian.csv", "vehicles.csv", "gaze.csv", "truth_actions.csv",
                           "truth_gaps.csv"})


# archives a logs folder may hold (sessions packed for transfer): never opened
_ARCHIVES = (".zip", ".tar", ".tgz", ".tar.gz", ".tar.xz", ".tar.bz2", ".tar.zst", ".7z",
             ".rar")
_BACKUPS = (".bak", ".orig", ".old", ".swp", "~")  # an editor's copies: not data
_CONTRACT_STEMS = {name.split(".")[0]: name for name in (*_CONTRACT_CSV, "scene.json")}


def _unread_reason(sub: Path) -> str | None:
    """Why a file found while searching a folder holds data that is not read, or None."""
    name = sub.name.lower()
    if ".mcap." in name:
        return ("a compressed MCAP file: decompress it" if name.endswith(_PACKED)
                else "not named *.mcap (a recording not yet closed?)")
    if sub.suffix.lower() in _OTHER_LOGS:
        return _OTHER_LOGS[sub.suffix.lower()]
    if name.endswith(_ARCHIVES):
        return "an archive: ingest does not open archives; unpack it"
    if sub.suffix.lower() == ".csv":
        if not is_csv_session(sub.parent):
            return "a CSV file outside a CSV session folder, which holds scene.json"
        if sub.name not in _CONTRACT_CSV:
            return "not a file of a CSV session, which reads " + ", ".join(sorted(_CONTRACT_CSV))
    elif is_csv_session(sub.parent) and not name.endswith(_BACKUPS) and (
            (read := _CONTRACT_STEMS.get(name.split(".")[0])) is not None and sub.name != read):
        # vehicles.xlsx, gaze.txt, pedestrian.csv.gz: a stream of the session, not read
        return f"a CSV session reads {read}, not {sub.name}"
    return None


def unread_files(inputs: Sequence[str | Path]) -> list[str]:
    """One warning per folder of ``inputs`` whose search met files that look like
    recordings but are not read (compressed MCAP, ROS bags, CSV files no session reads),
    naming up to five of them and why."""
    found: list[str] = []
    for raw in inputs:
        p = Path(raw)
        if str(raw) == STDIN or not p.is_dir():
            continue
        # a CSV session given itself: its own files (its subfolders are not searched)
        subs = ([q for q in sorted(p.iterdir()) if q.is_file()] if is_csv_session(p)
                else walk(p)[1])
        unread = [f"{sub.relative_to(p)} ({why})" for sub in subs
                  if (why := _unread_reason(sub)) is not None]
        if unread:
            more = f"; and {len(unread) - 5} more" if len(unread) > 5 else ""
            found.append(f"{p}: {len(unread)} file(s) found here hold data that is not read: "
                         f"{'; '.join(unread[:5])}{more}")
    return found


def discover(inputs: Sequence[str | Path]) -> list[Source]:
    """The sessions named by ``inputs`` (MCAP files, CSV session folders, folders of them).

    Folders are searched recursively in sorted order, folders reached through a symbolic
    link included (each real folder once); a path given twice counts once. Raises
    :class:`InputError` for a missing path or a folder with no session. What a search met
    but does not read: :func:`unread_files`.
    """
    if not inputs:
        raise InputError("no input given; expected MCAP files or CSV session folders")
    found: list[Source] = []
    seen: set[Path] = set()

    def add(p: Path, fmt: str) -> None:
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            found.append(Source(p, str(p), fmt))

    for raw in inputs:
        if str(raw) == STDIN:
            if any(src.display == STDIN_NAME for src in found):
                raise InputError("standard input (-) can be given only once")
            found.append(Source(Path(STDIN), STDIN_NAME, "mcap"))
            continue
        p = Path(raw)
        if not p.exists():
            raise InputError("no such file or folder; expected an MCAP file or a CSV session "
                             "folder", p)
        check_regular(p)  # a named pipe or a device: never a folder of sessions either
        if p.is_file():
            if p.suffix.lower() == ".csv" or p.name == "scene.json":
                raise InputError("is a file of a CSV session; give the session's folder "
                                 "instead", p)
            add(p, "mcap")
            continue
        if is_csv_session(p):
            add(p, "csv")
            continue
        before = len(found)
        dirs, files = walk(p)  # linked folders too, as a pipeline's dependencies
        for sub in sorted([*dirs, *files]):
            if sub.is_file() and sub.suffix.lower() == ".mcap":
                add(sub, "mcap")
            elif sub.is_dir() and is_csv_session(sub):
                add(sub, "csv")
        if len(found) == before:
            raise InputError("no MCAP files (*.mcap) or CSV session folders (with scene.json) "
                             "found in this folder", p)
    return found


def source_files(sources: Sequence[Source], topics: str | Path | None = None) -> list[Path]:
    """The files ingest reads for ``sources``: each MCAP file, each CSV session folder's
    own files (and the topic map): fingerprinted before the reads and checked after them
    (:func:`pedcli.io.files.check_unchanged`), so that tracks never come from a file that
    another program wrote while ingest read it."""
    files = [] if topics is None else [Path(topics)]
    for src in sources:
        if src.display == STDIN_NAME:
            continue
        if src.format == "csv":
            files += sorted(f for f in src.path.iterdir() if f.is_file())
        else:
            files.append(src.path)
    return files


# --- tasks: one per session, or one per chunk range of a long MCAP file --------------------

@dataclass(frozen=True)
class _SessionTask:
    index: int
    src: Source
    parts_root: str
    strict: bool
    topic_map: TopicMap | None = None  # ingest --topics: MCAP files of other systems


@dataclass(frozen=True)
class _RangeTask:
    index: int
    src: Source
    parts_root: str
    scene: Scene
    t0_ns: int
    part: int
    chunk_range: tuple[int, int]


@dataclass(frozen=True)
class _Split:
    """A source read as chunk ranges: its plan and parsed scene."""

    plan: ChunkPlan
    scene: Scene


def _run_task(task: _SessionTask | _RangeTask) -> SessionResult | McapRead:
    if isinstance(task, _RangeTask):
        parts = Path(task.parts_root) / f"{task.index:06d}.r{task.part:03d}"
        return read_mcap_range(task.src.path, task.src.display, parts, task.scene, task.t0_ns,
                               task.chunk_range)
    return _run_source(task.index, task.src, task.parts_root, task.strict,
                       topic_map=task.topic_map)


def _run_source(index: int, src: Source, parts_root: str, strict: bool,
                sub: str = "", topic_map: TopicMap | None = None) -> SessionResult:
    parts = Path(parts_root) / f"{index:06d}{sub}"
    if src.format == "csv":
        return ingest_csv(index, src.path, src.display, parts, strict=strict)
    if topic_map is not None:
        from pedcli.ingest.mapped import ingest_mapped

        return ingest_mapped(index, src.path, src.display, parts, topic_map, strict=strict)
    if src.display == STDIN_NAME:
        return ingest_mcap(index, sys.stdin.buffer, src.display, parts, strict=strict)
    return ingest_mcap(index, src.path, src.display, parts, strict=strict)


def _source_bytes(src: Source) -> int:
    try:
        if src.format == "mcap":
            return src.path.stat().st_size
        return sum(f.stat().st_size for f in src.path.iterdir() if f.is_file())
    except OSError:
        return 0


def plan_splits(sources: Sequence[Source], workers: int) -> dict[int, _Split]:
    """The MCAP files worth reading as several chunk ranges, by source index.

    With ``workers`` > 1, a file bigger than its fair share of the study (total bytes /
    workers) gets up to ``RANGES_PER_WORKER * ceil(size / share)`` ranges (at most that many
    per worker): one long log is read by every worker; a study of similar sessions is not
    split at all.
    """
    if workers < 2:
        return {}
    sizes = [_source_bytes(s) for s in sources]
    share = sum(sizes) / workers
    splits: dict[int, _Split] = {}
    for i, (src, size) in enumerate(zip(sources, sizes, strict=True)):
        if src.format != "mcap" or src.display == STDIN_NAME or share <= 0 or size <= share:
            continue
        # several ranges per share: the pool starts the longest first and evens the finish
        k = RANGES_PER_WORKER * min(workers, -(-size // max(int(share), 1)))
        plan = plan_chunk_ranges(src.path, int(k), ls.SCENE)
        if plan is None or len(plan.ranges) < 2:
            continue
        try:
            scene = parse_scene(json.loads(plan.first_payload), src.display)
        except (ValueError, RecursionError, PedcliError):
            continue  # the sequential read reports it
        splits[i] = _Split(plan, scene)
    return splits


def _tasks(sources: Sequence[Source], parts_root: str, strict: bool,
           splits: dict[int, _Split],
           topic_map: TopicMap | None = None) -> list[_SessionTask | _RangeTask]:
    tasks: list[_SessionTask | _RangeTask] = []
    for i, src in enumerate(sources):
        sp = splits.get(i)
        if sp is None:
            tasks.append(_SessionTask(i, src, parts_root, strict, topic_map))
            continue
        for k, rng in enumerate(sp.plan.ranges):
            tasks.append(_RangeTask(i, src, parts_root, sp.scene, sp.plan.first_log_time_ns, k,
                                    rng))
    return tasks


def _task_cost(task: _SessionTask | _RangeTask, splits: dict[int, _Split]) -> float:
    """About how long a task takes (bytes to read), to start the longest tasks first."""
    if isinstance(task, _RangeTask):
        a, b = task.chunk_range
        return float(b - a) / max(splits[task.index].plan.chunks, 1) * _source_bytes(task.src)
    return float(_source_bytes(task.src))


def _gather(sources: Sequence[Source], tasks: list[_SessionTask | _RangeTask],
            outputs: list[SessionResult | McapRead], splits: dict[int, _Split],
            parts_root: str, strict: bool) -> list[SessionResult]:
    """One result per source, in input order (chunk ranges joined, or the file re-read)."""
    by_source: dict[int, list[Any]] = {}
    for t, o in zip(tasks, outputs, strict=True):
        by_source.setdefault(t.index, []).append(o)
    results = []
    for i, src in enumerate(sources):
        outs = by_source[i]
        sp = splits.get(i)
        if sp is None:
            results.append(outs[0])
            continue
        joined = combine_ranges(src.display, sp.scene, outs, sp.plan.expected,
                                Path(parts_root) / f"{i:06d}")
        if joined is None:  # not exactly joinable: read it as one task would have
            results.append(_run_source(i, src, parts_root, strict, sub="-whole"))
        else:
            results.append(mcap_result(i, src.display, joined, strict))
    return results


# --- assembling the tables ------------------------------------------------------------------

def _append_parts(spec: TableSpec, sessions: list[list[str]], path: Path) -> None:
    """Concatenate IPC part files into one Parquet file: each session's parts (in order) in
    row groups of ``ROW_GROUP_ROWS`` rows, its last one shorter, so that a row group never
    holds two sessions (a per-session task reads just its row groups) and the layout does not
    depend on the parts' batch sizes."""
    with parquet_writer(path, spec.schema, spec,
                        use_dictionary=dictionary_columns(spec.schema)) as writer:
        _append_sessions(spec, sessions, writer)


def _append_sessions(spec: TableSpec, sessions: list[list[str]],
                     writer: pq.ParquetWriter) -> None:
    buffered: list[pa.RecordBatch] = []
    rows = 0

    def emit(n: int) -> None:
        nonlocal buffered, rows
        table = pa.Table.from_batches(buffered, schema=spec.schema)
        writer.write_table(table.slice(0, n).combine_chunks(), row_group_size=max(n, 1))
        rest = table.slice(n)
        buffered = rest.to_batches() if rest.num_rows else []
        rows = rest.num_rows

    for parts in sessions:
        for part in parts:
            # a plain file, not a memory map: mapped pages would count as resident memory
            with pa.OSFile(part, "rb") as fh, pa.ipc.open_stream(fh) as rd:
                for batch in rd:
                    buffered.append(batch)
                    rows += batch.num_rows
                    while rows >= ROW_GROUP_ROWS:
                        emit(ROW_GROUP_ROWS)
        if rows:
            emit(rows)


def _sessions_table(results: list[SessionResult], path: Path) -> pa.Table:
    """The sessions table (one row per session, input order), checked against its spec
    (errors name ``path``, the file it is written to)."""
    scenes = [r.scene for r in results]
    columns: dict[str, list[Any]] = {
        "session_id": [s.session_id for s in scenes],
        "participant_id": [s.participant_id for s in scenes],
        "condition": [s.condition for s in scenes],
        "source_path": [r.source_path for r in results],
        "source_format": [r.source_format for r in results],
        "origin_x_m": [s.origin_x_m for s in scenes],
        "origin_y_m": [s.origin_y_m for s in scenes],
        "road_heading_rad": [s.road_heading_rad for s in scenes],
        "crosswalk_width_m": [s.crosswalk_width_m for s in scenes],
        "lanes": [s.lanes for s in scenes], "lane_width_m": [s.lane_width_m for s in scenes],
        "one_way": [s.one_way for s in scenes],
        "decision_zone_m": [s.decision_zone_m for s in scenes],
        "start_time_ns": [r.start_time_ns for r in results],  # int64 ns, null when unknown
    }
    table = pa.Table.from_arrays([arrays.column(columns[f.name], f.type)
                                  for f in SESSIONS.schema], schema=SESSIONS.schema)
    return check_arrow(table, SESSIONS, path)


def _check_unique_ids(results: list[SessionResult]) -> None:
    first: dict[str, str] = {}
    for r in results:
        sid = r.scene.session_id
        if sid in first:
            raise InputError(f"session_id {sid!r} is also the session of {first[sid]}; "
                             "every session needs its own id", r.source_path)
        first[sid] = r.source_path


def ingest_report(inputs: Sequence[str | Path], strict: bool,
                  results: list[SessionResult], topics: str | None = None) -> IngestReport:
    """``ingest_report.json`` (deterministic: no times, no worker counts)."""
    sessions = [r.report() for r in results]
    totals: dict[str, dict[str, int]] = {}
    for sd in STREAMS:
        t = {"read": 0, "kept": 0, "nonfinite_dropped": 0, "duplicates_removed": 0,
             "unsorted_reordered": 0, "implausible_dropped": 0}
        for r in results:
            c = r.counts.get(sd.name)
            if c is None:
                continue
            t["read"] += c.read
            t["kept"] += c.kept
            t["nonfinite_dropped"] += c.nonfinite
            t["duplicates_removed"] += c.duplicates
            t["unsorted_reordered"] += c.unsorted
            t["implausible_dropped"] += c.implausible
        totals[sd.name] = t
    return IngestReport(
        stage="ingest", pedcli_version=__version__, versions=library_versions(),
        parameters={"inputs": [str(i) for i in inputs], "strict": strict,
                    **({"topics": topics} if topics is not None else {})},
        frame="crosswalk (docs/design.md): x along the road in the direction of travel, y across "
              "it, origin at the crosswalk centre on the road centre line; metres; t_s is "
              "session time in seconds (zero at the /scene message in MCAP)",
        session_count=len(sessions), sessions=sessions, totals=totals,
        repaired_records=sum(s["repaired_records"] for s in sessions),
        rejected_records=sum(s["rejected_records"] for s in sessions),
        warnings=[w for r in results for w in r.warnings])


def ingest(inputs: Sequence[str | Path], out: str | Path, *, strict: bool = False,
           workers: int = 1, dask_address: str | None = None,
           on_progress: Callable[[int, int], None] | None = None,
           topics: str | Path | None = None) -> IngestResult:
    """Ingest every session of ``inputs`` into ``out`` and return the report.

    Writes ``pedestrians``, ``vehicles``, ``gaze``, ``sessions``, ``truth_actions`` and
    ``truth_gaps`` (``.parquet``) and ``ingest_report.json``. ``on_progress(done, total)``
    is called as sessions finish. Raises a :class:`pedcli.errors.PedcliError` naming the file
    for bad input; ``strict`` turns every repair and recovery warning into an error.
    With ``dask_address``, the workers must see ``out``'s parent folder (a shared file system).
    ``topics``: a topic map (:mod:`pedcli.ingest.topicmap`) for MCAP files of other systems
    (ROS 2, ...); CSV sessions are read as always.
    """
    check_out(out, "ingest", inputs=[i for i in inputs if str(i) != STDIN_NAME])
    topic_map: TopicMap | None = None
    if topics is not None:
        from pedcli.ingest.topicmap import load_topic_map

        topic_map = load_topic_map(topics)
    sources = discover(inputs)
    unread = unread_files(inputs)
    if strict and unread:
        where, _, what = unread[0].partition(": ")
        raise StrictModeError(what + " (--strict)", where)
    if (workers > 1 or dask_address or topic_map) and any(
            s.display == STDIN_NAME for s in sources):
        raise ParameterError("standard input (-) can only be read with --workers 1, without "
                             "--dask and without --topics")
    out_dir = Path(out)
    read = fingerprint(source_files(sources, topics))  # the versions about to be read
    splits = plan_splits(sources, workers) if topic_map is None else {}
    done = 0

    with atomic_outputs(out_dir, "ingest") as stage:
        parts_root = str((stage / ".parts").resolve())
        tasks = _tasks(sources, parts_root, strict, splits, topic_map)
        left: dict[int, int] = {}
        for t in tasks:
            left[t.index] = left.get(t.index, 0) + 1

        def progress(k: int) -> None:  # a session is done when all its tasks are
            nonlocal done
            left[tasks[k].index] -= 1
            if left[tasks[k].index] == 0:
                done += 1
                if on_progress:
                    on_progress(done, len(sources))

        outputs = map_tasks(_run_task, tasks, workers=workers, dask_address=dask_address,
                            on_done=progress, costs=[_task_cost(t, splits) for t in tasks])
        results = _gather(sources, tasks, outputs, splits, parts_root, strict)
        _check_unique_ids(results)
        for r in results:  # people faster than anyone runs: positions in centimetres?
            check_units(r, strict)
        check_unchanged(read)  # a recorder still writing, a copy replacing a file
        jobs = [(sd.spec, [r.parts[sd.name] for r in results if sd.name in r.parts],
                 stage / f"{sd.spec.name}.parquet") for sd in STREAMS]
        if workers > 1:  # one thread per table: Parquet encoding releases the GIL
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(lambda job: _append_parts(*job), jobs))
        else:
            for job in jobs:
                _append_parts(*job)
        sessions_path = stage / "sessions.parquet"
        write_table(_sessions_table(results, sessions_path), SESSIONS, sessions_path)
        report = ingest_report(inputs, strict, results,
                               str(topics) if topics is not None else None)
        report.warnings[:0] = unread
        report.save(stage)
        shutil.rmtree(parts_root, ignore_errors=True)
    return IngestResult(out_dir, report, list(report.warnings))
