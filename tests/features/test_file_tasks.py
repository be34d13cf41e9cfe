"""The features stage reads each session in its own task (Parquet filters on session_id):
bytes independent of workers and row groups, no row of an unknown session left out, errors
naming the file and the session."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import pedcli.features.stage as stage
from pedcli.errors import SchemaError
from pedcli.features.params import FeatureParams
from pedcli.features.stage import plan_tasks, run_features
from pedcli.tables import TRUTH_ACTIONS, TRUTH_GAPS
from tests.features.test_stage import OUTPUTS, three_sessions, write_tracks


def _bytes(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in OUTPUTS}


@pytest.fixture
def tracks(tmp_path: Path) -> Path:
    folder = write_tracks(tmp_path / "tracks", three_sessions())
    peds = pq.read_table(folder / "pedestrians.parquet")
    # one row group per session, as ingest writes them, and truth tables
    sid = peds.column("session_id").to_numpy(zero_copy_only=False)
    pq.write_table(peds, folder / "pedestrians.parquet",
                   row_group_size=int(np.bincount(pd.factorize(sid)[0]).min()))
    acts = pd.DataFrame({"session_id": ["s0", "s1", "s2"], "pedestrian_id": "ped1",
                         "t_s": 0.0, "action": "approach"})
    pq.write_table(pa.Table.from_pandas(acts, TRUTH_ACTIONS.schema, preserve_index=False),
                   folder / "truth_actions.parquet")
    gaps = pd.DataFrame({"session_id": ["s0", "s1"], "pedestrian_id": "ped1",
                         "gap_start_s": [3.0, 4.0], "accepted": [True, False]})
    from pedcli.io.parquet import write_table

    write_table(gaps, TRUTH_GAPS, folder / "truth_gaps.parquet")
    return folder


def test_each_task_reads_its_own_session(tracks: Path, tmp_path: Path) -> None:
    tasks, _, truth = plan_tasks(tracks, FeatureParams())
    assert [t.session["session_id"] for t in tasks] == ["s0", "s1", "s2"]
    peds = pq.read_table(tracks / "pedestrians.parquet").column("session_id").to_pylist()
    assert [t.rows["pedestrians"].n_rows for t in tasks] == [peds.count(f"s{i}")
                                                             for i in range(3)]
    one = stage.process_file_task(tasks[1])
    assert one.error is None and one.report["session_id"] == "s1"
    assert set(one.tables["actions"].column("session_id").to_pylist()) == {"s1"}
    assert set(truth) == {"truth_actions", "truth_gaps"}
    run_features(tracks, tmp_path / "w1", workers=1)
    run_features(tracks, tmp_path / "w2", workers=2)
    files = _bytes(tmp_path / "w1")
    assert files == _bytes(tmp_path / "w2")
    assert b'"truth_check": {' in files["features_report.json"]


def test_outputs_do_not_depend_on_row_groups(tracks: Path, tmp_path: Path) -> None:
    run_features(tracks, tmp_path / "per_session")
    for name in ("pedestrians", "vehicles", "gaze"):  # one row group holding every session
        table = pq.read_table(tracks / f"{name}.parquet")
        pq.write_table(table, tracks / f"{name}.parquet", row_group_size=table.num_rows)
        assert pq.ParquetFile(tracks / f"{name}.parquet").num_row_groups == 1
    run_features(tracks, tmp_path / "one_group", workers=2)
    before, after = _bytes(tmp_path / "per_session"), _bytes(tmp_path / "one_group")
    assert before.pop("params.json") != after.pop("params.json")  # input hashes differ
    assert before == after


def test_unknown_session_is_an_error_not_dropped(tracks: Path, tmp_path: Path) -> None:
    peds = pq.read_table(tracks / "pedestrians.parquet")
    sid = peds.column("session_id").to_numpy(zero_copy_only=False).astype(object)
    sid[0] = "s9"
    peds = peds.set_column(peds.schema.get_field_index("session_id"), "session_id",
                           pa.array(sid.tolist(), pa.string()))
    pq.write_table(peds, tracks / "pedestrians.parquet")
    with pytest.raises(SchemaError, match="session_id 's9' is not in the sessions table"):
        run_features(tracks, tmp_path / "out")


def test_bad_value_names_file_and_session(tracks: Path, tmp_path: Path) -> None:
    peds = pq.read_table(tracks / "pedestrians.parquet")
    x = peds.column("x_m").to_numpy().copy()
    sid = peds.column("session_id").to_numpy(zero_copy_only=False)
    x[np.flatnonzero(sid == "s1")[3]] = np.nan
    peds = peds.set_column(peds.schema.get_field_index("x_m"), "x_m", pa.array(x))
    pq.write_table(peds, tracks / "pedestrians.parquet", row_group_size=50)
    for w in (1, 2):
        with pytest.raises(SchemaError, match=r"x_m has 1 NaN value\(s\) in session 's1'") as e:
            run_features(tracks, tmp_path / f"out{w}", workers=w)
        assert "pedestrians.parquet" in str(e.value)
        assert not (tmp_path / f"out{w}").exists()


def test_a_read_that_skips_rows_is_an_error_not_a_shorter_session(
        tracks: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A flipped byte in a row group's min / max makes pyarrow's filtered read skip that row
    # group; stand-in: the filtered read returns all but the first row.
    real_read = pq.read_table

    def short_read(*args: object, **kwargs: object) -> pa.Table:
        table = real_read(*args, **kwargs)  # type: ignore[arg-type]
        return table.slice(1) if kwargs.get("filters") else table

    monkeypatch.setattr(stage.pq, "read_table", short_read)
    with pytest.raises(SchemaError, match=r"the read of session 's0' gave \d+ row\(s\) of the "
                                          r"\d+ its session_id column holds") as e:
        run_features(tracks, tmp_path / "out")
    assert "pedestrians.parquet" in str(e.value)
    assert not (tmp_path / "out").exists()
