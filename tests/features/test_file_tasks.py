"""The features stage reads each session in its own task: same bytes as reading the tables
once, row groups planned per session, errors naming the file and the session."""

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
from pedcli.features.stage import plan_file_tasks, run_features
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


def test_file_tasks_equal_reading_the_tables_once(tracks: Path, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    plan = plan_file_tasks(tracks, FeatureParams())
    assert plan is not None
    tasks, _, truth = plan
    assert [t.session["session_id"] for t in tasks] == ["s0", "s1", "s2"]
    assert len({t.rows["pedestrians"].row_groups for t in tasks}) == 3  # own row groups
    assert set(truth) == {"truth_actions", "truth_gaps"}
    run_features(tracks, tmp_path / "w1", workers=1)
    run_features(tracks, tmp_path / "w2", workers=2)
    files = _bytes(tmp_path / "w1")
    assert files == _bytes(tmp_path / "w2")
    monkeypatch.setattr(stage, "plan_file_tasks", lambda *a: None)  # the whole-table path
    run_features(tracks, tmp_path / "once", workers=1)
    assert files == _bytes(tmp_path / "once")
    assert b'"truth_check": {' in files["features_report.json"]


def test_huge_row_groups_are_read_once(tracks: Path, tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    # vehicles and gaze are one row group holding three sessions: each task would read 3x
    assert pq.ParquetFile(tracks / "vehicles.parquet").num_row_groups == 1
    run_features(tracks, tmp_path / "tasks")
    monkeypatch.setattr(stage, "ROW_GROUP_SLACK", 1.0)
    monkeypatch.setattr(stage, "ROW_GROUP_SLACK_ROWS", 0)
    assert plan_file_tasks(tracks, FeatureParams()) is None
    run_features(tracks, tmp_path / "once", workers=2)  # tables read once, same outputs
    assert _bytes(tmp_path / "tasks") == _bytes(tmp_path / "once")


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
