"""The robustness protocol (the double-pendulum benchmark's categories on the swing): a
reduced protocol pins the controllers' ordering and what the delay compensation changes; the
Wilson intervals are the textbook ones; the command line runs it."""

import json
import subprocess
import sys

import numpy as np
import pytest

import brachiation as br
from brachiation.config import Scenario
from brachiation.experiments.protocol import (
    CATEGORIES,
    LEVELS,
    perturbation,
    robustness_protocol,
    wilson,
)


def test_wilson_intervals_are_the_textbook_ones():
    lo, hi = wilson(23, 24)
    assert (round(100 * lo), round(100 * hi)) == (80, 99)  # 23 of 24 is 80–99 %
    assert wilson(99, 100)[0] > 0.94 > wilson(95, 100)[0]  # ≥ 95 % needs about 99 of 100
    assert wilson(0, 10)[0] == 0.0 and np.isnan(wilson(0, 0)[0])


def test_every_category_perturbs_what_it_names():
    robot = br.Robot.paper()
    plan = br.plan(robot, [-2.35, 0.0, -1.55, 0.0], (0.8, 0.0), method="paper")
    rng = np.random.default_rng(0)
    for cat in CATEGORIES:
        for level in LEVELS[cat]:
            kw = perturbation(cat, level, robot, plan, rng)
            if cat == "model":
                kind, v = level
                plant = kw["plant"]
                if kind == "scale":
                    d, p = robot.to_dict(), plant.to_dict()
                    changed = [
                        k for k in ("masses", "coms", "inertias") if not np.allclose(d[k], p[k])
                    ]
                    assert len(changed) == 1  # one parameter at a time
                else:
                    np.testing.assert_allclose(getattr(plant, kind), v)
            elif cat == "pushes" and level > 0:
                assert sorted(p.joint for p in kw["pulses"]) == list(range(robot.n))
                assert all(abs(p.torque) == level for p in kw["pulses"])


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("protocol")
    result = robustness_protocol(
        Scenario(),
        out,
        controllers=("MPC", "TVLQR", "PD + feedforward"),
        categories=("model", "pushes", "delay"),
        levels={
            "model": (("damping", 0.05), ("friction", 0.05)),
            "pushes": (4.0, 8.0),
            "delay": (0.02,),
        },
        seeds=2,
        workers=1,
        quiet=True,
    )
    return out, result


def test_a_reduced_protocol_orders_the_controllers(reduced):
    out, result = reduced
    s = result["scores"]
    assert s["MPC"]["score"] > s["PD + feedforward"]["score"]
    assert s["TVLQR"]["score"] > s["PD + feedforward"]["score"]
    # Unmodelled damping or friction defeats the PD + feed-forward baseline, not the MPC.
    assert s["MPC"]["categories"]["model"]["success"] == 1.0
    assert s["PD + feedforward"]["categories"]["model"]["success"] < 0.5
    for ctrl in s.values():
        lo, hi = ctrl["wilson95"]
        assert lo <= ctrl["caught"] / ctrl["runs"] <= hi
    stored = json.loads((out / "protocol.json").read_text())
    assert stored["scores"]["MPC"]["runs"] == 2 * 2 + 2 * 2 + 1 * 2
    assert (out / "protocol.png").stat().st_size > 0
    assert len((out / "protocol.csv").read_text().splitlines()) == 1 + 3 * 10


def test_the_delay_compensation_is_what_catches_the_bar_at_20_ms(reduced, tmp_path):
    _, result = reduced
    assert result["scores"]["MPC"]["categories"]["delay"]["success"] == 1.0
    blind = robustness_protocol(
        Scenario(),
        tmp_path,
        controllers=("MPC",),
        categories=("delay",),
        levels={"delay": (0.02,)},
        seeds=2,
        compensate=False,
        workers=1,
        quiet=True,
    )
    assert blind["scores"]["MPC"]["categories"]["delay"]["success"] == 0.0


def test_bad_protocol_arguments_are_refused(tmp_path):
    with pytest.raises(br.ParameterError, match="unknown category"):
        robustness_protocol(Scenario(), tmp_path, categories=("wind",), quiet=True)
    with pytest.raises(br.ParameterError, match="unknown controller"):
        robustness_protocol(Scenario(), tmp_path, controllers=("LQR",), quiet=True)


def test_the_command_line_runs_the_protocol_and_refuses_what_it_does_not_take(tmp_path):
    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "brachiation", "robustness", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )

    ok = cli("--protocol", "--seeds", "1", "--out", "p")
    assert ok.returncode == 0, ok.stderr
    scores = json.loads((tmp_path / "p" / "protocol.json").read_text())["scores"]
    assert set(scores) == {"MPC", "MPC + re-planning", "TVLQR", "PD + feedforward"}
    assert all(s["runs"] == sum(len(v) for v in LEVELS.values()) for s in scores.values())
    bad = cli("--protocol", "--t-hit", "0.5", "--out", "x")
    assert bad.returncode == 2 and "--t-hit is not taken" in bad.stderr
    bad = cli("--protocol", "--map", "--out", "x")
    assert bad.returncode == 2 and "two different studies" in bad.stderr
