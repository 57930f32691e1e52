"""Every command of the CLI run once on small inputs, checking what it writes; flags that must
reach their code do; exit statuses 2 (bad input), 3 (solver failure) and 4 (missed the bar)."""

import json
import shutil

import numpy as np
import pytest

import brachiation as br
from brachiation import cli
from brachiation.closedloop import Run


def _json(path):
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert cli.run(["demo", "--out", str(out)]) == 0
    return out


def test_demo_writes_plan_run_and_figures(demo_out):
    for f in ("metrics.json", "plan.npz", "run.npz", "stick.png", "tip_tracking.png", "joints.png"):
        assert (demo_out / f).stat().st_size > 1000, f
    m = _json(demo_out / "metrics.json")
    assert Run.load(demo_out / "run.npz").energy == m["run"]["energy_J"]
    assert m["run"]["status"] == "ok" and m["plan"]["knots"] == 106


def test_demo_reproduces_the_readme_numbers(demo_out):
    # benchmarks/results/experiments.json is what the README's tracking table is made from
    # (README: MPC final tip error 0.07 mm; plan E −0.075 J, E_abs 2.207 J; the demo run
    # measured E 0.248 J, E_abs 1.860 J). The run is deterministic; the tolerances are for
    # rounding.
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    want = json.loads((root / "benchmarks" / "results" / "experiments.json").read_text())["demo"]
    got = _json(demo_out / "metrics.json")
    np.testing.assert_allclose(
        got["run"]["final_tip_error_m"], want["run"]["final_tip_error_m"], atol=2e-5
    )
    assert np.hypot(*got["run"]["final_tip_error_m"]) < 2e-4  # the README's 0.11 mm
    for part, tol in (("plan", 1e-3), ("run", 3e-3)):
        for k in ("energy_J", "energy_abs_J"):
            assert got[part][k] == pytest.approx(want[part][k], abs=tol), (part, k)
    assert got["plan"]["cost"] == pytest.approx(want["plan"]["cost"], rel=1e-6)


def test_track_a_saved_plan_with_noise_delay_and_seed(demo_out, tmp_path):
    argv = ["track", "--plan", str(demo_out / "plan.npz"), "--noise", "0.002", "--delay", "2"]
    assert cli.run([*argv, "--seed", "7", "--out", str(tmp_path)]) == 0
    run = Run.load(tmp_path / "run.npz")
    plan = br.Plan.load(demo_out / "plan.npz")
    same = br.track(plan.robot, plan, noise=0.002, delay=2, seed=7)
    np.testing.assert_array_equal(run.tau, same.tau)
    other = br.track(plan.robot, plan, noise=0.002, delay=2, seed=8)
    assert not np.array_equal(run.tau, other.tau)  # the seed reaches the noise
    assert _json(tmp_path / "metrics.json")["status"] == "ok"


def test_track_with_the_nmpc_runs_to_its_own_swing_end(demo_out, tmp_path):
    argv = ["track", "--plan", str(demo_out / "plan.npz"), "--controller", "nmpc"]
    assert cli.run([*argv, "--out", str(tmp_path)]) == 0
    run, plan = Run.load(tmp_path / "run.npz"), br.Plan.load(demo_out / "plan.npz")
    assert _json(tmp_path / "metrics.json")["status"] == "ok"
    assert run.t[-1] > plan.T  # the NMPC's free swing time, not the plan's


def test_track_that_misses_the_bar_exits_4(demo_out, tmp_path, capsys):
    argv = ["track", "--plan", str(demo_out / "plan.npz"), "--controller", "open-loop"]
    assert cli.run([*argv, "--out", str(tmp_path)]) == cli.EXIT_MISSED == 4
    err = capsys.readouterr().err
    assert err.startswith("brachiation: track: missed the bar: the tip is ")
    assert "missed the bar" in Run.load(tmp_path / "run.npz").status  # still written


def test_animate_to_gif_and_a_damaged_run(demo_out, tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "swing.gif"
    assert cli.run(["animate", str(demo_out / "run.npz"), "--out", str(gif), "--fps", "10"]) == 0
    with Image.open(gif) as im:
        assert im.n_frames >= 10
    assert cli.run(["animate", str(tmp_path / "missing.npz")]) == cli.EXIT_BAD_INPUT
    assert "not found" in capsys.readouterr().err


def test_animate_to_mp4(demo_out, tmp_path):
    assert shutil.which("ffmpeg"), "ffmpeg is installed by .ci/run"
    mp4 = tmp_path / "swing.mp4"
    assert cli.run(["animate", str(demo_out / "run.npz"), "--out", str(mp4), "--fps", "5"]) == 0
    head = mp4.read_bytes()[:64]
    assert b"ftyp" in head and mp4.stat().st_size > 5000


def test_plan_uses_the_config_margin(tmp_path):
    # A disc above the bar, out of the swing's way: the plan keeps the config's margin from it
    # and records it (a margin that never reached the planner would be the default 0.01 m).
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nmargin = 0.05\nobstacles = [[0.0, 0.6, 0.1]]\n")
    assert cli.run(["plan", "--config", str(cfg), "--out", str(tmp_path)]) == 0
    plan = br.Plan.load(tmp_path / "plan.npz")
    assert plan.margin == 0.05 and _json(tmp_path / "metrics.json")["status"]
    fine = plan.resample(0.001)
    assert np.min(plan.robot.clearance(fine.q, list(plan.obstacles))) >= 0.05 - 1e-6


def test_avoid_keeps_an_explicit_target_equal_to_the_default(tmp_path, monkeypatch):
    from brachiation.experiments import avoidance

    seen = {}
    monkeypatch.setattr(avoidance, "avoid", lambda sc, out: seen.setdefault("sc", sc))
    assert cli.run(["avoid", "--target", "0.8", "0", "--out", str(tmp_path)]) == 0
    assert seen["sc"].target == (0.8, 0.0) and len(seen["sc"].obstacles) == 1
    seen.clear()
    assert cli.run(["avoid", "--out", str(tmp_path)]) == 0
    assert seen["sc"].target == (0.5, 0.0)


def test_robustness_hit_point_reaches_the_experiment(tmp_path):
    # The README's limit: a disc on the tip's path (--hit-point 4) is not recovered from.
    assert cli.run(["robustness", "--hit-point", "4", "--out", str(tmp_path)]) == 0
    m = _json(tmp_path / "metrics.json")
    assert m["point"] == 4
    err = {r["controller"]: r["final_tip_error_mm"] for r in m["controllers"]}
    assert err["MPC"] == pytest.approx(177, abs=10)
    assert err["TVLQR"] == pytest.approx(479, abs=25)
    assert (tmp_path / "robustness.csv").read_text().count("\n") == 1 + len(m["controllers"])
    assert (tmp_path / "run_mpc.npz").exists() and (tmp_path / "tip_error.png").exists()


def test_sweep_command_on_a_small_grid(tmp_path, capsys):
    argv = ["sweep", "--r2", "0.5", "--dT", "0", "0.1", "--workers", "1", "--no-progress"]
    assert cli.run([*argv, "--out", str(tmp_path)]) == 0
    m = _json(tmp_path / "metrics.json")
    assert m["cells_computed"] == 2 and m["E_abs"]["best_dT_per_r2_s"] == [0.0]
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 3
    assert "sweep done" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("flags", "problem"),
    [
        (["--workers", "0"], "`workers` must be ≥ 1, got 0"),
        (["--workers", "-1"], "`workers` must be ≥ 1, got -1"),
        (["--dT", "nan"], r"`dT` values must be finite, got \[nan\]"),
        (["--dT", "0", "0"], "`dT` values must be distinct"),
    ],
)
def test_sweep_refuses_bad_flags_in_one_line(tmp_path, capsys, flags, problem):
    import re

    assert cli.run(["sweep", *flags, "--out", str(tmp_path / "s")]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(problem, err)
    assert not (tmp_path / "s").exists()


def test_ladder_and_player_chain(tmp_path):
    out = tmp_path / "ladder"
    assert cli.run(["ladder", "--bars", "0.8", "0", "1.55", "0.05", "--out", str(out)]) == 0
    runs = sorted(out.glob("swing*.npz"))
    assert len(runs) == 2
    m = _json(out / "metrics.json")
    assert len(m["swings"]) == 2
    page = tmp_path / "chain.html"
    argv = ["player", *map(str, runs), "--mode", "chain", "--out", str(page)]
    assert cli.run(argv) == 0
    text = page.read_text()
    assert '"mode":"chain"' in text and text.count("<script") >= 1


@pytest.mark.parametrize("fmt", ["urdf", "mjcf"])
def test_export_command(tmp_path, fmt):
    path = tmp_path / f"robot.{fmt}"
    assert cli.run(["export", "--format", fmt, "--out", str(path)]) == 0
    text = path.read_text()
    assert ("<robot" if fmt == "urdf" else "<mujoco") in text and text.count("joint") >= 4


def test_solver_failure_exits_3(tmp_path, capsys):
    # A 0.15 s swing cannot reach the bar with 5 N·m: the solver reports infeasibility.
    assert cli.run(["plan", "--T", "0.15", "--out", str(tmp_path)]) == cli.EXIT_SOLVER == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("brachiation: error: no verified plan")
    assert "Infeasible" in err and not (tmp_path / "plan.npz").exists()


@pytest.mark.parametrize(
    ("flags", "problem"),
    [
        (["--T", "1e6"], r"needs 100000000 knots, more than the limit max_knots = 2000"),
        (["--dt", "1e-9"], r"knots, more than the limit max_knots = 2000"),
        (["--masses", "1e300", "1e300", "1e300", "1e300"], r"mass matrix .* outside"),
    ],
)
def test_huge_problems_fail_fast(tmp_path, capsys, flags, problem):
    import re
    import time

    t0 = time.perf_counter()
    assert cli.run(["plan", *flags, "--out", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert time.perf_counter() - t0 < 20
    assert re.search(problem, capsys.readouterr().err)
