"""The parameter study runs on a dask cluster and resumes after an interruption."""

import csv
import json

import numpy as np
import pytest

from brachiation.experiments.sweep import cell_name, run_sweep, t_star


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


def test_sweep_on_cluster_and_resume(tmp_path, cluster):
    out = tmp_path / "sweep"
    r2s, dTs = (0.5,), (-0.1, 0.0)
    rows = run_sweep(r2s, dTs, out, scheduler=cluster.scheduler_address, progress=False, quiet=True)
    assert [r["dT_s"] for r in rows] == list(dTs)
    assert all(r["success"] for r in rows)
    ts = t_star(0.5)
    for r in rows:
        assert r["T_s"] == pytest.approx(ts + r["dT_s"])
        assert np.isfinite(r["energy_J"]) and r["energy_abs_J"] >= abs(r["energy_J"]) - 1e-9
        assert r["max_abs_tau_Nm"] <= 5.0 + 1e-6
    with (out / "sweep.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 2 and {"r2", "T_s", "status", "cost", "energy_J"} <= set(table[0])
    assert (out / "heatmap.png").stat().st_size > 10_000
    assert json.loads((out / "metrics.json").read_text())["cells_computed"] == 2

    # Interrupted sweep: one cell lost; re-running recomputes only that one.
    (out / "cells" / cell_name(0.5, 0.0)).unlink()
    kept = (out / "cells" / cell_name(0.5, -0.1)).read_text()
    rows2 = run_sweep(
        r2s, dTs, out, scheduler=cluster.scheduler_address, progress=False, quiet=True
    )
    assert json.loads((out / "metrics.json").read_text())["cells_computed"] == 1
    assert (out / "cells" / cell_name(0.5, -0.1)).read_text() == kept
    assert rows2[1]["energy_J"] == pytest.approx(rows[1]["energy_J"], rel=1e-6)


def test_sweep_rejects_bad_ratio(tmp_path):
    with pytest.raises(ValueError, match="r2"):
        run_sweep((1.5,), (0.0,), tmp_path, progress=False, quiet=True)


@pytest.mark.parametrize("r2", [0.2, 0.5, 0.8])
def test_t_star_is_twice_the_passive_crossing(r2):
    # Independent of the planner's event location: simulate the passive robot at 0.1 ms for
    # T*/2 and check that the tip is at the midpoint between start and target.
    from brachiation._core import Robot, simulate
    from brachiation.config import SWEEP_Q0, SWEEP_TARGET

    robot = Robot.paper_with_ratio(r2)
    half = t_star(r2) / 2
    steps = round(half / 1e-4)
    x = simulate(robot, np.r_[SWEEP_Q0, np.zeros(4)], np.zeros((steps, 3)), half / steps)
    x_mid = (robot.tip(np.array(SWEEP_Q0))[0] + SWEEP_TARGET[0]) / 2
    assert robot.tip(x[-1, :4])[0] == pytest.approx(x_mid, abs=1e-6)
