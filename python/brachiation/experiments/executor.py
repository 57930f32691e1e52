"""One executor for every study that fans out (the sweep, the Monte-Carlo study, the hit map):
a local pool of worker processes by default, a Dask cluster when a scheduler address is given —
the same code path, results in submission order."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from brachiation.errors import ParameterError
from brachiation.validate import count


def run_tasks(
    fn: Callable,
    tasks: Sequence[tuple],
    *,
    workers: int = 2,
    scheduler: str | None = None,
    on_result: Callable[[int, object], None] | None = None,
) -> list:
    """``[fn(*t) for t in tasks]``, computed by ``workers`` local processes (``workers=1``: in
    this process, no pool) or by the Dask cluster at ``scheduler`` (e.g.
    ``"tcp://10.0.0.5:8786"``). ``fn`` must be importable by the workers (a module-level
    function). ``on_result(i, result)``, when given, is called in this process as each task
    finishes (in completion order; the sweep stores its cells there, so that an interrupted
    study keeps what is done). A task that raises re-raises here, with its own message, once."""
    workers = count(workers, "workers", 1)
    tasks = [tuple(t) for t in tasks]
    results: list = [None] * len(tasks)

    def done(i, value):
        results[i] = value
        if on_result is not None:
            on_result(i, value)

    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler:
            raise ParameterError(f"`scheduler` must be an address string, got {scheduler!r}")
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        with Client(scheduler) as client:
            futures = [client.submit(fn, *t, pure=False) for t in tasks]
            index = {f.key: i for i, f in enumerate(futures)}
            try:
                for fut in dask_completed(futures):
                    done(index[fut.key], fut.result())
            finally:
                client.cancel(futures)
        return results
    if workers == 1 or len(tasks) <= 1:
        for i, t in enumerate(tasks):
            done(i, fn(*t))
        return results
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
        futures = {pool.submit(fn, *t): i for i, t in enumerate(tasks)}
        try:
            for fut in as_completed(futures):
                done(futures[fut], fut.result())
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return results
