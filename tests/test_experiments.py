"""Smoke tests of the paper's experiments end to end (plan → track → metrics → figures)."""

import json

import numpy as np
import pytest

from brachiation import cli
from brachiation.closedloop import Run
from brachiation.config import Scenario
from brachiation.experiments.avoidance import avoid, default_scenario
from brachiation.experiments.robustness import robustness
from brachiation.experiments.tracking import demo


def test_demo_meets_the_tracking_acceptance(tmp_path):
    m = demo(Scenario(), tmp_path, quiet=True)
    ex, ey = m["run"]["final_tip_error_m"]
    assert abs(ex) <= 5e-3 and abs(ey) <= 5e-3
    assert max(abs(m["run"]["tau_min_Nm"]), abs(m["run"]["tau_max_Nm"])) <= 5.0
    assert m["run"]["fallbacks"] == 0
    for f in ("metrics.json", "plan.npz", "run.npz", "stick.png", "tip_tracking.png", "joints.png"):
        assert (tmp_path / f).stat().st_size > 1000, f
    saved = Run.load(tmp_path / "run.npz")
    assert saved.energy == pytest.approx(m["run"]["energy_J"])
    assert json.loads((tmp_path / "metrics.json").read_text())["plan"]["T_s"] > 0.5


def test_avoidance_plan_clears_what_the_plain_plan_hits(tmp_path):
    r = avoid(default_scenario(), tmp_path, quiet=True)
    assert r["without avoidance"]["plan_min_clearance_m"] < 0.0
    assert r["with avoidance"]["plan_min_clearance_m"] >= 0.01 - 1e-6
    assert r["with avoidance"]["run_min_clearance_m"] > 0.0
    assert (tmp_path / "clearance.png").exists()


def test_robustness_mpc_recovers_and_beats_open_loop(tmp_path):
    r = robustness(Scenario(), tmp_path, quiet=True)
    rows = {row["controller"]: row for row in r["controllers"]}
    assert rows["MPC"]["contacts"] >= 1
    assert abs(rows["MPC"]["first_contact_s"] - 0.62) < 0.02
    assert rows["MPC"]["success"]  # final tip error < 2 cm
    assert rows["open loop"]["final_tip_error_mm"] > 5 * rows["MPC"]["final_tip_error_mm"]
    run = Run.load(tmp_path / "run_mpc.npz")
    speed = np.linalg.norm(run.bodies[0].velocity[-1])
    assert speed > 0.5  # the disc was knocked away
    assert (tmp_path / "robustness.csv").read_text().count("\n") == 5


def test_track_command_writes_run(tmp_path, capsys):
    assert cli.run(["track", "--controller", "tvlqr", "--out", str(tmp_path)]) == 0
    assert "final tip error" in capsys.readouterr().out
    assert Run.load(tmp_path / "run.npz").tau.shape[1] == 3


def test_animate_saved_run(tmp_path, capsys):
    from brachiation.experiments.tracking import demo as run_demo

    run_demo(Scenario(), tmp_path, quiet=True)
    gif = tmp_path / "swing.gif"
    assert cli.run(["animate", str(tmp_path / "run.npz"), "--out", str(gif), "--fps", "10"]) == 0
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames >= 10
    assert cli.run(["animate", str(tmp_path / "missing.npz")]) == cli.EXIT_BAD_INPUT
    assert "not found" in capsys.readouterr().err
