"""One executor for every stage: the same task function in-process, in worker processes, or
on a Dask cluster.

A stage opens a :class:`TaskPool` and gives it top-level (picklable) task functions:
``map`` (all results, in item order), ``imap`` (streamed in item order, a bounded number in
flight) or ``submit`` (one future). Results never depend on the engine, so outputs do not
depend on ``workers`` or on the cluster. :func:`map_tasks` is ``TaskPool(...).map`` in one
call. Dask workers read the files a task names: they need the same file system.

Worker processes start with the platform's default method: forked on Linux, so they inherit
every module the stage imported before its first task and import nothing themselves. A
:class:`SideProcess` is one more process for a stage's own serial steps (a figure, a model
file), started once the stage's modules are imported.
"""

from __future__ import annotations

import importlib
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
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
    """``func`` applied to every item, results in the order of ``items`` (see
    :meth:`TaskPool.map`); one process per item at most."""
    with TaskPool(min(workers, max(len(items), 1)), dask_address) as pool:
        return pool.map(func, items, on_done=on_done, costs=costs)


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


class _Ready:
    """A finished in-process task (same interface as a future)."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def result(self) -> Any:
        return self._value


def _init_side(imports: Sequence[str]) -> None:
    _init_worker()
    for name in imports:
        importlib.import_module(name)


class SideProcess:
    """One extra process for the serial steps of a stage run with worker processes (e.g.
    rendering a figure, serialising a model), given to its :class:`TaskPool` (``side=``).

    Start it once the stage's own modules are imported (a forked process inherits them): it
    then imports the modules ``imports`` (in order: what those steps need, e.g. matplotlib)
    while the workers compute, and runs the steps there, so the stage's process neither
    imports them nor holds its interpreter for them. Not before: forked earlier it imports
    the stage's libraries (pandas, scikit-learn) a second time, and two processes importing
    at once slow each other (train's start-up: 1.9 s alone, 3.8 s each for two at once at
    load 1.5-2; ~1.15x on a quiet machine). Use it as a context manager: on exit the process
    ends (stopped at once if the stage failed).
    """

    def __init__(self, imports: Sequence[str] = ()) -> None:
        import multiprocessing

        self._pool = multiprocessing.Pool(1, initializer=_init_side, initargs=(tuple(imports),))

    def submit(self, func: Callable[..., R], *args: Any) -> _Pending:
        return _Pending(self._pool.apply_async(func, args))

    def __enter__(self) -> SideProcess:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is None:
            self._pool.close()
        else:
            self._pool.terminate()
        self._pool.join()


class _Pending:
    """A side step's result (the future interface: ``result()``)."""

    def __init__(self, async_result: Any) -> None:
        self._async = async_result

    def result(self) -> Any:
        return self._async.get()


class TaskPool:
    """The executor of a stage: in-process (``workers=1``), a process pool (``workers`` > 1)
    or a Dask client (``dask_address``, ``tcp://host:port``).

    Use it as a context manager. ``submit(func, item)`` returns a future-like object
    (``.result()``; in-process tasks run at submission), so a stage can submit work, do
    something else while the workers run (e.g. load a model), then collect. Exceptions
    raised by a task (e.g. ``PedcliError``) propagate unchanged from ``result``, ``map``
    and ``imap``. ``submit_side`` runs a step on the ``side`` process if there is one.
    """

    def __init__(self, workers: int = 1, dask_address: str | None = None,
                 side: SideProcess | None = None) -> None:
        if workers < 1:
            raise ParameterError(f"--workers must be at least 1, found {workers}")
        self.workers = workers
        self.dask_address = dask_address
        self.side = side
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None

    @property
    def parallel(self) -> bool:
        return self.workers > 1 or self.dask_address is not None

    def __enter__(self) -> TaskPool:
        if self.dask_address:
            self._client = _dask_client(self.dask_address)
        elif self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             initializer=_init_worker)
            # a process pool starts its processes at the first task: now, so that they start
            # while the stage prepares its tasks
            self._pool.submit(int)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._client is not None:
            self._client.close()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def submit(self, func: Callable[[T], R], item: T, priority: int = 0) -> Any:
        """Start ``func(item)``; higher ``priority`` starts earlier on Dask."""
        if self._client is not None:
            return self._client.submit(func, item, pure=False, priority=priority)
        if self._pool is not None:
            return self._pool.submit(func, item)
        return _Ready(func(item))

    def submit_side(self, func: Callable[..., R], *args: Any) -> Any:
        """``func(*args)`` on the side process if the pool has one, else here and now (a
        future-like object either way)."""
        if self.side is not None:
            return self.side.submit(func, *args)
        return _Ready(func(*args))

    def as_completed(self, futures: Sequence[Any]) -> Iterator[Any]:
        """The ``futures`` of this pool as they finish (in-process ones: in their order)."""
        if self._client is None and self._pool is None:
            return iter(futures)
        return self._as_completed(list(futures))

    def map(self, func: Callable[[T], R], items: Sequence[T],
            on_done: Callable[[int], None] | None = None,
            costs: Sequence[float] | None = None) -> list[R]:
        """``func`` applied to every item; the results in the order of ``items``.

        ``on_done(i)`` is called as each task finishes (progress bars). ``costs`` (one per
        item, e.g. bytes to read) starts the costliest tasks first, which shortens the run
        when tasks differ in size; results are still in item order.
        """
        order = list(range(len(items)))
        if costs is not None:
            order.sort(key=lambda i: -costs[i])  # stable: equal costs keep item order
        if self._client is None and (self._pool is None or len(items) <= 1):
            out = []
            for i, item in enumerate(items):
                out.append(func(item))
                if on_done:
                    on_done(i)
            return out
        futures = {self.submit(func, items[i], priority=len(order) - rank): i
                   for rank, i in enumerate(order)}
        for fut in self._as_completed(list(futures)):
            if on_done:
                on_done(futures[fut])
        results: list[Any] = [None] * len(items)
        for fut, i in futures.items():
            results[i] = fut.result()
        return results

    def _as_completed(self, futures: list[Any]) -> Iterator[Any]:
        if self._client is not None:
            from dask.distributed import as_completed as dask_completed

            return iter(dask_completed(futures))
        return as_completed(futures)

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
