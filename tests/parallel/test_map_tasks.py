"""map_tasks / TaskPool: results in item order whatever the engine, costs, errors, and
one thread per worker process."""

from __future__ import annotations

import time
from typing import Any

import pytest

from pedcli.errors import ParameterError, SchemaError
from pedcli.parallel import TaskPool, map_tasks


def slow_square(x: int) -> int:
    time.sleep(0.01 * (x % 3))  # finish out of order
    return x * x


def fail_on_three(x: int) -> int:
    if x == 3:
        raise SchemaError("bad record 3", "f.mcap")
    return x


def one_thread(_: int) -> tuple[int, Any]:
    import pyarrow as pa
    from threadpoolctl import threadpool_info

    return pa.cpu_count(), [i["num_threads"] for i in threadpool_info()]


def test_order_and_costs() -> None:
    items = list(range(9))
    want = [x * x for x in items]
    assert map_tasks(slow_square, items, workers=1) == want
    assert map_tasks(slow_square, items, workers=2) == want
    costs = [float(x % 4) for x in items]
    done: list[int] = []
    assert map_tasks(slow_square, items, workers=2, costs=costs, on_done=done.append) == want
    assert sorted(done) == items


def _pooled(func: Any, items: list[int]) -> list[Any]:
    with TaskPool(workers=2) as pool:
        return list(pool.imap(func, items))


def test_errors_propagate() -> None:
    for run in (lambda: map_tasks(fail_on_three, range(6), workers=2),
                lambda: _pooled(fail_on_three, list(range(6)))):
        with pytest.raises(SchemaError, match="bad record 3"):
            run()
    with pytest.raises(ParameterError):
        map_tasks(slow_square, [1], workers=0)


def test_worker_processes_use_one_thread() -> None:
    with TaskPool(workers=2) as pool:
        pooled = list(pool.imap(one_thread, [0, 1]))
    for arrow, blas in [*map_tasks(one_thread, [0, 1], workers=2), *pooled]:
        assert arrow == 1 and all(n == 1 for n in blas)


def test_dask_order(cluster: Any) -> None:
    items = list(range(7))
    want = [x * x for x in items]
    addr = cluster.scheduler_address
    assert map_tasks(slow_square, items, dask_address=addr, costs=[-x for x in items]) == want
