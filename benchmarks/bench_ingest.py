"""Ingest benchmark: `pedcli ingest` against a bare mcap decoding loop, CSV speed, memory.

    python benchmarks/bench_ingest.py [--seconds 300] [--sessions 4] [--repeat 3] [--out DIR]
        [--study-participants 10] [--study-logs DIR]

First, on a simulated study (``--study-participants`` participants x 3 conditions, written by
``pedcli.simulate``; or the MCAP files of ``--study-logs``), in one run, wall and CPU time of
the ``pedcli ingest`` command (a fresh process with default options: start-up and imports
included, as a user or a check runs it) and of the library call ``pedcli.ingest.ingest``
against two floors and the bare loop below, each ratio labelled (medians of ``--repeat``
rounds that alternate floor, record-reader floor, command and library call):

- the strict floor: every chunk record read and decompressed (mcap's ``Chunk.read`` and
  ``get_chunk_data_stream`` at the chunk index's offsets), nothing else;
- the record-reader floor: every record of the file read with mcap's own ``StreamReader``
  (``emit_chunks=True``) and every chunk decompressed. Its message-index records are parsed
  entry by entry in Python, about 9x the strict floor: the "reading the chunk records and
  decompressing them" of 1.35 s that issue #22 measured on a study of this size must have
  been this (the strict floor of that study is about 0.14 s).

Then:

Measures, on synthetic sessions written with :mod:`pedcli.io.log_writer` (1 pedestrian at
60 Hz, 4 vehicles at 60 Hz, gaze at 120 Hz: 420 messages per second of session):

1. the bare loop ``for schema, channel, message in reader.iter_messages():
   json.loads(message.data)`` over the MCAP files (the issue's reference);
2. ``pedcli.ingest.ingest`` over the same files, Parquet writing and report included
   (in-process, and the ``pedcli ingest`` command in a subprocess, start-up included);
   the ratio is ingest time / bare-loop time (goal <= 1.0);
3. batch decoding alternatives for one channel: pyarrow.json over newline-joined payloads
   (used) vs orjson per message vs json.loads per message;
4. CSV ingest of the same sessions (rows/s);
5. peak RSS of a subprocess ingesting one normal session and one 10 times longer;
6. ``--workers 2`` against ``--workers 1`` on the multi-session study.

Best of ``--repeat`` runs for the other timings (the machine is shared). Results are printed
as a rich table and saved to ``benchmarks/results/bench_ingest.json`` (``--study-only``: the
study part printed, nothing saved).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pandas as pd
import pyarrow as pa
import pyarrow.json as pj

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mcap.data_stream import ReadDataStream  # noqa: E402
from mcap.reader import SeekingReader, make_reader  # noqa: E402
from mcap.records import Chunk  # noqa: E402
from mcap.stream_reader import StreamReader, get_chunk_data_stream  # noqa: E402

from pedcli.ingest import ingest  # noqa: E402
from pedcli.io.log_writer import SessionLog, write_csv_session, write_mcap_session  # noqa: E402
from pedcli.scene import Scene  # noqa: E402

MSGS_PER_S = 60 + 4 * 60 + 120


def make_session(session_id: str, seconds: float, seed: int) -> SessionLog:
    """A synthetic session: a pedestrian walking, 4 vehicles driving, gaze samples."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(0.0, seconds, 1 / 60), 6)
    n = len(t)
    ped = pd.DataFrame({"t_s": t, "pedestrian_id": "ped1",
                        "x": 100 + np.cumsum(rng.normal(0, 0.02, n)),
                        "y": -30 + np.cumsum(rng.normal(0, 0.02, n))})
    vehicles = []
    for k in range(4):
        vehicles.append(pd.DataFrame({
            "t_s": t, "vehicle_id": f"av{k}", "x": 50 + ((10 * t + 40 * k) % 200),
            "y": -30 + 1.75 * (1 if k % 2 else -1) + rng.normal(0, 0.05, n),
            "speed_mps": 10 + rng.normal(0, 0.1, n), "lane": k % 2 + 1}))
    veh = pd.concat(vehicles).sort_values("t_s", kind="stable").reset_index(drop=True)
    tg = np.round(np.arange(0.0, seconds, 1 / 120), 6)
    kinds = np.array(["vehicle", "road", "sidewalk", "other"])[rng.integers(0, 4, len(tg))]
    gaze = pd.DataFrame({"t_s": tg, "target_kind": kinds,
                         "target_id": np.where(kinds == "vehicle", "av1", None),
                         "confidence": rng.uniform(0.5, 1.0, len(tg))})
    scene = Scene(session_id, session_id.split("-")[0], "aggressive", 100.0, -30.0, 0.4, 3.0,
                  2, 3.5)
    return SessionLog(scene, ped, veh, gaze)


def best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def read_decompress(files: list[Path]) -> int:
    """The floor: every chunk record read and decompressed (bytes out); nothing decoded."""
    n = 0
    for f in files:
        with open(f, "rb") as fh:
            summary = SeekingReader(fh).get_summary()
            assert summary is not None
            for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                fh.seek(ci.chunk_start_offset + 9)  # after the record's opcode and length
                _, size = get_chunk_data_stream(Chunk.read(ReadDataStream(fh)))
                n += size
    return n


def _summary(path: Path) -> Any:
    with open(path, "rb") as fh:
        summary = SeekingReader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    return summary


def read_records_decompress(files: list[Path]) -> int:
    """The record-reader floor: every record read by mcap's StreamReader (its message
    indexes parsed entry by entry), every chunk decompressed (bytes out); nothing decoded."""
    n = 0
    for f in files:
        with open(f, "rb") as fh:
            for record in StreamReader(fh, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    n += get_chunk_data_stream(record)[1]
    return n


def _ratio(a: tuple[float, float], b: tuple[float, float]) -> dict[str, float]:
    return {"wall": a[0] / b[0], "cpu": a[1] / b[1]}


def cli_ingest(files: list[Path], out: Path) -> tuple[float, float]:
    """Wall and CPU time (s, the child's user + system) of ``pedcli ingest FILES --out OUT``
    in a fresh process with default options, as a user (or a check) runs it."""
    cmd = [sys.executable, "-m", "pedcli", "ingest", *map(str, files), "--out", str(out)]
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _timed(fn: Callable[[], object]) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def _median(runs: list[tuple[float, float]]) -> dict[str, float]:
    return {"wall": float(np.median([r[0] for r in runs])),
            "cpu": float(np.median([r[1] for r in runs]))}


def study_vs_floor(files: list[Path], work: Path, repeat: int,
                   with_bare: bool = True) -> dict[str, object]:
    """``pedcli ingest`` (a fresh process, default options) against both floors, on the same
    files, in one run: ``repeat`` rounds alternating floor, record-reader floor, the command
    and the library call; medians. The bare loop (~30 s) runs once (``with_bare``)."""
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in ("floor", "records", "cli",
                                                                  "library")}
    for r in range(repeat):
        runs["floor"].append(_timed(lambda: read_decompress(files)))
        runs["records"].append(_timed(lambda: read_records_decompress(files)))
        runs["cli"].append(cli_ingest(files, work / f"out_cli_{r}"))
        lib_out = work / f"out_lib_{r}"
        runs["library"].append(_timed(lambda: ingest(files, lib_out)))  # noqa: B023 (called now)
        for out in (work / f"out_cli_{r}", work / f"out_lib_{r}"):
            shutil.rmtree(out, ignore_errors=True)
    bare = _timed(lambda: bare_loop(files)) if with_bare else (math.nan, math.nan)
    m = {k: _median(v) for k, v in runs.items()}
    pairs = {k: (v["wall"], v["cpu"]) for k, v in m.items()}
    return {
        "files": len(files), "mcap_bytes": sum(f.stat().st_size for f in files),
        "decompressed_bytes": read_decompress(files),
        "messages": sum(int(s.statistics.message_count) for s in map(_summary, files)),
        "rounds": repeat,
        "floor_s": m["floor"], "record_reader_floor_s": m["records"],
        "bare_loop_s": {"wall": bare[0], "cpu": bare[1]},
        "cli_ingest_s": m["cli"], "library_ingest_s": m["library"],
        "ingest_to_floor_ratio": _ratio(pairs["cli"], pairs["floor"]),
        "ingest_to_record_reader_floor_ratio": _ratio(pairs["cli"], pairs["records"]),
        "library_to_record_reader_floor_ratio": _ratio(pairs["library"], pairs["records"]),
        "ingest_to_bare_ratio": _ratio(pairs["cli"], bare),
        "runs_wall_s": {k: [round(x[0], 3) for x in v] for k, v in runs.items()},
    }


def simulated_study(participants: int, out: Path) -> list[Path]:
    from pedcli.simulate.study import simulate_study
    simulate_study(participants, 2020, out, fmt="mcap")
    return sorted(out.glob("*.mcap"))


def bare_loop(files: list[Path]) -> int:
    n = 0
    for f in files:
        with open(f, "rb") as fh:
            for _schema, _channel, message in make_reader(fh).iter_messages():
                json.loads(message.data)
                n += 1
    return n


def peak_rss_mb(inputs: list[Path], out: Path) -> float:
    """Peak resident memory (VmHWM, MB) of a fresh process that ingests ``inputs``.

    (ru_maxrss would carry the parent's peak over exec on Linux; VmHWM is per process image.)
    """
    code = ("import sys; sys.path.insert(0, sys.argv[1]);"
            "from pedcli.ingest import ingest; ingest(sys.argv[3:], sys.argv[2]);"
            "print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])")
    res = subprocess.run([sys.executable, "-c", code, str(REPO), str(out), *map(str, inputs)],
                         check=True, capture_output=True, text=True)
    return int(res.stdout.strip().splitlines()[-1]) / 1024.0


def decode_alternatives(path: Path, repeat: int) -> dict[str, float]:
    """Messages/s of three ways to decode the /vehicle/state payloads of one file."""
    with open(path, "rb") as fh:
        payloads = [m.data for _, c, m in make_reader(fh).iter_messages(
            topics=["/vehicle/state"], log_time_order=False)]
    schema = pa.schema([("vehicle_id", pa.string()), ("x", pa.float64()), ("y", pa.float64()),
                        ("speed_mps", pa.float64()), ("lane", pa.int64())])

    def with_pyarrow() -> None:
        pj.read_json(pa.py_buffer(b"\n".join(payloads)),
                     read_options=pj.ReadOptions(use_threads=False, block_size=1 << 26),
                     parse_options=pj.ParseOptions(explicit_schema=schema))

    def with_orjson() -> None:
        recs = [orjson.loads(p) for p in payloads]
        pa.table({f: pa.array([r.get(f) for r in recs]) for f in schema.names})

    def with_json() -> None:
        recs = [json.loads(p) for p in payloads]
        pa.table({f: pa.array([r.get(f) for r in recs]) for f in schema.names})

    n = len(payloads)
    return {"pyarrow.json batch": n / best(with_pyarrow, repeat),
            "orjson per message + pa.array": n / best(with_orjson, repeat),
            "json.loads per message + pa.array": n / best(with_json, repeat)}


def _arguments() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="length of a normal session")
    ap.add_argument("--sessions", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--long-factor", type=int, default=10)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results")
    ap.add_argument("--study-participants", type=int, default=10,
                    help="participants of the simulated study (0: skip that part)")
    ap.add_argument("--study-logs", type=Path, default=None,
                    help="MCAP files of an existing study instead of simulating one")
    ap.add_argument("--study-only", action="store_true",
                    help="measure the study part only; print it, save nothing")
    return ap.parse_args()


def study_part(args: argparse.Namespace, work: Path) -> dict[str, object] | None:
    """The simulated (or given) study against the floors, or None when skipped."""
    if args.study_logs is None and args.study_participants <= 0:
        return None
    files = (sorted(args.study_logs.glob("*.mcap")) if args.study_logs is not None
             else simulated_study(args.study_participants, work / "study"))
    study = study_vs_floor(files, work, args.repeat, with_bare=not args.study_only)
    study["participants"] = None if args.study_logs is not None else args.study_participants
    return study


def synthetic_part(args: argparse.Namespace, work: Path) -> dict[str, float]:
    """Times (s) and counts on the synthetic sessions (module docstring, items 1-6)."""
    mcaps, csvs = [], []
    for i in range(args.sessions):
        log = make_session(f"p{i:02d}-bench", args.seconds, seed=i)
        mcaps.append(work / "mcap" / f"p{i:02d}.mcap")
        mcaps[-1].parent.mkdir(parents=True, exist_ok=True)
        write_mcap_session(log, mcaps[-1])
        csvs.append(work / "csv" / f"p{i:02d}")
        write_csv_session(log, csvs[-1])
    m: dict[str, float] = {"messages": bare_loop(mcaps)}
    m["bare"] = best(lambda: bare_loop(mcaps), args.repeat)
    m["ingest"] = best(lambda: ingest(mcaps, work / "out_mcap"), args.repeat)
    cli = [sys.executable, "-m", "pedcli", "ingest", *map(str, mcaps), "--out",
           str(work / "out_cli"), "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    m["cli"] = best(lambda: subprocess.run(cli, check=True, env=env), args.repeat)
    version = [sys.executable, "-m", "pedcli", "--version"]
    m["startup"] = best(lambda: subprocess.run(version, check=True, env=env,
                                               capture_output=True), args.repeat)
    m["csv"] = best(lambda: ingest(csvs, work / "out_csv"), args.repeat)
    m["w1"] = best(lambda: ingest(mcaps, work / "out_w1", workers=1), args.repeat)
    m["w2"] = best(lambda: ingest(mcaps, work / "out_w2", workers=2), args.repeat)
    m["decode"] = decode_alternatives(mcaps[0], args.repeat)  # type: ignore[assignment]
    long_log = make_session("p99-long", args.seconds * args.long_factor, seed=99)
    long_path = work / "long" / "p99.mcap"
    long_path.parent.mkdir(parents=True)
    write_mcap_session(long_log, long_path)
    del long_log
    m["rss_normal"] = peak_rss_mb([mcaps[0]], work / "rss_normal")
    m["rss_long"] = peak_rss_mb([long_path], work / "rss_long")
    m["long"] = best(lambda: ingest([long_path], work / "out_long"), 1)
    return m


def results_of(args: argparse.Namespace, load_start: list[float], study: dict | None,  # type: ignore[type-arg]
               m: dict[str, float]) -> dict[str, object]:
    """The content of ``bench_ingest.json``."""
    n_msgs = int(m["messages"])
    long_msgs = int(args.seconds * args.long_factor * MSGS_PER_S) + 1
    return {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    "note": "shared machine; study: medians of alternated rounds, "
                            "the rest: best of repeats",
                    "load_average_start": load_start,
                    "load_average_end": list(os.getloadavg())},
        "study": study,
        # the goal's figure: the command's wall time on the simulated study (medians)
        "ingest_to_floor_time_ratio": (study["ingest_to_floor_ratio"]["wall"]
                                       if study is not None else None),
        "ingest_to_record_reader_floor_time_ratio": (
            study["ingest_to_record_reader_floor_ratio"]["wall"] if study is not None
            else None),
        "workload": {"sessions": args.sessions, "session_seconds": args.seconds,
                     "messages": n_msgs, "messages_per_session_second": MSGS_PER_S},
        "bare_loop_msgs_per_s": n_msgs / m["bare"],
        "ingest_msgs_per_s": n_msgs / m["ingest"],
        "ingest_to_bare_time_ratio": m["ingest"] / m["bare"],
        "cli_msgs_per_s_incl_startup": n_msgs / m["cli"],
        "cli_to_bare_time_ratio": m["cli"] / m["bare"],
        "cli_startup_s": m["startup"],
        "cli_minus_startup_to_bare_time_ratio": (m["cli"] - m["startup"]) / m["bare"],
        "csv_rows_per_s": (n_msgs - args.sessions) / m["csv"],  # CSV: no scene message
        "workers2_speedup": m["w1"] / m["w2"],
        "decode_msgs_per_s": m["decode"],
        "peak_rss_mb": {"normal_session": m["rss_normal"],
                        f"{args.long_factor}x_longer_session": m["rss_long"]},
        "long_session": {"messages": long_msgs, "ingest_msgs_per_s": long_msgs / m["long"]},
    }


def main() -> None:
    args = _arguments()
    load_start = list(os.getloadavg())
    work = Path(tempfile.mkdtemp(prefix="bench_ingest_"))
    try:
        study = study_part(args, work)
        if args.study_only:
            print(json.dumps({"load_average_start": load_start, "study": study,
                              "load_average_end": list(os.getloadavg())}, indent=2))
            return
        measured = synthetic_part(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    results = results_of(args, load_start, study, measured)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_ingest.json").write_text(json.dumps(results, indent=2) + "\n")
    _print(results, args)


def _print(r: dict, args: argparse.Namespace) -> None:  # type: ignore[type-arg]
    from rich.console import Console
    from rich.table import Table

    t = Table(title="ingest benchmark", caption=(
        f"{r['workload']['sessions']} MCAP sessions x {args.seconds:.0f} s "
        f"({r['workload']['messages']} messages); study: medians of {args.repeat} alternated "
        f"rounds, the rest: best of {args.repeat}; 1-min load "
        f"{r['machine']['load_average_start'][0]:.1f} at start, "
        f"{r['machine']['load_average_end'][0]:.1f} at end; "
        f"ratio = pedcli ingest time / bare loop time (goal <= 1.0)"), caption_justify="left")
    t.add_column("measure", justify="left")
    t.add_column("value", justify="right")
    st = r["study"]
    if st is not None:
        t.add_row(f"study: {st['files']} MCAP files, {st['mcap_bytes'] / 1e6:.0f} MB, "
                  f"{st['messages']:,} messages", "")
        for key, label in (("floor_s", "strict floor: chunk records read + decompressed"),
                           ("record_reader_floor_s", "record-reader floor: mcap StreamReader "
                                                     "over every record + decompress"),
                           ("bare_loop_s", "bare loop"),
                           ("cli_ingest_s", "pedcli ingest (fresh process, default options)"),
                           ("library_ingest_s", "library call pedcli.ingest.ingest")):
            t.add_row(f"  {label}: wall / CPU (s)",
                      f"{st[key]['wall']:.2f} / {st[key]['cpu']:.2f}")
        for key, label in (("ingest_to_floor_ratio", "pedcli ingest / strict floor"),
                           ("ingest_to_record_reader_floor_ratio",
                            "pedcli ingest / record-reader floor (the issue's 1.35 s kind)"),
                           ("library_to_record_reader_floor_ratio",
                            "library call / record-reader floor"),
                           ("ingest_to_bare_ratio", "pedcli ingest / bare loop")):
            t.add_row(f"  ratio {label}: wall / CPU",
                      f"{st[key]['wall']:.2f} / {st[key]['cpu']:.2f}")
    t.add_row("bare loop: mcap iter_messages + json.loads (msg/s)",
              f"{r['bare_loop_msgs_per_s']:,.0f}")
    t.add_row("pedcli ingest, library call incl. Parquet (msg/s)", f"{r['ingest_msgs_per_s']:,.0f}")
    t.add_row("ratio ingest / bare loop (time)", f"{r['ingest_to_bare_time_ratio']:.2f}")
    t.add_row("pedcli ingest CLI incl. start-up (msg/s)",
              f"{r['cli_msgs_per_s_incl_startup']:,.0f}")
    t.add_row("ratio CLI / bare loop (time)", f"{r['cli_to_bare_time_ratio']:.2f}")
    t.add_row("CLI start-up alone: pedcli --version (s)", f"{r['cli_startup_s']:.2f}")
    t.add_row("ratio (CLI - start-up) / bare loop (time)",
              f"{r['cli_minus_startup_to_bare_time_ratio']:.2f}")
    for k, v in r["decode_msgs_per_s"].items():
        t.add_row(f"decode /vehicle/state: {k} (msg/s)", f"{v:,.0f}")
    t.add_row("CSV ingest (rows/s)", f"{r['csv_rows_per_s']:,.0f}")
    t.add_row("--workers 2 speed-up over 1", f"{r['workers2_speedup']:.2f}x")
    for k, v in r["peak_rss_mb"].items():
        t.add_row(f"peak RSS, {k.replace('_', ' ')} (MB)", f"{v:.0f}")
    t.add_row(f"long session ingest ({r['long_session']['messages']} msg) (msg/s)",
              f"{r['long_session']['ingest_msgs_per_s']:,.0f}")
    Console().print(t)


if __name__ == "__main__":
    main()
