"""Inputs that would blow up time or memory are refused before anything large is made, naming
the limit and how to raise it; writers that could be cut off write atomically."""

from __future__ import annotations

import ast
import concurrent.futures
import csv
import json
import math
import multiprocessing
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib import animation

import brachiation as br
from brachiation import animate, config, io
from brachiation import cli as cli_module
from brachiation.experiments import executor, sweep
from brachiation.planning import planner as planner_module
from brachiation.planning import transcription


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    robot = br.Robot.paper()
    plan = br.plan(robot, np.array([-2.35, 0.0, -1.55, 0.0]), target=(0.8, 0.0))
    run = br.track(robot, plan, controller=br.MPC(robot))
    return run.save(tmp_path_factory.mktemp("run") / "run.npz"), run.t[-1] - run.t[0]


class PoolSizes:
    """Stands in for ProcessPoolExecutor and records the pool sizes asked for."""

    def __init__(self):
        self.sizes: list[int] = []

    def __call__(self, max_workers):
        self.sizes.append(max_workers)
        return concurrent.futures.ThreadPoolExecutor(max_workers=max_workers)


def test_a_pool_is_never_larger_than_the_work(monkeypatch):
    pools = PoolSizes()
    monkeypatch.setattr(executor, "ProcessPoolExecutor", pools)
    assert executor.run_tasks(math.sqrt, [(4.0,), (9.0,)], workers=6) == [2.0, 3.0]
    # A dependency graph of 3 tasks in all, started from 1: the pool is sized by `total`.
    out = executor.run_tasks(
        abs, [(1,)], workers=6, then=lambda i, v: [(-2,), (-3,)] if i == 0 else [], total=3
    )
    assert out == [1, 2, 3]
    assert pools.sizes == [2, 3]


def test_more_workers_than_the_machine_takes_are_refused_before_any_process(monkeypatch):
    def no_pool(**_):
        raise AssertionError("a pool was started")

    monkeypatch.setattr(executor, "ProcessPoolExecutor", no_pool)
    limit = executor.max_workers()
    assert limit == executor.WORKERS_PER_CPU * (os.cpu_count() or 1)
    with pytest.raises(
        br.ParameterError,
        match=rf"`workers` = {limit + 1} .*\({limit} on this machine.s \d+ CPUs\)",
    ):
        executor.run_tasks(math.sqrt, [(1.0,)] * 3, workers=limit + 1)


def test_a_one_cell_sweep_starts_one_worker(monkeypatch, tmp_path):
    pools = PoolSizes()
    monkeypatch.setattr(executor, "ProcessPoolExecutor", pools)
    rows = sweep.run_sweep(
        [0.5], [0.0], out=tmp_path, workers=executor.max_workers(), quiet=True, progress=False
    )
    assert len(rows) == 1
    assert pools.sizes == [1]
    assert json.loads((tmp_path / "metrics.json").read_text())["workers"] == 1


def test_animate_refuses_too_many_frames_before_drawing(run_file, monkeypatch):
    path, span = run_file
    drawn = []
    monkeypatch.setattr(animate, "FuncAnimation", lambda *a, **k: drawn.append(1))
    fps = 1e9
    with pytest.raises(br.ParameterError, match=r"frames, more than max_frames = 3000; lower fps"):
        animate.animate(path, fps=fps)
    # At the limit's edge: just above is refused, naming the count it would have made.
    fps = (animate.MAX_FRAMES - 2) / span * 1.01
    with pytest.raises(br.ParameterError, match=r"max_frames = 3000"):
        animate.animate(path, fps=fps)
    with pytest.raises(br.ParameterError, match="max_frames = 10"):
        animate.animate(path, fps=30, max_frames=10)
    for bad in (math.nan, math.inf, -1.0, 0, True, "30"):
        with pytest.raises(br.ParameterError, match="fps must be a positive finite number"):
            animate.animate(path, fps=bad)
    assert drawn == []


def test_a_failed_animation_write_keeps_the_earlier_file(run_file, tmp_path, monkeypatch):
    path, _ = run_file
    gif = tmp_path / "a.gif"
    animate.animate(path, gif, fps=2)
    before = gif.read_bytes()
    assert before[:6] in (b"GIF89a", b"GIF87a")

    def cut_off(self):
        with open(self.outfile, "wb") as f:
            f.write(b"GIF89a partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(animation.PillowWriter, "finish", cut_off)
    with pytest.raises(OSError, match="No space"):
        animate.animate(path, gif, fps=3)
    assert gif.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def _atomic_names(tree: ast.AST) -> set[str]:
    """Names bound by ``with io.atomic(...) as NAME`` (or ``atomic(...)``) in ``tree``."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.With):
            for item in node.items:
                call = item.context_expr
                func = call.func if isinstance(call, ast.Call) else None
                name = getattr(func, "attr", None) or getattr(func, "id", None)
                if name == "atomic" and isinstance(item.optional_vars, ast.Name):
                    names.add(item.optional_vars.id)
    return names


def _writes(tree: ast.AST):
    """(line, target) of every file opened for writing, and every ``.write_text``/
    ``.write_bytes`` on a path."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Attribute) and f.attr in ("write_text", "write_bytes"):
            if not (isinstance(f.value, ast.Name) and f.value.id == "io"):
                yield node.lineno, ast.unparse(f.value)
            continue
        is_open = (isinstance(f, ast.Name) and f.id == "open") or (
            isinstance(f, ast.Attribute) and f.attr == "open"
        )
        if not is_open:
            continue
        args = [*node.args, *(k.value for k in node.keywords if k.arg == "mode")]
        modes = [a.value for a in args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
        if any(set(m) & set("wax+") for m in modes):
            target = f.value if isinstance(f, ast.Attribute) else node.args[0]
            yield node.lineno, ast.unparse(target)


def test_every_file_the_package_writes_goes_through_an_atomic_replace():
    """A write cut off (disk full, a signal) must leave the earlier file whole: files are written
    to an ``io.atomic`` temporary and replaced in one step, never opened in place."""
    package = Path(br.__file__).parent
    in_place = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text("utf-8"))
        ok = _atomic_names(tree)
        in_place += [
            f"{path.relative_to(package)}:{line} {target}"
            for line, target in _writes(tree)
            if target not in ok
        ]
    assert in_place == []


Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


def test_discs_out_of_reach_add_no_rows_and_change_no_plan():
    """200 discs just out of the chain's reach (1.42 m) used to cost ~20 MB and ~0.6 s each."""
    robot = br.Robot.paper()
    reach = float(np.sum(robot.lengths))
    r, margin = 0.05, 0.01
    ring = reach + r + robot.link_radius + margin + 1e-3
    angles = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    far = [br.Obstacle(center=(ring * np.cos(a), ring * np.sin(a)), radius=r) for a in angles]
    planner = br.Planner(robot, obstacles=far, margin=margin)
    bare = br.Planner(robot, margin=margin)
    N = planner.knots(0.9)
    assert planner.nlp(N).lbg.size == bare.nlp(N).lbg.size
    p, p0 = planner.solve(Q0, (0.8, 0.0)), bare.solve(Q0, (0.8, 0.0))
    assert p.cost == pytest.approx(p0.cost, rel=1e-9)
    np.testing.assert_allclose(p.q, p0.q, atol=1e-9)
    # One disc moved 2 mm inward is within the tip link's reach: its rows come back, one per
    # knot for the last link only (the inner links cannot reach it).
    near = [
        *far[:-1],
        br.Obstacle(center=tuple(np.array(far[-1].center) * (1 - 2e-3 / ring)), radius=r),
    ]
    rows = br.Planner(robot, obstacles=near, margin=margin).nlp(N).lbg.size
    assert rows - bare.nlp(N).lbg.size == N


def test_more_discs_in_reach_than_the_limit_are_refused_before_any_nlp():
    robot = br.Robot.paper()
    inside = [br.Obstacle(center=(-0.6 + 0.1 * i, 0.45), radius=0.02) for i in range(17)]
    with pytest.raises(br.ParameterError, match=r"17 obstacles .* max_obstacles = 16.*Planner\("):
        br.Planner(robot, obstacles=inside)
    planner = br.Planner(robot, obstacles=inside, max_obstacles=17)
    assert planner.max_obstacles == 17 and planner._nlps == {}
    with pytest.raises(br.ParameterError, match="17 obstacles"):
        br.plan(robot, Q0, (0.8, 0.0), obstacles=inside)


def test_ctrl_c_during_an_ipopt_solve_reaches_the_caller(monkeypatch):
    """A Ctrl-C lands in the first Python code to run, the iteration callback. CasADi used to
    print it as a WARNING("KeyboardInterruptException") and finish the solve (measured: a
    SIGINT 0.1 s into a 0.7 s solve returned Solve_Succeeded); a study then exited 0."""
    robot = br.Robot.paper()
    planner = br.Planner(robot, solver="ipopt")
    planner.solve(Q0, (0.8, 0.0))  # builds the NLP, so that the clock is read by IPOPT only

    class Clock:
        calls = 0

        @classmethod
        def perf_counter(cls):
            cls.calls += 1
            if cls.calls == 3:  # the callback's deadline check, at IPOPT's 2nd iteration
                raise KeyboardInterrupt
            return time.perf_counter()

    monkeypatch.setattr(transcription, "time", Clock)
    # The planner's own bare re-raise after the solve, not one escaping from elsewhere.
    with pytest.raises(KeyboardInterrupt, match=r"^$") as e:
        planner.solve(Q0, (0.8, 0.0))
    assert e.traceback[-1].name == "_solve_once"
    assert Clock.calls == 3  # no further guess was started


def test_a_free_time_solve_refuses_more_knots_than_the_limit_before_building(monkeypatch):
    planner = br.Planner(br.Robot.paper())
    monkeypatch.setattr(planner_module, "Transcription", lambda *a: pytest.fail("NLP built"))
    for knots in (10**6, planner.max_knots + 1):
        with pytest.raises(br.ParameterError, match=r"`knots` = \d+ is more than .*max_knots="):
            planner.solve(Q0, (0.8, 0.0), T="free", T_bounds=(0.5, 1.5), knots=knots)


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """A finished one-r2 sweep (dT = 0, 0.1 s) to damage and resume."""
    out = tmp_path_factory.mktemp("small") / "sweep"
    rows = sweep.run_sweep((0.5,), (0.0, 0.1), out, workers=1, progress=False, quiet=True)
    return out, rows


def _resume(copy):
    return sweep.run_sweep((0.5,), (0.0, 0.1), copy, workers=1, progress=False)


def test_a_cell_saved_under_another_cells_name_is_set_aside(small_sweep, tmp_path, capsys):
    out, rows = small_sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    cells = copy / "cells"
    (cells / sweep.cell_name(0.5, 0.1)).write_bytes(
        (cells / sweep.cell_name(0.5, 0.0)).read_bytes()
    )
    again = _resume(copy)
    said = capsys.readouterr().out
    assert "holds the cell r2 = 0.5, dT = 0 (another cell's name)" in said
    assert [r["dT_s"] for r in again] == [0.0, 0.1]
    with (copy / "sweep.csv").open() as f:
        assert [r["dT_s"] for r in csv.DictReader(f)] == ["0.0", "0.1"]
    assert again[1]["cost"] == pytest.approx(rows[1]["cost"], rel=1e-9)


@pytest.mark.parametrize(
    ("field", "value", "named"),
    [
        ("q", "nan", "`q[3][1]` must be a number, got NaN"),
        ("tau", [[0.0, 0.0, 0.0]], "`tau` must have 2 to 100000 entries, got 1"),
        ("qd", [[0.0] * 3] * 5, "`qd` has shape (5, 3), expected"),
        ("T_s", -1.0, "`T_s` must be > 0.0, got -1.0"),
        ("cost", "abc", "`cost` must be a number, got str 'abc'"),
        ("success", 1, "`success` must be true or false"),
        ("status", ["x"], "`status` must be a string"),
    ],
)
def test_a_seed_cell_with_bad_content_is_named_set_aside_and_recomputed(
    small_sweep, tmp_path, capsys, field, value, named
):
    """A NaN in the seed cell used to block every later resume, the cell neither named nor set
    aside."""
    out, rows = small_sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    seed = copy / "cells" / sweep.cell_name(0.5, 0.0)
    (copy / "cells" / sweep.cell_name(0.5, 0.1)).unlink()
    row = json.loads(seed.read_text())
    if value == "nan":
        row[field][3][1] = math.nan
    else:
        row[field] = value
    seed.write_text(json.dumps(row))
    again = _resume(copy)
    said = capsys.readouterr().out
    assert f"{seed} is unreadable ({named}" in said
    assert (seed.parent / (seed.name + ".unreadable")).exists()
    assert json.loads((copy / "metrics.json").read_text())["cells_computed"] == 2
    assert [r["cost"] for r in again] == pytest.approx([r["cost"] for r in rows], rel=1e-9)


def test_a_later_bar_that_cannot_be_planned_keeps_the_swings_done(tmp_path):
    """``ladder --bars 0.8 0 0.83 0`` caught bar 1, then raised PlanningError without the
    traversal, and wrote nothing."""
    from brachiation.experiments.traversal import ladder_experiment

    robot, bars, q0 = br.Robot.paper(), [(0.8, 0.0), (0.83, 0.0)], list(Q0)
    # One traversal (its failing plan costs ~20 s): the ladder experiment's, which br.traverse
    # returns with the swings done (a PlanningError from it would not be a TraversalError) and
    # the experiment's error carries after writing them.
    with pytest.raises(br.TraversalError, match="swing 1 to bar 1") as e:
        ladder_experiment(robot, bars, q0, tmp_path, quiet=True)
    tr = e.value.traversal
    assert len(tr) == 1 and tr.catches[0].caught and not tr.completed
    assert tr.reason.startswith("swing 1 to bar 1: no verified plan from the state after catch 1")
    assert tr.run.t[-1] == pytest.approx(tr.time)
    for name in ("ladder.npz", "swing1.npz", "metrics.json", "ladder.png", "ladder.html"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert json.loads((tmp_path / "metrics.json").read_text())["total"]["completed"] is False


@pytest.mark.parametrize(
    ("kw", "error", "named"),
    [
        ({"bars": "ab"}, br.ShapeError, "`bars` must be a sequence of"),
        ({"hang": "long"}, br.ParameterError, "`hang` must be a number"),
        ({"hang": -1.0}, br.ParameterError, "`hang` must be finite and ≥ 0"),
    ],
)
def test_traverse_refuses_bad_arguments_in_the_error_tree(kw, error, named):
    args = {"robot": br.Robot.paper(), "bars": [(0.8, 0.0)], "q0": list(Q0)} | kw
    with pytest.raises(error, match=named):
        br.traverse(**args)


def _take_stale_lock(path, start, held, both):
    start.wait()
    try:
        with io.exclusive(path, "sweep"):
            with held.get_lock():
                held.value += 1
                if held.value > 1:
                    both.value += 1
            time.sleep(0.02)
            with held.get_lock():
                held.value -= 1
    except br.ParameterError:
        pass


def test_two_processes_never_both_take_over_a_stale_lock(tmp_path):
    """With read-pid, check, unlink, two processes both held a stale lock in 30–49 of 100."""
    ctx = multiprocessing.get_context("fork")
    held, both = ctx.Value("i", 0), ctx.Value("i", 0)
    for trial in range(40):
        path = tmp_path / f"{trial}.lock"
        path.write_text("999999999")  # a stale lock file: its owner is gone
        start = ctx.Barrier(2)
        procs = [
            ctx.Process(target=_take_stale_lock, args=(path, start, held, both)) for _ in (0, 1)
        ]
        for p in procs:
            p.start()
        for p in procs:
            p.join(10)
            assert p.exitcode == 0
    assert both.value == 0


def test_a_temporary_left_by_a_killed_writer_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "metrics.json"
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    orphan = tmp_path / f".metrics.json.{dead.stdout.strip()}.abcd1234.tmp"
    orphan.write_text("{")
    mine = tmp_path / f".metrics.json.{os.getpid()}.live.tmp"  # a writer still running
    mine.write_text("{")
    other = tmp_path / ".other.json.1.x.tmp"
    other.write_text("{")
    io.write_text(target, "{}\n")
    assert target.read_text() == "{}\n"
    assert not orphan.exists() and mine.exists() and other.exists()


@pytest.mark.parametrize(
    ("kw", "named"),
    [
        ({"title": "\ud800"}, "`title` is not valid text (surrogates not allowed at 0)"),
        ({"title": "x" * 201}, "`title` has 201 characters, more than 200"),
        ({"title": 5}, "`title` must be a string, got int"),
        ({"labels": ["ok\udfff"]}, "`labels[0]` is not valid text"),
    ],
)
def test_player_refuses_text_it_cannot_write(run_file, tmp_path, kw, named):
    page = tmp_path / "p.html"
    with pytest.raises(br.ParameterError, match=re.escape(named)):
        br.write_html(run_file[0], page, **kw)
    assert not page.exists()


@pytest.fixture(scope="module")
def paper_plan():
    return br.plan(br.Robot.paper(), Q0, target=(0.8, 0.0), method="paper")


@pytest.mark.parametrize(
    ("kw", "named"),
    [
        ({"T_extra": 20.0}, r"up to T \+ T_extra = 21.\d+ s: 425 knots .* max_knots = 100"),
        ({"T_extra": 1e6}, r"more than the limit max_knots = 100 .*Replanner\(max_knots=…\)"),
        ({"dt": 1e-4}, r"knots at dt = 0.0001 s, more than the limit max_knots = 100"),
        ({"T_min": 1e6}, r"`T_min` = 1e\+06 s is not shorter than the longest re-plan"),
    ],
)
def test_a_replanner_refuses_nlps_past_its_knot_limit_before_building(paper_plan, kw, named):
    """``T_extra=20`` took 96 s and 2.5 GB in reset; 1e6, ``T_min=1e6`` or ``dt=1e-4`` never
    returned."""
    rp = br.Replanner(br.Planner(paper_plan.robot), (0.8, 0.0), **kw)
    with pytest.raises(br.ParameterError, match=named):
        rp.reset(paper_plan)
    assert rp.planner._nlps == {} and rp.plan is None


def test_a_replanner_takes_only_finite_times_and_its_own_replans(paper_plan):
    rp = br.Replanner(br.Planner(paper_plan.robot), (0.8, 0.0), max_knots=40)
    with pytest.raises(br.ParameterError, match="`t0` must be finite"):
        rp.reset(paper_plan, t0=math.nan)
    rp.reset(paper_plan)
    q, qd, _ = paper_plan.at(0.3)
    with pytest.raises(br.ParameterError, match="`t` must be finite"):
        rp.solve(math.nan, np.ravel(q), np.ravel(qd))
    r = rp.solve(0.3, np.ravel(q), np.ravel(qd))
    other = br.Replanner(br.Planner(paper_plan.robot), (0.8, 0.0), max_knots=40)
    other.reset(paper_plan)
    with pytest.raises(br.ParameterError, match="not a re-plan of this Replanner"):
        other.adopt(r, 0.35)
    with pytest.raises(br.ParameterError, match="`t_applied` must be finite"):
        rp.adopt(r, math.inf)
    assert rp.adopt(r, 0.35).t_applied == 0.35


def test_a_run_is_judged_by_what_it_was_asked_to_do(paper_plan):
    """Three runs that missed and said "ok": a catch at another bar (620 mm off at 4.1 m/s), a
    re-planner aimed at another bar (283 mm), and a control period longer than the swing,
    judged at its first sample instead of at T (1.35 m)."""
    robot, plan = paper_plan.robot, paper_plan
    good = br.track(robot, plan, grasp=br.Bar(position=(0.8, 0.0)), duration=plan.T + 0.2)
    assert good.status == "ok" and good.grasp.caught
    far = br.track(robot, plan, grasp=br.Bar(position=(0.5, 0.0)), duration=plan.T + 0.5)
    assert not far.grasp.caught
    assert far.status.startswith("missed the bar: the gripper did not close (")
    rp = br.Replanner(br.Planner(robot), target=(0.5, 0.0))
    other = br.track(robot, plan, replan=rp, duration=plan.T + 0.1)
    assert other.status.startswith("missed the bar: the tip is "), other.status
    coarse = br.track(robot, plan, controller=br.PDFeedforward(robot), dt=10.0)
    assert coarse.status.startswith("missed the bar: the tip is "), coarse.status
    assert "at t = 10.000 s" in coarse.status


def test_time_grids_are_refused_before_allocation_and_any_step_is_judged(paper_plan):
    """``track(dt=1e-9)`` and ``plan.resample(1e-9)`` allocated ~100 GB; ``MPC(dt=1e10)`` and
    ``track(dt=1e10)`` ended in an IndexError on a one-sample reference."""
    robot, plan = paper_plan.robot, paper_plan
    limit = r"1.05\d* s at a step of 1e-09 s is 1.05e\+09 samples, more than the limit of 1,000,000"
    for make in (
        lambda: br.track(robot, plan, dt=1e-9),
        lambda: br.track(robot, plan, controller=br.MPC(robot, dt=1e-9)),
        lambda: br.MPC(robot, dt=1e-9).reset(plan),
        lambda: plan.resample(1e-9),
    ):
        with pytest.raises(br.ParameterError, match=limit):
            make()
    with pytest.raises(br.ParameterError, match=r"`duration` / `dt`: 2000 s at a step of 0.001"):
        br.track(robot, plan, dt=1e-3, duration=2000.0)
    for controller in (br.MPC(robot, dt=1e10), br.PDFeedforward(robot)):
        run = br.track(robot, plan, controller=controller, dt=1e10)
        assert run.t.tolist() == [0.0, 1e10]
        assert "missed the bar" in run.status or "fell back" in run.status, run.status


# ------------------------------------------------------------------------- configs and locks
@pytest.mark.parametrize("depth", [900, 5000, 100_000])
def test_a_config_nested_too_deep_is_one_config_error(tmp_path, depth):
    path = tmp_path / "deep.toml"
    path.write_text("[scenario]\nq0 = " + "[" * depth + "]" * depth + "\n")
    t0 = time.perf_counter()
    with pytest.raises(br.ConfigError, match="nested too deep") as e:
        config.load(path)
    assert time.perf_counter() - t0 < 1.0 and e.value.path == str(path)


HUGE = "y" * 1_000_000  # under config.MAX_BYTES


@pytest.mark.parametrize(
    ("body", "named"),
    [
        (f'[scenario]\nmethod = "{HUGE}"\n', "scenario.method"),
        (f'[scenario]\nq0 = ["{HUGE}"]\n', "scenario.q0"),
        (f'[scenario]\nobstacles = "{HUGE}"\n', "scenario.obstacles"),
        (f'[robot]\nlengths = [1, 2, 3, "{HUGE}"]\n', "robot.lengths"),
        (f'[robot]\nr2 = "{HUGE}"\n', "robot.r2"),
        (f"[robot]\nx{HUGE} = 1\n", r"\[robot\]: unknown key"),
        (f'[mpc]\nhorizon = "{HUGE}"\n', "horizon"),
        (f"[mpc]\nx{HUGE} = 1\n", r"\[mpc\]: unknown key"),
        (f'[mpc]\nobstacles = [[1, 2, "{HUGE}"]]\n', "obstacles"),
        (f"x{HUGE} = 1\n", "unknown table"),
    ],
)
def test_a_config_error_echoes_a_huge_value_shortened(tmp_path, body, named):
    path = tmp_path / "big.toml"
    path.write_text(body)
    with pytest.raises(br.ConfigError, match=named) as e:
        config.load(path)
    assert len(str(e.value)) < len(str(path)) + 320
    assert "yyy..." in str(e.value) or "yyy" not in str(e.value)


def _hold_lock(path, ready, done):
    with io.exclusive(path, "sweep"):
        path.write_text("9" * 40)  # a pid no C long holds, as a foreign lock file may
        ready.set()
        done.wait(10)


def test_a_lock_holding_a_pid_too_large_for_a_c_long_is_only_text(tmp_path):
    stale = tmp_path / "stale.lock"
    stale.write_text("9" * 40)
    with io.exclusive(stale, "sweep"):  # its owner is gone: taken over
        assert stale.read_text() == str(os.getpid())
    held = tmp_path / "held.lock"
    ctx = multiprocessing.get_context("fork")
    ready, done = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=_hold_lock, args=(held, ready, done))
    proc.start()
    try:
        assert ready.wait(10)
        with pytest.raises(br.ParameterError, match=r"another sweep \(process 9+\)"):
            with io.exclusive(held, "sweep"):
                pass
    finally:
        done.set()
        proc.join(10)


@pytest.mark.parametrize("center", [(1e300, 0.0), (0.0, -1e160), (2e6, 0.0)])
def test_an_obstacle_at_a_non_physical_distance_is_refused_naming_the_limit(paper_plan, center):
    """(1e300, 0) was reported "-0.1 m from q0"; (1e160, 0) made the contact simulation panic."""
    # The core refuses the disc itself (one limit, `_core.MAX_COORDINATE`), so no plan, run
    # or MPC setting can hold one.
    with pytest.raises(br.ParameterError, match=r"center.*beyond 1e6 m \(MAX_COORDINATE\)"):
        br.Obstacle(center=center, radius=0.1)


def test_an_obstacle_far_but_physical_is_out_of_reach_and_harmless(paper_plan):
    disc = br.Obstacle(center=(1e5, 0.0), radius=0.1)
    run = br.track(br.Robot.paper(), paper_plan, obstacles=[disc], duration=0.01)
    assert run.contacts == [] and run.status == "ok"


# ------------------------------------------------------------------ every flag acts or is refused
@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--T", "1.0"], "--T is not taken: each swing's time is 2·T_freefall"),
        (["--target", "1", "0"], "--target is not taken: the targets of a ladder are its bars"),
        (["--mpc-obstacles", "1", "1", "0.1"], "--mpc-obstacles is not taken"),
        (["--tvlqr-terminal-scale", "3"], "--tvlqr-terminal-scale is not taken"),
        (["--monitor-rate-jump", "1"], "--monitor-rate-jump is not taken"),
    ],
)
def test_ladder_refuses_the_flags_it_cannot_take(tmp_path, capsys, flags, named):
    assert cli_module.run(["ladder", *flags, "--out", str(tmp_path)]) == cli_module.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"brachiation: error: ladder: {named}" in err
    assert not any(tmp_path.iterdir())


def test_ladder_passes_every_flag_it_takes_to_the_traversal(tmp_path, monkeypatch):
    from brachiation.experiments import traversal as experiment

    seen = {}

    def fake(robot, bars, q0, **kw):
        seen.update(kw, bars=bars)
        raise br.PlanningError("stop here")

    monkeypatch.setattr(experiment, "traverse", fake)
    argv = ["ladder", "--bars", "0.8", "0", "--obstacle", "0.3", "-0.9", "0.04"]
    argv += ["--dt", "0.012", "--method", "trapezoidal", "--horizon", "7", "--mpc-dt", "0.002"]
    assert cli_module.run([*argv, "--out", str(tmp_path)]) == cli_module.EXIT_SOLVER
    assert seen["dt_plan"] == 0.012 and seen["method"] == "trapezoidal"
    assert [(o.center, o.radius) for o in seen["obstacles"]] == [((0.3, -0.9), 0.04)]
    mpc = seen["controller_factory"](br.Robot.paper())
    assert (mpc.horizon, mpc.dt) == (7, 0.002)


def test_traverse_plans_and_simulates_around_world_frame_obstacles(tmp_path):
    """A disc 2 cm below the lowest tip point of the unobstructed swing (which passes 40 mm
    into it): the traversal's plan keeps the margin, and the run simulates the disc."""
    from brachiation.planning.verify import obstacle_clearance

    robot = br.Robot.paper()
    disc = br.Obstacle(center=(-0.0451, -1.4288), radius=0.04)
    tr = br.traverse(robot, [(0.8, 0.0)], list(Q0), obstacles=[disc], margin=0.01)
    plan = tr.plans[0]
    assert [o.center for o in plan.obstacles] == [disc.center] and plan.margin == 0.01
    assert obstacle_clearance(robot, plan.resample(0.001).q, [disc]).min() >= 0.01 - 1e-6
    assert [o.center for o in tr[0].obstacles] == [disc.center]
    assert [o.center for o in tr.run.obstacles] == [disc.center] and tr.completed
    again = br.Run.load(tr.run.save(tmp_path / "ladder.npz"))  # its grips pass the checks
    assert again.meta["grips"] == tr.run.meta["grips"]


def test_a_later_swing_sees_the_discs_in_its_own_grips_frame():
    from brachiation.traversal import _shifted

    disc = br.Obstacle(center=(1.2, -0.5), radius=0.05)
    (moved,) = _shifted([disc], np.array([0.8, 0.1]))
    assert np.allclose(moved.center, (0.4, -0.6)) and moved.radius == 0.05


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--map", "--t-hit", "0.5"], "--t-hit is not taken: the map hits every joint"),
        (["--map", "--hit-point", "2"], "--hit-point is not taken: the map hits every joint"),
        (["--workers", "3"], "--workers is not taken: one hit runs in this process"),
        (["--scheduler", "tcp://x:1"], "--scheduler is not taken: one hit runs in this process"),
    ],
)
def test_robustness_refuses_the_flags_of_the_other_mode(tmp_path, capsys, flags, named):
    argv = ["robustness", *flags, "--out", str(tmp_path)]
    assert cli_module.run(argv) == cli_module.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"brachiation: error: robustness: {named}" in err


def test_the_hit_map_takes_the_scenarios_controller_settings(tmp_path, monkeypatch):
    from brachiation.experiments import hitmap

    seen = []

    def fake(fn, tasks, **kw):
        seen.extend(tasks)
        raise br.ParameterError("stop here")

    monkeypatch.setattr(hitmap, "run_tasks", fake)
    argv = ["robustness", "--map", "--horizon", "7", "--tvlqr-terminal-scale", "3"]
    argv += ["--monitor-rate-jump", "0.7", "--out", str(tmp_path)]
    assert cli_module.run(argv) == cli_module.EXIT_BAD_INPUT
    mpc, tvlqr, monitor = seen[0][-3:]
    assert (mpc.horizon, tvlqr.terminal_scale, monitor.rate_jump) == (7, 3.0, 0.7)

    built = []
    real = hitmap.MPC

    def spy(robot, **kw):
        built.append(real(robot, **kw))
        return built[-1]

    monkeypatch.setattr(hitmap, "MPC", spy)
    plan_file = str(br.plan(br.Robot.paper(), Q0, (0.8, 0.0)).save(tmp_path / "plan.npz"))
    for row in (hitmap.CONTROLLERS[0], hitmap.LOW_TIP_WEIGHT_ROW):
        hitmap.hit_cells(row, plan_file, (4,), (0.5,), 0.4, 0.05, 0.05, mpc, tvlqr, monitor)
    assert [m.horizon for m in built] == [7, 7]
    assert built[1].W[0][0] == hitmap.LOW_TIP_WEIGHT and built[0].W[0][0] != hitmap.LOW_TIP_WEIGHT


@pytest.mark.parametrize("noise", [1e3, 1e300])
def test_a_replanning_run_under_absurd_noise_returns_a_failed_run(paper_plan, noise, tmp_path):
    """The state predicted from such a measurement blows up: each re-plan fails, the run
    itself is returned with a status that says it failed (it raised NonFiniteError)."""
    robot = br.Robot.paper()
    rp = br.Replanner(br.Planner(robot), (0.8, 0.0), latency=0.05)
    run = br.track(robot, paper_plan, replan=rp, noise=noise)
    assert run.status != "ok" and "missed the bar" in run.status
    assert run.replans and not any(r.success for r in run.replans)
    assert any(r.status.startswith("no re-plan from the measured state") for r in run.replans)
    again = br.Run.load(run.save(tmp_path / "noisy.npz"))
    assert [r.status for r in again.replans] == [r.status for r in run.replans]


@pytest.mark.parametrize("source", ["big", "/dev/zero"])
def test_a_config_larger_than_the_limit_is_refused_before_parsing(tmp_path, source):
    path = tmp_path / "big.toml"
    if source == "big":
        path.write_text('[scenario]\nmethod = "' + "y" * 20_000_000 + '"\n')
    else:
        path = Path(source)
    t0 = time.perf_counter()
    with pytest.raises(br.ConfigError, match=r"more than config.MAX_BYTES = 1,048,576 bytes"):
        config.load(path)
    assert time.perf_counter() - t0 < 0.5


def test_bar_positions_are_converted_like_every_point():
    with pytest.raises(br.ShapeError, match="position"):
        br.Bar((0.8, 0.0, 0.0))
    with pytest.raises(br.BrachiationError, match="position"):
        br.Bar("ab")
    with pytest.raises(br.NonFiniteError, match="position"):
        br.Bar((float("nan"), 0.0))


def test_the_core_refuses_coordinates_beyond_max_coordinate():
    # An obstacle at 1e160 m used to make the core's clearance clamp panic (PanicException).
    with pytest.raises(br.ParameterError, match="MAX_COORDINATE"):
        br.Obstacle(center=(1e160, 0.0), radius=0.1)
    with pytest.raises(br.ParameterError, match="MAX_COORDINATE"):
        br.Bar(position=(0.0, 1e7))
    with pytest.raises(br.ParameterError, match="link_radius"):
        br.Robot(
            lengths=[0.3, 0.3],
            masses=[1, 1],
            coms=[0.1, 0.1],
            inertias=[0.01, 0.01],
            link_radius=1e308,
        )
    from brachiation import _core, validate

    assert validate.MAX_COORDINATE == _core.MAX_COORDINATE == 1e6
