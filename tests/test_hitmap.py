"""The hit map on a reduced grid: files, counts and the recovery criterion agree."""

import csv
import json

import numpy as np

from brachiation.config import load
from brachiation.experiments.hitmap import RECOVERED_ERROR, RECOVERED_SPEED, hit_map


def test_hit_map_writes_what_it_counts(tmp_path):
    res = hit_map(
        load(None),
        tmp_path,
        controllers=("MPC", "MPC + re-planning"),
        fractions=(0.45,),
        points=(4,),
        latency=0.1,
        workers=1,
        quiet=True,
    )
    with (tmp_path / "hitmap.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["controller"] for r in rows] == ["MPC", "MPC + re-planning"]
    assert (tmp_path / "hitmap.png").stat().st_size > 10_000
    meta = json.loads((tmp_path / "metrics.json").read_text())
    assert meta["controllers"] == res["controllers"]
    for r in res["cells"]:
        ok = r["final_tip_error_mm"] < 1e3 * RECOVERED_ERROR
        ok = ok and r["final_tip_speed_m_s"] < RECOVERED_SPEED
        assert r["recovered"] == ok
    alone, replanned = res["cells"]
    assert alone["replans"] == 0 and alone["final_tip_error_mm"] > 100.0  # 0.45 m away
    assert replanned["replans"] >= 1  # the monitor fired on the hit
    for name, c in res["controllers"].items():
        assert c["hits"] == 1
        assert c["recovered"] == sum(
            r["recovered"] for r in res["cells"] if r["controller"] == name
        )
    assert np.isfinite(replanned["t_end_s"])


def test_replanning_with_measured_latencies_runs_alone(tmp_path, monkeypatch):
    # Its solve times are wall-clock latencies: the executor runs those rows alone
    # (`run_tasks(alone=)`, tested with the executor); with a fixed latency nothing is timed.
    from brachiation.experiments import hitmap

    calls = []

    def recording(fn, tasks, workers=1, scheduler=None, alone=None):
        calls.append(([t[0] for t in tasks], [alone(t) for t in tasks] if alone else None))
        return [fn(*t) for t in tasks]

    monkeypatch.setattr(hitmap, "run_tasks", recording)
    grid = dict(fractions=(0.45,), points=(4,), workers=2, quiet=True)
    res = hit_map(load(None), tmp_path, controllers=("MPC + re-planning", "MPC"), **grid)
    assert calls == [(["MPC + re-planning", "MPC"], [True, False])]
    assert [r["controller"] for r in res["cells"]] == ["MPC + re-planning", "MPC"]
    hit_map(load(None), tmp_path, controllers=("MPC + re-planning",), latency=0.1, **grid)
    assert calls[-1] == (["MPC + re-planning"], None)
