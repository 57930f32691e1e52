"""What a benchmark measured: the sources of the build it timed and the machine's load.

``benchmarks/results/dynamics.json`` once held binding timings of a build made two minutes
before the float64 fast path of the array conversion landed (3.4 µs per ``forward_dynamics``
call where the code it stood beside took 1.4 µs): nothing in the file said which code it timed.
Each results file written with :func:`stamp` names the digest of the sources the compiled core
is built from, and the load around the run; a test compares the digest with the tree's.
"""

from __future__ import annotations

import hashlib
import os
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def source_digest(root: Path = ROOT) -> str:
    """SHA-256 of the Rust sources, the manifest and the lock file (what the extension is built
    from: not the integration tests and benches of ``rust/tests`` and ``rust/benches``), in path
    order; comments and formatting count, so any edit changes it."""
    h = hashlib.sha256()
    skip = {"tests", "benches"}
    sources = [
        p for p in sorted((root / "rust").rglob("*.rs")) if p.relative_to(root).parts[1] not in skip
    ]
    files = [*sources, root / "Cargo.toml", root / "Cargo.lock"]
    for p in files:
        h.update(str(p.relative_to(root)).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def load() -> list[float]:
    """The 1-, 5- and 15-minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def speed_probe() -> float:
    """ms of a fixed pure-Python loop (median of 7): the host's speed at the time of a run.
    A VM's speed wanders (on this machine kind the same binary's timings doubled for minutes
    with an idle load average), so results are comparable across runs only relative to it."""
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        sum(i * i for i in range(200_000))
        times.append(time.perf_counter() - t0)
    return round(1e3 * statistics.median(times), 2)


def stamp(load_before: list[float], probe_before: float) -> dict:
    """The provenance block of a results file: the source digest, the load and the
    :func:`speed_probe` before and after the timings, and whether they ran on a quiet machine:
    the 1-minute load (which counts this process, ~1) at most 1.5 before and after, i.e. other
    processes took at most half a core."""
    after = load()
    busy = max(load_before[0], after[0]) > 1.5
    return {
        "source_digest": source_digest(),
        "load_before": load_before,
        "load_after": after,
        "quiet": not busy,
        "speed_probe_ms": [probe_before, speed_probe()],
    }
