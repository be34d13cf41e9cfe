"""Ingest benchmark: `pedcli ingest` against a bare mcap decoding loop, CSV speed, memory.

    python benchmarks/bench_ingest.py [--seconds 300] [--sessions 4] [--repeat 3] [--out DIR]
        [--study-participants 10] [--study-logs DIR]

First, on a simulated study (``--study-participants`` participants x 3 conditions, written by
``pedcli.simulate``; or the MCAP files of ``--study-logs``): ``pedcli.ingest.ingest`` against
the floor, reading every chunk record and decompressing it (mcap's ``Chunk.read`` and
``get_chunk_data_stream``, nothing decoded), and against the bare loop below: wall and CPU
time, both ratios, in one run. Then:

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

Best of ``--repeat`` runs for every timing (the machine is shared). Results are printed as a
rich table and saved to ``benchmarks/results/bench_ingest.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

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
from mcap.stream_reader import get_chunk_data_stream  # noqa: E402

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


def best_wall_cpu(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Best wall time and best CPU time (process_time) of ``repeat`` runs, in s."""
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus)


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


def study_vs_floor(files: list[Path], work: Path, repeat: int) -> dict[str, object]:
    """ingest against the read+decompress floor and the bare loop, on the same files."""
    floor = best_wall_cpu(lambda: read_decompress(files), repeat)
    bare = best_wall_cpu(lambda: bare_loop(files), repeat)
    run = best_wall_cpu(lambda: ingest(files, work / "out_study"), repeat)
    return {
        "files": len(files), "mcap_bytes": sum(f.stat().st_size for f in files),
        "decompressed_bytes": read_decompress(files), "messages": bare_loop(files),
        "floor_s": {"wall": floor[0], "cpu": floor[1]},
        "bare_loop_s": {"wall": bare[0], "cpu": bare[1]},
        "ingest_s": {"wall": run[0], "cpu": run[1]},
        "ingest_to_floor_ratio": {"wall": run[0] / floor[0], "cpu": run[1] / floor[1]},
        "ingest_to_bare_ratio": {"wall": run[0] / bare[0], "cpu": run[1] / bare[1]},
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


def main() -> None:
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
    args = ap.parse_args()

    load_start = list(os.getloadavg())
    work = Path(tempfile.mkdtemp(prefix="bench_ingest_"))
    try:
        study = None
        if args.study_logs is not None or args.study_participants > 0:
            files = (sorted(args.study_logs.glob("*.mcap")) if args.study_logs is not None
                     else simulated_study(args.study_participants, work / "study"))
            study = study_vs_floor(files, work, args.repeat)
            study["participants"] = (None if args.study_logs is not None
                                     else args.study_participants)
        mcaps, csvs = [], []
        for i in range(args.sessions):
            log = make_session(f"p{i:02d}-bench", args.seconds, seed=i)
            mcaps.append(work / "mcap" / f"p{i:02d}.mcap")
            mcaps[-1].parent.mkdir(parents=True, exist_ok=True)
            write_mcap_session(log, mcaps[-1])
            csvs.append(work / "csv" / f"p{i:02d}")
            write_csv_session(log, csvs[-1])
        n_msgs = bare_loop(mcaps)
        t_bare = best(lambda: bare_loop(mcaps), args.repeat)
        t_ingest = best(lambda: ingest(mcaps, work / "out_mcap"), args.repeat)
        cli = [sys.executable, "-m", "pedcli", "ingest", *map(str, mcaps), "--out",
               str(work / "out_cli"), "--quiet"]
        env = dict(os.environ, PYTHONPATH=str(REPO))
        t_cli = best(lambda: subprocess.run(cli, check=True, env=env), args.repeat)
        version = [sys.executable, "-m", "pedcli", "--version"]
        t_startup = best(lambda: subprocess.run(version, check=True, env=env,
                                                capture_output=True), args.repeat)
        n_rows = n_msgs - args.sessions  # CSV rows: every sample, no scene message
        t_csv = best(lambda: ingest(csvs, work / "out_csv"), args.repeat)
        t_w1 = best(lambda: ingest(mcaps, work / "out_w1", workers=1), args.repeat)
        t_w2 = best(lambda: ingest(mcaps, work / "out_w2", workers=2), args.repeat)
        decode = decode_alternatives(mcaps[0], args.repeat)

        long_log = make_session("p99-long", args.seconds * args.long_factor, seed=99)
        long_path = work / "long" / "p99.mcap"
        long_path.parent.mkdir(parents=True)
        write_mcap_session(long_log, long_path)
        del long_log
        rss_normal = peak_rss_mb([mcaps[0]], work / "rss_normal")
        rss_long = peak_rss_mb([long_path], work / "rss_long")
        t_long = best(lambda: ingest([long_path], work / "out_long"), 1)
        long_msgs = int(args.seconds * args.long_factor * MSGS_PER_S) + 1
    finally:
        shutil.rmtree(work, ignore_errors=True)

    results = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "note": "shared machine; best of repeats",
                    "load_average_start": load_start,
                    "load_average_end": list(os.getloadavg())},
        "study": study,
        # the goal's figure: wall time on the simulated study, as the other ratios
        "ingest_to_floor_time_ratio": (study["ingest_to_floor_ratio"]["wall"]  # type: ignore[index]
                                       if study is not None else None),
        "workload": {"sessions": args.sessions, "session_seconds": args.seconds,
                     "messages": n_msgs, "messages_per_session_second": MSGS_PER_S},
        "bare_loop_msgs_per_s": n_msgs / t_bare,
        "ingest_msgs_per_s": n_msgs / t_ingest,
        "ingest_to_bare_time_ratio": t_ingest / t_bare,
        "cli_msgs_per_s_incl_startup": n_msgs / t_cli,
        "cli_to_bare_time_ratio": t_cli / t_bare,
        "cli_startup_s": t_startup,
        "cli_minus_startup_to_bare_time_ratio": (t_cli - t_startup) / t_bare,
        "csv_rows_per_s": n_rows / t_csv,
        "workers2_speedup": t_w1 / t_w2,
        "decode_msgs_per_s": decode,
        "peak_rss_mb": {"normal_session": rss_normal,
                        f"{args.long_factor}x_longer_session": rss_long},
        "long_session": {"messages": long_msgs, "ingest_msgs_per_s": long_msgs / t_long},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_ingest.json").write_text(json.dumps(results, indent=2) + "\n")
    _print(results, args)


def _print(r: dict, args: argparse.Namespace) -> None:  # type: ignore[type-arg]
    from rich.console import Console
    from rich.table import Table

    t = Table(title="ingest benchmark", caption=(
        f"{r['workload']['sessions']} MCAP sessions x {args.seconds:.0f} s "
        f"({r['workload']['messages']} messages); best of {args.repeat}; 1-min load "
        f"{r['machine']['load_average_start'][0]:.1f} at start, "
        f"{r['machine']['load_average_end'][0]:.1f} at end; "
        f"ratio = pedcli ingest time / bare loop time (goal <= 1.0)"), caption_justify="left")
    t.add_column("measure", justify="left")
    t.add_column("value", justify="right")
    st = r["study"]
    if st is not None:
        t.add_row(f"study: {st['files']} MCAP files, {st['mcap_bytes'] / 1e6:.0f} MB, "
                  f"{st['messages']:,} messages", "")
        for key, label in (("floor_s", "read + decompress chunks (floor)"),
                           ("bare_loop_s", "bare loop"), ("ingest_s", "pedcli ingest")):
            t.add_row(f"  {label}: wall / CPU (s)",
                      f"{st[key]['wall']:.2f} / {st[key]['cpu']:.2f}")
        t.add_row("  ratio ingest / floor: wall / CPU",
                  f"{st['ingest_to_floor_ratio']['wall']:.2f} / "
                  f"{st['ingest_to_floor_ratio']['cpu']:.2f}")
        t.add_row("  ratio ingest / bare loop: wall / CPU",
                  f"{st['ingest_to_bare_ratio']['wall']:.2f} / "
                  f"{st['ingest_to_bare_ratio']['cpu']:.2f}")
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
