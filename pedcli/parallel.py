"""Per-session parallelism: the same task function in-process, in worker processes, or on Dask.

Stages call :func:`map_tasks` with a top-level (picklable) function and a list of task
arguments; results come back in input order whatever the engine, so outputs do not depend
on ``workers`` or on the cluster.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from pedcli.errors import ParameterError

T = TypeVar("T")
R = TypeVar("R")


def map_tasks(
    func: Callable[[T], R],
    items: Sequence[T],
    workers: int = 1,
    dask_address: str | None = None,
    on_done: Callable[[int], None] | None = None,
) -> list[R]:
    """Apply ``func`` to every item; return the results in the order of ``items``.

    ``workers`` > 1 uses a process pool; ``dask_address`` (``tcp://host:port``) submits the
    same tasks to a running ``dask.distributed`` scheduler. ``on_done(i)`` is called as each
    task finishes (for progress bars). Exceptions raised by a task (e.g. ``PedcliError``)
    propagate unchanged.
    """
    if workers < 1:
        raise ParameterError(f"--workers must be at least 1, found {workers}")
    if dask_address:
        return _map_dask(func, items, dask_address, on_done)
    if workers == 1 or len(items) <= 1:
        out = []
        for i, item in enumerate(items):
            out.append(func(item))
            if on_done:
                on_done(i)
        return out
    results: list[Any] = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        futures = {pool.submit(func, item): i for i, item in enumerate(items)}
        from concurrent.futures import as_completed

        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_done:
                on_done(i)
    return results


def _map_dask(func: Callable[[T], R], items: Sequence[T], address: str,
              on_done: Callable[[int], None] | None) -> list[R]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise ParameterError("--dask needs dask.distributed installed") from exc
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise ParameterError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
    try:
        futures = client.map(func, list(items), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            if on_done:
                on_done(index[fut.key])
        return list(client.gather(futures))
    finally:
        client.close()
