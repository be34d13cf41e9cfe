"""Fuzzing the readers: whatever the bytes, only PedcliError escapes (or the session ingests)."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pedcli.errors import PedcliError
from pedcli.ingest.session import ingest_csv, ingest_mcap
from pedcli.io.log_writer import write_mcap_session
from tests.conftest import REPO
from tests.io.sessions import small_log

FIXTURES = REPO / "tests" / "fixtures" / "ingest"
_SETTINGS = settings(max_examples=int(os.environ.get("PEDCLI_FUZZ_EXAMPLES", "40")), deadline=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])

_BASE_MCAP: bytes | None = None


def _base_mcap() -> bytes:
    global _BASE_MCAP
    if _BASE_MCAP is None:
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "s.mcap"
            write_mcap_session(small_log(60), p, chunk_size=1024)
            _BASE_MCAP = p.read_bytes()
    return _BASE_MCAP


def _try_mcap(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "f.mcap"
        p.write_bytes(data)
        try:
            ingest_mcap(0, p, str(p), Path(d) / "parts")
        except PedcliError as exc:
            assert str(p) in str(exc)


@_SETTINGS
@given(st.binary(max_size=300))
def test_random_bytes_as_mcap(data: bytes) -> None:
    _try_mcap(data)


@_SETTINGS
@given(st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8),
       st.one_of(st.none(), st.floats(0.05, 1.0)))
@example(flips=[(313409, 1)], keep=None)  # found by hypothesis: a chunk index pointing nowhere
def test_mutated_mcap(flips: list[tuple[int, int]], keep: float | None) -> None:
    data = bytearray(_base_mcap())
    for pos, val in flips:
        data[pos % len(data)] = val
    if keep is not None:
        data = data[: int(len(data) * keep)]
    _try_mcap(bytes(data))


_CELL = st.one_of(st.sampled_from(["", "nan", "inf", "-inf", "1e400", "x", "ped1", "1.5", "0",
                                   '"a,b"', "vehicle", "none", "NA", "true"]),
                  st.text(alphabet=st.characters(codec="utf-8"), max_size=6))


@_SETTINGS
@given(name=st.sampled_from(["pedestrian.csv", "vehicles.csv", "gaze.csv", "truth_gaps.csv",
                             "truth_actions.csv", "scene.json"]),
       header=st.booleans(),
       rows=st.lists(st.lists(_CELL, min_size=0, max_size=7), max_size=6),
       raw=st.one_of(st.none(), st.binary(max_size=80)))
def test_fuzzed_csv_session(name: str, header: bool, rows: list[list[str]],
                            raw: bytes | None) -> None:
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "sess"
        shutil.copytree(FIXTURES / "mirrored_csv", folder)
        target = folder / name
        if raw is not None:
            target.write_bytes(raw)
        else:
            first = target.read_text().splitlines()[0] if header and name != "scene.json" else ""
            body = "\n".join(",".join(r) for r in rows)
            target.write_text((first + "\n" if first else "") + body + "\n")
        try:
            ingest_csv(0, folder, str(folder), Path(d) / "parts")
        except PedcliError as exc:
            assert str(folder) in str(exc)
