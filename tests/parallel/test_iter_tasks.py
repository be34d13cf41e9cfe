"""iter_tasks: results in item order from one pool or cluster, a bounded window in flight."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from pedcli.errors import ParameterError
from pedcli.parallel import iter_tasks
from tests.parallel.test_identical import PREDICT_OUTPUTS, _predict, cluster, predict_tracks

__all__ = ["cluster", "predict_tracks"]  # module fixtures shared with test_identical


def _slow_square(x: int) -> int:
    import time

    time.sleep(0.02 * (x % 3))  # later items finish first sometimes
    return x * x


def test_results_come_in_item_order_from_a_pool() -> None:
    items = list(range(9))
    assert list(iter_tasks(_slow_square, items, workers=2, window=3)) == [x * x for x in items]
    assert list(iter_tasks(_slow_square, items)) == [x * x for x in items]
    assert list(iter_tasks(_slow_square, [])) == []
    with pytest.raises(ParameterError, match="workers"):
        list(iter_tasks(_slow_square, items, workers=0))


def test_results_come_in_item_order_from_dask(cluster: Any) -> None:
    items = list(range(7))
    got = list(iter_tasks(_slow_square, items, dask_address=cluster.scheduler_address,
                          window=2))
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
