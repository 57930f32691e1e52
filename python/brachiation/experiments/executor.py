"""One executor for every study that fans out (the hit map; the sweep and the Monte-Carlo study
can share it): a local pool of worker processes by default, a Dask cluster when a scheduler
address is given — the same code path, results in submission order."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

from brachiation.errors import ParameterError
from brachiation.validate import count


def run_tasks(
    fn: Callable, tasks: Sequence[tuple], *, workers: int = 2, scheduler: str | None = None
) -> list:
    """``[fn(*t) for t in tasks]``, computed by ``workers`` local processes (``workers=1``: in
    this process, no pool) or by the Dask cluster at ``scheduler`` (e.g.
    ``"tcp://10.0.0.5:8786"``). ``fn`` must be importable by the workers (a module-level
    function). A task that raises re-raises here, with its own message, once."""
    workers = count(workers, "workers", 1)
    tasks = [tuple(t) for t in tasks]
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler:
            raise ParameterError(f"`scheduler` must be an address string, got {scheduler!r}")
        from dask.distributed import Client

        with Client(scheduler) as client:
            futures = [client.submit(fn, *t, pure=False) for t in tasks]
            return client.gather(futures)
    if workers == 1 or len(tasks) <= 1:
        return [fn(*t) for t in tasks]
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
        futures = [pool.submit(fn, *t) for t in tasks]
        return [f.result() for f in futures]
