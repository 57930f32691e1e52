"""The parameter study runs on a dask cluster and resumes after an interruption."""

import csv
import json
import math
import re
import shutil

import numpy as np
import pytest

from brachiation.errors import ParameterError
from brachiation.experiments.sweep import LOCK, cell_name, run_sweep, t_star


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    # The dashboard on a free port: None means distributed's default 8787, and when another
    # process holds that, its "Port 8787 is already in use" warning is an error here.
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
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
        assert np.isfinite(r["energy_J"])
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
    with pytest.raises(ValueError, match=r"r2 must lie in \(0, 1\), got 1\.5"):
        run_sweep((1.5,), (0.0,), tmp_path, progress=False, quiet=True)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A finished one-r2 sweep (dT = 0, 0.1 s) to resume in different ways."""
    out = tmp_path_factory.mktemp("small") / "sweep"
    rows = run_sweep((0.5,), (0.0, 0.1), out, workers=1, progress=False, quiet=True)
    return out, rows


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"method": "trapezoidal"}, "method = 'paper'; this one has method = 'trapezoidal'"),
        ({"dt": 0.02}, "dt_s = 0.01; this one has dt_s = 0.02"),
        ({"warm": False}, "warm_start = True; this one has warm_start = False"),
    ],
)
def test_resume_with_other_settings_is_refused_naming_them(small, change, named):
    out, _ = small
    with pytest.raises(ParameterError, match=re.escape(named)):
        run_sweep((0.5,), (0.0, 0.1), out, workers=1, progress=False, quiet=True, **change)


def test_resume_refuses_cells_of_unknown_settings(small, tmp_path):
    out, _ = small
    copy = tmp_path / "old"
    shutil.copytree(out, copy)
    (copy / "settings.json").unlink()
    with pytest.raises(ParameterError, match=r"without settings\.json .* resume refused"):
        run_sweep((0.5,), (0.0, 0.1), copy, workers=1, progress=False, quiet=True)


def test_unreadable_cell_is_named_set_aside_and_recomputed(small, tmp_path, capsys):
    out, rows = small
    copy = tmp_path / "cut"
    shutil.copytree(out, copy)
    cell = copy / "cells" / cell_name(0.5, 0.1)
    cell.write_bytes(cell.read_bytes()[:8193])  # a write cut off
    again = run_sweep((0.5,), (0.0, 0.1), copy, workers=1, progress=False)
    said = capsys.readouterr().out
    assert f"{cell} is unreadable" in said and "recomputing it" in said
    assert (copy / "cells" / (cell.name + ".unreadable")).exists()
    assert json.loads((copy / "metrics.json").read_text())["cells_computed"] == 1
    assert again[1]["cost"] == pytest.approx(rows[1]["cost"], rel=1e-9)


def test_two_sweeps_on_one_folder_are_refused(small, tmp_path):
    import os
    import subprocess
    import sys

    out, _ = small
    copy = tmp_path / "busy"
    shutil.copytree(out, copy)
    # The owner holds the lock (the kernel's flock) as a running sweep does.
    hold = (
        "import sys, time; from brachiation import io\n"
        f"with io.exclusive({str(copy / LOCK)!r}, 'sweep'):\n"
        "    print('held', flush=True); time.sleep(60)"
    )
    owner = subprocess.Popen([sys.executable, "-c", hold], stdout=subprocess.PIPE, text=True)
    try:
        assert owner.stdout.readline().strip() == "held"
        with pytest.raises(ParameterError, match=rf"another sweep \(process {owner.pid}\)"):
            run_sweep((0.5,), (0.0, 0.1), copy, workers=1, progress=False, quiet=True)
    finally:
        owner.kill()
        owner.wait()
        owner.stdout.close()
    # A lock file whose owner is gone (killed: it is still there, with its pid) is stale:
    # taken over, and released at the end.
    assert (copy / LOCK).read_text() == str(owner.pid)
    run_sweep((0.5,), (0.0, 0.1), copy, workers=1, progress=False, quiet=True)
    assert not (copy / LOCK).exists() and os.getpid() > 0


def test_warm_started_cells_are_no_worse_than_cold(tmp_path):
    grid = ((0.35, 0.65), (0.0, 0.25))
    warm = run_sweep(*grid, tmp_path / "warm", workers=2, progress=False, quiet=True)
    cold = run_sweep(*grid, tmp_path / "cold", workers=2, warm=False, quiet=True, progress=False)
    for w, c in zip(warm, cold, strict=True):
        assert (w["r2"], w["dT_s"]) == (c["r2"], c["dT_s"])
        assert w["success"] >= c["success"]
        if c["success"]:
            assert w["cost"] <= c["cost"] * (1 + 1e-6)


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


def test_run_tasks_streams_results_on_every_backend(cluster):
    from brachiation.experiments.executor import run_tasks

    tasks = [(float(i),) for i in range(5)]
    for kw in ({"workers": 1}, {"workers": 2}, {"scheduler": cluster.scheduler_address}):
        seen = []
        out = run_tasks(math.sqrt, tasks, on_result=lambda i, v, s=seen: s.append(i), **kw)
        assert out == [math.sqrt(i) for i in range(5)] and sorted(seen) == list(range(5)), kw
    with pytest.raises(ParameterError, match="`workers` must be ≥ 1, got 0"):
        run_tasks(math.sqrt, tasks, workers=0)
    with pytest.raises(ValueError, match="math domain error"):
        run_tasks(math.sqrt, [(-1.0,), (1.0,)], workers=2)


def test_run_tasks_runs_a_dependency_graph_on_every_backend(cluster):
    # Each finished task unblocks its successor (as a sweep cell unblocks the next one out):
    # two chains 1 → 2 → 4 and 3 → 9 → 81, one graph on every backend, no barrier.
    from brachiation.experiments.executor import run_tasks

    def then(_i, value):
        return [(value * value,)] if value < 50 else []

    for kw in ({"workers": 1}, {"workers": 2}, {"scheduler": cluster.scheduler_address}):
        out = run_tasks(abs, [(1,), (-3,)], then=lambda i, v: then(i, v) if v > 1 else [], **kw)
        assert out == [1, 3, 9, 81], kw
        out = run_tasks(abs, [(2,), (3,)], then=then, **kw)
        assert sorted(out) == [2, 3, 4, 9, 16, 81, 256], kw
    # With one worker the ready tasks run highest priority first.
    order = []
    run_tasks(
        abs,
        [(1,), (5,), (3,)],
        workers=1,
        priority=lambda t: t[0],
        on_result=lambda i, v: order.append(v),
    )
    assert order == [5, 3, 1]


def _timed(x):
    """(x, pid, start, end): where and when a task ran (module level: picklable)."""
    import os
    import time

    start = time.perf_counter()
    time.sleep(0.05)
    return x, os.getpid(), start, time.perf_counter()


def test_run_tasks_runs_tasks_marked_alone_one_at_a_time_after_the_rest():
    # The re-planning rows of the hit map and the Monte-Carlo time their solves on the wall
    # clock: locally no other task may run beside them.
    import os

    from brachiation.experiments.executor import run_tasks

    tasks = [("a",), ("alone 1",), ("b",), ("c",), ("alone 2",)]
    seen = []
    out = run_tasks(
        _timed,
        tasks,
        workers=2,
        alone=lambda t: t[0].startswith("alone"),
        on_result=lambda i, v: seen.append(i),
    )
    assert [o[0] for o in out] == [t[0] for t in tasks]  # submission order
    assert sorted(seen) == list(range(5))
    shared = [o for o in out if not o[0].startswith("alone")]
    solo = [o for o in out if o[0].startswith("alone")]
    assert all(o[1] != os.getpid() for o in shared)  # the pool ran these
    assert all(o[1] == os.getpid() for o in solo)  # this process, one at a time
    assert min(o[2] for o in solo) >= max(o[3] for o in shared)
    assert solo[1][2] >= solo[0][3]
    with pytest.raises(ParameterError, match="`alone` does not go with `then`"):
        run_tasks(_timed, tasks, alone=lambda t: True, then=lambda i, v: [])


def test_sweep_cells_wait_only_for_their_seed():
    from brachiation.experiments.sweep import _blocked, _waiting_behind

    dTs = (-0.5, -0.25, 0.0, 0.25, 0.5)
    stored = {(0.5, d): None for d in dTs}
    assert not _blocked((0.5, 0.0), dTs, stored, warm=True)  # the anchor starts cold
    assert _blocked((0.5, 0.25), dTs, stored, warm=True)
    assert not _blocked((0.5, 0.5), dTs, stored, warm=False)
    stored[(0.5, 0.0)] = {"success": True}
    assert not _blocked((0.5, 0.25), dTs, stored, warm=True)
    assert not _blocked((0.5, -0.25), dTs, stored, warm=True)
    assert _blocked((0.5, 0.5), dTs, stored, warm=True)
    assert _waiting_behind(0.0, dTs, warm=True) == list(dTs)
    assert _waiting_behind(0.25, dTs, warm=True) == [0.25, 0.5]
    assert _waiting_behind(-0.25, dTs, warm=True) == [-0.5, -0.25]
    assert _waiting_behind(0.25, dTs, warm=False) == [0.25]
