"""Per-session parallelism: the same task function in-process, in worker processes, or on Dask.

Stages call :func:`map_tasks` with a top-level (picklable) function and a list of task
arguments; results come back in input order whatever the engine, so outputs do not depend
on ``workers`` or on the cluster.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterator, Sequence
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
    costs: Sequence[float] | None = None,
) -> list[R]:
    """Apply ``func`` to every item; return the results in the order of ``items``.

    ``workers`` > 1 uses a process pool; ``dask_address`` (``tcp://host:port``) submits the
    same tasks to a running ``dask.distributed`` scheduler. ``on_done(i)`` is called as each
    task finishes (for progress bars). ``costs`` (one per item, e.g. bytes to read) makes
    the engines start the costliest tasks first, which shortens the run when tasks differ in
    size; results are still in item order. Exceptions raised by a task (e.g. ``PedcliError``)
    propagate unchanged.
    """
    if workers < 1:
        raise ParameterError(f"--workers must be at least 1, found {workers}")
    order = list(range(len(items)))
    if costs is not None:
        order.sort(key=lambda i: -costs[i])  # stable: equal costs keep item order
    if dask_address:
        return _map_dask(func, items, dask_address, on_done, order)
    if workers == 1 or len(items) <= 1:
        out = []
        for i, item in enumerate(items):
            out.append(func(item))
            if on_done:
                on_done(i)
        return out
    results: list[Any] = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items)),
                             initializer=_init_worker) as pool:
        futures = {pool.submit(func, items[i]): i for i in order}
        from concurrent.futures import as_completed

        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_done:
                on_done(i)
    return results


def _init_worker() -> None:
    """One thread per worker process for Arrow and BLAS: ``workers`` processes then use
    ``workers`` cores, instead of each spinning threads for every core (oversubscription)."""
    try:
        import pyarrow as pa

        pa.set_cpu_count(1)
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        pass
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - comes with scikit-learn
        pass


def _dask_client(address: str) -> Any:
    """A ``dask.distributed`` client of the scheduler at ``address`` (ParameterError if not)."""
    try:
        from dask.distributed import Client
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise ParameterError("--dask needs dask.distributed installed") from exc
    try:
        return Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise ParameterError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc


def _map_dask(func: Callable[[T], R], items: Sequence[T], address: str,
              on_done: Callable[[int], None] | None, order: list[int]) -> list[R]:
    from dask.distributed import as_completed

    client = _dask_client(address)
    try:
        # priorities: the scheduler runs the costliest tasks first
        futures = [client.submit(func, items[i], pure=False, priority=len(order) - rank)
                   for rank, i in enumerate(order)]
        index = {f.key: i for f, i in zip(futures, order, strict=True)}
        for fut in as_completed(futures):
            if on_done:
                on_done(index[fut.key])
        gathered = client.gather(futures)
        results: list[Any] = [None] * len(items)
        for i, r in zip(order, gathered, strict=True):
            results[i] = r
        return results
    finally:
        client.close()


class _Ready:
    """A finished in-process task (same interface as a future)."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def result(self) -> Any:
        return self._value


class TaskPool:
    """One engine for a whole stage: in-process, a process pool, or a Dask client.

    ``submit(func, item)`` returns a future-like object (``.result()``); in-process tasks
    run at submission. A stage can submit work, do something else in the main process while
    the workers run (e.g. load a model), then collect; ``imap`` streams results in order.
    """

    def __init__(self, workers: int = 1, dask_address: str | None = None) -> None:
        if workers < 1:
            raise ParameterError(f"--workers must be at least 1, found {workers}")
        self.workers = workers
        self.dask_address = dask_address
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None

    @property
    def parallel(self) -> bool:
        return self.workers > 1 or self.dask_address is not None

    @property
    def local_processes(self) -> bool:
        """Worker processes forked from this one (they inherit its module state)."""
        import multiprocessing

        return (self.workers > 1 and self.dask_address is None
                and multiprocessing.get_start_method() == "fork")

    def __enter__(self) -> TaskPool:
        if self.dask_address:
            self._client = _dask_client(self.dask_address)
        elif self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             initializer=_init_worker)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._client is not None:
            self._client.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def submit(self, func: Callable[[T], R], item: T) -> Any:
        if self._client is not None:
            return self._client.submit(func, item, pure=False)
        if self._pool is not None:
            return self._pool.submit(func, item)
        return _Ready(func(item))

    def imap(self, func: Callable[[T], R], items: Sequence[T],
             window: int | None = None) -> Iterator[R]:
        """Results in item order, at most ``window`` (default 2 * workers) in flight."""
        w = window or 2 * self.workers
        pending: deque[Any] = deque()
        nxt = 0
        while nxt < len(items) or pending:
            while nxt < len(items) and (len(pending) < w or not self.parallel):
                pending.append(self.submit(func, items[nxt]))
                nxt += 1
                if not self.parallel:
                    break
            yield pending.popleft().result()
