"""One executor for every study that fans out (the sweep, the Monte-Carlo study, the hit map):
a local pool of worker processes by default, a Dask cluster when a scheduler address is given —
the same code path, results in submission order."""

from __future__ import annotations

import heapq
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor
from concurrent.futures import wait as wait_local

from brachiation.errors import ParameterError
from brachiation.validate import count

# Each local worker is a process with its own CasADi and NumPy (~150 MB): more than this many
# per CPU only queue on the cores and fill the memory. A Dask cluster sizes itself.
WORKERS_PER_CPU = 4


def max_workers() -> int:
    """The most local worker processes a pool may start on this machine."""
    return WORKERS_PER_CPU * (os.cpu_count() or 1)


def run_tasks(
    fn: Callable,
    tasks: Sequence[tuple],
    *,
    workers: int = 2,
    scheduler: str | None = None,
    on_result: Callable[[int, object], None] | None = None,
    then: Callable[[int, object], Iterable[tuple]] | None = None,
    priority: Callable[[tuple], float] | None = None,
    alone: Callable[[tuple], bool] | None = None,
    total: int | None = None,
) -> list:
    """``[fn(*t) for t in tasks]``, computed by ``workers`` local processes (``workers=1``: in
    this process, no pool) or by the Dask cluster at ``scheduler`` (e.g.
    ``"tcp://10.0.0.5:8786"``). ``fn`` must be importable by the workers (a module-level
    function). ``on_result(i, result)``, when given, is called in this process as each task
    finishes (in completion order; the sweep stores its cells there, so that an interrupted
    study keeps what is done). A task that raises re-raises here, with its own message, once.

    ``then(i, result)``, when given, returns the tasks that task ``i`` unblocks (called after
    ``on_result``); they join the same pool at once, so a study whose tasks depend on others
    (the sweep's warm-start chains) runs as one dependency graph, without a barrier between
    rounds. Their results follow the initial tasks' in the returned list, in the order they
    were added. ``priority(task)`` orders the ready tasks (highest first) when more are ready
    than workers are free (on a cluster it is Dask's task priority), so that long chains start
    first and the workers stay busy to the end.

    ``alone(task)``, when given, marks the tasks that time themselves on the wall clock (the
    re-planning rows with measured latencies): locally they run one at a time in this process,
    after every other task is done, so that no second worker shares the cores with them. On a
    cluster they run like the rest (each on a worker of its own). Not with ``then``.

    A local pool starts at most as many processes as there are tasks (with ``then``: as
    ``total``, the tasks of the whole graph, when given); more than ``max_workers()``
    (``WORKERS_PER_CPU`` per CPU) are refused before any process starts."""
    workers = count(workers, "workers", 1)
    if scheduler is None and workers > max_workers():
        raise ParameterError(
            f"`workers` = {workers} local processes is more than {WORKERS_PER_CPU} per CPU "
            f"({max_workers()} on this machine's {os.cpu_count() or 1} CPUs); lower it, or give a "
            "Dask scheduler address to use a cluster"
        )
    if total is not None:
        total = count(total, "total", 0)
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise ParameterError(f"`scheduler` must be an address string, got {scheduler!r}")
    if alone is not None and scheduler is None:
        if then is not None:
            raise ParameterError("`alone` does not go with `then`")
        return _run_alone_last(fn, [tuple(t) for t in tasks], alone, workers, on_result, priority)
    queue: list[tuple[float, int]] = []  # heap of (−priority, index)
    every: list[tuple] = []
    results: list = []

    def add(t):
        t = tuple(t)
        heapq.heappush(queue, (-float(priority(t)) if priority else 0.0, len(every)))
        every.append(t)
        results.append(None)

    def done(i, value):
        results[i] = value
        if on_result is not None:
            on_result(i, value)
        if then is not None:
            for t in then(i, value):
                add(t)

    for t in tasks:
        add(t)
    if scheduler is None and (workers == 1 or (len(every) <= 1 and then is None)):
        while queue:
            i = heapq.heappop(queue)[1]
            done(i, fn(*every[i]))
        return results
    if scheduler is not None:
        # local: dask.distributed takes about 1 s to import and only a cluster run needs it
        from dask.distributed import Client
        from dask.distributed import wait as wait_dask

        with Client(scheduler) as client:

            def submit(i, prio):
                return client.submit(fn, *every[i], pure=False, priority=round(1000 * prio))

            _drain(queue, submit, lambda fs: wait_dask(fs, return_when="FIRST_COMPLETED"), done)
        return results
    work = len(every) if then is None else (total if total is not None else workers)
    size = max(1, min(workers, work))
    with ProcessPoolExecutor(max_workers=size) as pool:
        _drain(
            queue,
            lambda i, _prio: pool.submit(fn, *every[i]),
            lambda fs: wait_local(fs, return_when=FIRST_COMPLETED),
            done,
            limit=size,
        )
    return results


def _run_alone_last(fn, tasks, alone, workers, on_result, priority) -> list:
    """:func:`run_tasks` locally, the tasks marked by ``alone`` one at a time after the rest."""
    solo = [i for i, t in enumerate(tasks) if alone(t)]
    shared = [i for i in range(len(tasks)) if i not in set(solo)]
    results: list = [None] * len(tasks)

    def relay(k, value):
        if on_result is not None:
            on_result(shared[k], value)

    got = run_tasks(
        fn, [tasks[i] for i in shared], workers=workers, on_result=relay, priority=priority
    )
    for i, value in zip(shared, got, strict=True):
        results[i] = value
    for i in solo:
        results[i] = fn(*tasks[i])
        if on_result is not None:
            on_result(i, results[i])
    return results


def _drain(queue, submit, wait, done, limit=None) -> None:
    """Submits ready tasks (at most ``limit`` in flight; ``None``: all) highest priority first,
    hands each finished one to ``done`` and repeats until nothing is ready or running."""
    running: dict = {}
    try:
        while queue or running:
            while queue and (limit is None or len(running) < limit):
                neg, i = heapq.heappop(queue)
                running[submit(i, -neg)] = i
            finished, _ = wait(list(running))
            for fut in finished:
                done(running.pop(fut), fut.result())
    except BaseException:
        for fut in running:
            fut.cancel()
        raise
