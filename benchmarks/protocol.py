"""The robustness protocol of the double-pendulum benchmark on the paper's swing
(:mod:`brachiation.experiments.protocol`): every category, every controller, the default
levels and seeds, with the delay compensation; then the delay and torque-response categories
again without it, to measure what the compensation changes. Writes
``benchmarks/results/protocol.json`` (the README's and the results page's score tables are
generated from it) and ``docs/figures/protocol.png``.

Run: ``python benchmarks/protocol.py [--seeds 4] [--workers 1]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def main(argv=None) -> None:
    from brachiation.config import Scenario
    from brachiation.experiments.common import write_json
    from brachiation.experiments.protocol import SEEDS, robustness_protocol

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=SEEDS, help=f"seeds per level ({SEEDS})")
    # One worker: the re-planning row's solves run on the wall clock, and two at once slowed
    # each other (MPC + re-planning scored 92 % with 2 workers, 95 % with 1, on this tree).
    ap.add_argument("--workers", type=int, default=1, help="worker processes (1)")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    a = ap.parse_args(argv)
    machine = {
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()),
    }
    sc = Scenario()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        full = robustness_protocol(sc, Path(tmp) / "on", seeds=a.seeds, workers=a.workers)
        shutil.copyfile(
            Path(tmp) / "on" / "protocol.png", ROOT / "docs" / "figures" / "protocol.png"
        )
        off = robustness_protocol(
            sc,
            Path(tmp) / "off",
            seeds=a.seeds,
            workers=a.workers,
            categories=("delay", "torque response"),
            compensate=False,
        )
        wall = time.perf_counter() - t0
    result = full | {"without_compensation": off["scores"], "machine": machine, "wall_time_s": wall}
    write_json(a.out / "protocol.json", result)
    print(f"wrote {a.out / 'protocol.json'} ({wall:.0f} s)")


if __name__ == "__main__":
    main()
