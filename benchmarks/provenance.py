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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def source_digest(root: Path = ROOT) -> str:
    """SHA-256 of the Rust sources, the manifest and the lock file (what the extension is built
    from), in path order; comments and formatting count, so any edit changes it."""
    h = hashlib.sha256()
    files = [*sorted((root / "rust").rglob("*.rs")), root / "Cargo.toml", root / "Cargo.lock"]
    for p in files:
        h.update(str(p.relative_to(root)).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def load() -> list[float]:
    """The 1-, 5- and 15-minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def stamp(load_before: list[float]) -> dict:
    """The provenance block of a results file: the source digest, the load before and after
    the timings, and a warning when another process shared the cores."""
    after = load()
    cpus = os.cpu_count() or 1
    busy = max(load_before[0], after[0]) > 0.5 * cpus
    return {
        "source_digest": source_digest(),
        "load_before": load_before,
        "load_after": after,
        "quiet": not busy,
    }
