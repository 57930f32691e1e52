"""The paper's experiments as the README and the docs report them: runs ``demo``, ``avoid``,
``robustness`` (the elbow and the tip hit point), ``ladder`` and (with ``--sweep``) the 5 × 5
sweep, and writes their metrics to ``benchmarks/results/experiments.json`` (and ``sweep.json``),
the one copy both the README's tables (``benchmarks/readme_tables.py``) and the docs' results
page are generated from; the sweep's heat maps and T* figure are copied to ``docs/figures``.

Run: ``python benchmarks/experiments.py [--sweep] [--workers 2] [--sweep-runs 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def machine() -> dict:
    return {
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "load_average": list(os.getloadavg()),
    }


def experiments(out: Path) -> dict:
    from brachiation.config import Scenario
    from brachiation.experiments.avoidance import avoid, default_scenario
    from brachiation.experiments.robustness import robustness
    from brachiation.experiments.tracking import demo
    from brachiation.experiments.traversal import ladder_experiment

    sc = Scenario()
    bars = [(0.8, 0.0), (1.55, 0.05), (2.3, -0.05)]
    return {
        "demo": demo(sc, out / "demo", quiet=True),
        "avoid": avoid(default_scenario(), out / "avoid", quiet=True),
        "robustness": robustness(sc, out / "robustness", quiet=True),
        "robustness_tip": robustness(sc, out / "robustness_tip", point=4, quiet=True),
        "ladder": ladder_experiment(
            sc.robot, bars, list(sc.q0), out / "ladder", quiet=True, method=sc.method
        )
        | {"bars": bars},
    }


def sweep(out: Path, workers: int, runs: int = 3) -> dict:
    """The sweep ``runs`` times from scratch (its wall time varies from run to run); the
    results of the last, every run's wall time."""
    from brachiation.experiments.sweep import run_sweep

    walls = []
    for i in range(runs):
        folder = out / f"sweep{i}"
        rows = run_sweep(out=folder, workers=workers, progress=False, quiet=True)
        walls.append(json.loads((folder / "metrics.json").read_text())["wall_time_s"])
    shutil.copytree(folder, out / "sweep")
    metrics = json.loads((out / "sweep" / "metrics.json").read_text())
    metrics["wall_times_s"] = walls
    for name in ("heatmap.png", "heatmap_abs.png", "t_star.png"):  # the README's figures
        shutil.copyfile(out / "sweep" / name, ROOT / "docs" / "figures" / name)
    keep = ("r2", "dT_s", "T_star_s", "T_s", "success", "cost", "energy_J", "energy_abs_J")
    return {"cells": [{k: r[k] for k in keep} for r in rows], **metrics}


def main(argv=None) -> None:
    from brachiation.experiments.common import write_json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", action="store_true", help="also run the 5 × 5 sweep")
    ap.add_argument("--workers", type=int, default=2, help="sweep worker processes (2)")
    ap.add_argument("--sweep-runs", type=int, default=3, help="sweep repetitions (3)")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = experiments(Path(tmp)) | {"machine": machine()}
        result["wall_time_s"] = time.perf_counter() - t0
        write_json(a.out / "experiments.json", result)
        print(f"wrote {a.out / 'experiments.json'} ({result['wall_time_s']:.0f} s)")
        if a.sweep:
            before = machine()  # the load before the sweep, not its own
            s = sweep(Path(tmp), a.workers, a.sweep_runs) | {"machine": before}
            write_json(a.out / "sweep.json", s)
            walls = ", ".join(f"{w:.1f}" for w in s["wall_times_s"])
            print(f"wrote {a.out / 'sweep.json'} (sweep {walls} s)")


if __name__ == "__main__":
    main()
