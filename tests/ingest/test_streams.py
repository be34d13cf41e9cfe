"""StreamWriter: sorted, de-duplicated output with exact repair counts, whatever the batching."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
from hypothesis import given, settings
from hypothesis import strategies as st

from pedcli.ingest.streams import StreamWriter, read_part
from pedcli.tables import PEDESTRIANS


def _table(t: list[float], ids: list[str], x: list[float]) -> pa.Table:
    return pa.table({"pedestrian_id": pa.array(ids, pa.string()), "t_s": pa.array(t, pa.float64()),
                     "x_m": pa.array(x, pa.float64()), "y_m": pa.array(x, pa.float64())})


def _run(rows: list[tuple[float, str, float]], batch: int, part: Path,
         buffer_rows: int = 1) -> tuple[pa.Table, object]:
    w = StreamWriter(PEDESTRIANS, "s", "t_s", "pedestrian_id", ("t_s", "x_m", "y_m"), part,
                     buffer_rows=buffer_rows)
    for i in range(0, len(rows), batch):
        chunk = rows[i:i + batch]
        w.add(_table([r[0] for r in chunk], [r[1] for r in chunk], [r[2] for r in chunk]))
    counts = w.close()
    table = read_part(part) if part.exists() else PEDESTRIANS.schema.empty_table()
    return table, counts


def _reference(rows: list[tuple[float, str, float]]) -> tuple[list[tuple[float, str, float]],
                                                              int, int, int]:
    finite = [r for r in rows if np.isfinite(r[0]) and np.isfinite(r[2])]
    nonfinite = len(rows) - len(finite)
    last: dict[str, float] = {}
    unsorted = 0
    for t, i, _ in finite:
        if t < last.get(i, -np.inf):
            unsorted += 1
        last[i] = max(last.get(i, -np.inf), t)
    seen: set[tuple[float, str]] = set()
    kept = []
    for r in finite:
        if (r[0], r[1]) not in seen:
            seen.add((r[0], r[1]))
            kept.append(r)
    kept.sort(key=lambda r: (r[0], r[1]))
    return kept, nonfinite, len(finite) - len(kept), unsorted


_times = st.one_of(st.integers(0, 30).map(float), st.just(float("nan")))
_rows = st.lists(st.tuples(_times, st.sampled_from(["a", "b", "c"]),
                           st.one_of(st.floats(-5, 5), st.just(float("inf")))), max_size=60)


@settings(max_examples=60, deadline=None)
@given(rows=_rows, batch=st.integers(1, 17), buffer_rows=st.sampled_from([1, 7, 65_536]))
def test_stream_matches_reference(tmp_path_factory, rows, batch, buffer_rows) -> None:  # type: ignore[no-untyped-def]
    part = tmp_path_factory.mktemp("s") / "p.arrows"
    table, counts = _run(rows, batch, part, buffer_rows)
    kept, nonfinite, dups, unsorted = _reference(rows)
    got = list(zip(table.column("t_s").to_pylist(), table.column("pedestrian_id").to_pylist(),
                   table.column("x_m").to_pylist(), strict=True))
    assert got == kept
    assert counts.nonfinite == nonfinite  # type: ignore[attr-defined]
    assert counts.duplicates == dups  # type: ignore[attr-defined]
    assert counts.unsorted == unsorted  # type: ignore[attr-defined]
    assert counts.kept == len(kept) and counts.read == len(rows)  # type: ignore[attr-defined]
    if len(kept):
        assert set(table.column("session_id").to_pylist()) == {"s"}


def test_late_sample_after_flush(tmp_path: Path) -> None:
    rows = [(float(t), "a", float(t)) for t in range(10)] + [(3.0, "a", 99.0), (2.5, "a", 7.0)]
    table, counts = _run(rows, 4, tmp_path / "p.arrows")  # one repair per batch: late rows
    assert table.column("t_s").to_pylist() == [0, 1, 2, 2.5, 3, 4, 5, 6, 7, 8, 9]
    assert table.column("x_m").to_pylist()[4] == 3.0  # first of the duplicate kept
    assert counts.duplicates == 1 and counts.unsorted == 2  # type: ignore[attr-defined]


def test_buffered_rows_give_the_same_part(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    rows = [(float(t), str(i), float(x)) for t, i, x in zip(
        rng.integers(0, 40, 300), rng.choice(["a", "b", "c"], 300), rng.normal(size=300),
        strict=True)]
    ref, ref_counts = _run(rows, 9, tmp_path / "a.arrows", buffer_rows=1)
    got, got_counts = _run(rows, 9, tmp_path / "b.arrows", buffer_rows=50)
    whole, whole_counts = _run(rows, 9, tmp_path / "c.arrows", buffer_rows=10_000)
    assert ref_counts.duplicates > 0 and ref_counts.unsorted > 0  # type: ignore[attr-defined]
    assert got.equals(ref) and whole.equals(ref)
    assert got_counts == ref_counts and whole_counts == ref_counts
