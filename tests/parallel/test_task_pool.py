"""TaskPool: one engine per stage; imap gives results in item order with a bounded window."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pedcli.errors import ParameterError
from pedcli.parallel import TaskPool, _Ready
from tests.parallel.test_identical import PREDICT_OUTPUTS, _predict


def _slow_square(x: int) -> int:
    import time

    time.sleep(0.02 * (x % 3))  # later items finish first sometimes
    return x * x


def test_results_come_in_item_order_from_a_pool() -> None:
    items = list(range(9))
    with TaskPool(workers=2) as pool:
        assert pool.parallel
        assert list(pool.imap(_slow_square, items, window=3)) == [x * x for x in items]
        assert pool.submit(_slow_square, 5).result() == 25
    with TaskPool() as pool:
        assert not pool.parallel
        assert list(pool.imap(_slow_square, items)) == [x * x for x in items]
        assert list(pool.imap(_slow_square, [])) == []
    with pytest.raises(ParameterError, match="workers"):
        TaskPool(workers=0)


def test_results_come_in_item_order_from_dask(cluster: Any) -> None:
    items = list(range(7))
    with TaskPool(dask_address=cluster.scheduler_address) as pool:
        got = list(pool.imap(_slow_square, items, window=2))
    assert got == [x * x for x in items]


def test_predict_with_many_chunks_is_identical_across_engines(
        predict_tracks: Path, cluster: Any, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from pedcli.predict import stage

    monkeypatch.setattr(stage, "CHUNK_ORIGINS", 7)  # many chunks through one pool
    one = _predict(predict_tracks, tmp_path / "w1", workers=1)
    assert one == _predict(predict_tracks, tmp_path / "w2", workers=2)
    assert one == _predict(predict_tracks, tmp_path / "dask",
                           dask_address=cluster.scheduler_address)
    assert set(one) == set(PREDICT_OUTPUTS)


def test_predict_groups_read_their_own_sessions(predict_tracks: Path) -> None:
    """Each group task reads only its sessions' rows; grouping changes no origin."""
    import numpy as np

    from pedcli.predict import stage
    from pedcli.predict.origins import OriginParams
    from pedcli.predict.tracking import TrackingParams

    op, tp = OriginParams(stride_s=2.0, horizon_s=4.0), TrackingParams()
    pool = TaskPool(workers=3)  # not entered: the tasks run here, as a worker would run them
    tasks = stage.plan_groups(predict_tracks, op, tp, 7, True, pool)
    assert len(tasks) == 3
    ids = [stage._task_ids(t) for t in tasks]
    flat = [sid for g in ids for sid in g]
    assert flat == sorted(flat) and len(set(flat)) == len(flat) == 3
    read = stage._read_group(tasks[1].tracks, tasks[1].sessions)
    assert [str(i.session["session_id"]) for i in read] == ids[1]
    assert {str(s) for s in read[0].peds["session_id"]} == set(ids[1])
    got = stage._collect(tasks, [_Ready(stage._run_group(t)) for t in tasks], op, None)
    ref = stage.build_origins(predict_tracks, op, tp, 7)  # one group of three sessions
    assert got[2] == ref[2] and vars(got[1]) == vars(ref[1])
    assert sum(got[2].values()) > 0
    np.testing.assert_array_equal(got[0].state0, ref[0].state0)
    np.testing.assert_array_equal(got[0].gap_features, ref[0].gap_features)
