"""The ``brachiation`` command line: every experiment of the paper, and more.

Over 500 lines on purpose: one parser and one dispatch for every command, so that the flags a
command refuses sit next to the ones it takes.

Exit status: 0 done; 2 bad input (a one-line ``brachiation: error: …`` on stderr: a bad flag,
value or config key, a missing, damaged or foreign file); 3 a solver failure (the solver's
status named); 4 ``track`` ran but the swing missed the bar (the tip more than 2 cm from it at
the grasp time, or the run stopped early: the run's status is printed and the run is still
written); 130 interrupted. Bad input and solver failures never print a traceback; anything
else is a bug: exit 1, its traceback, then a ``brachiation: internal error`` line.
"""

from __future__ import annotations

import argparse
import sys
import traceback

from brachiation._core import Obstacle
from brachiation.closedloop import track
from brachiation.config import SETTINGS_TABLES, Scenario, load, own_robot_method, settings_from
from brachiation.control import NMPC, TVLQR, OpenLoop, PDFeedforward
from brachiation.errors import BrachiationError, ConfigError, PlanningError, SolverError
from brachiation.experiments.common import out_dir, plan_metrics, run_metrics, write_json
from brachiation.experiments.identification import identify_command, identify_parser
from brachiation.export import export
from brachiation.flags import (
    HeldWarnings,
    interrupted,
    ladder_options,
    refuse,
    robot_flags,
    robot_from_flags,
    robot_table,
    settings_flag,
)
from brachiation.planning import Plan
from brachiation.player import cli as player_cli

EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_SOLVER = 3
EXIT_MISSED = 4


def _scenario_args(p: argparse.ArgumentParser, *, target_default: str = "(0.8, 0)") -> None:
    g = p.add_argument_group("robot and scenario (flags override --config)")
    g.add_argument("--config", metavar="FILE", help="TOML file with [robot], [scenario], [mpc]")
    g.add_argument(
        "--r2",
        type=float,
        metavar="R",
        help="use the paper's arm-length family with r2 = L1/(L1+L2) (Table I is 0.5)",
    )
    g.add_argument("--lengths", type=float, nargs="+", metavar="M", help="link lengths [m]")
    g.add_argument("--masses", type=float, nargs="+", metavar="KG", help="link masses [kg]")
    g.add_argument(
        "--coms", type=float, nargs="+", metavar="M", help="COM distance from joint i [m]"
    )
    g.add_argument(
        "--inertias", type=float, nargs="+", metavar="KGM2", help="planar inertia about COM [kg·m²]"
    )
    robot_flags(g)
    g.add_argument(
        "--q0", type=float, nargs="+", metavar="RAD", help="start pose [rad] (-2.35 0 -1.55 0)"
    )
    g.add_argument(
        "--qd0", type=float, nargs="+", metavar="RADS", help="start joint speeds [rad/s] (rest)"
    )
    g.add_argument(
        "--target", type=float, nargs=2, metavar=("X", "Y"), help=f"target bar [m] {target_default}"
    )
    g.add_argument("--T", type=float, metavar="S", help="swing time [s] (default 2·T_freefall)")
    g.add_argument("--dt", type=float, metavar="S", help="planner knot spacing [s] (0.01)")
    g.add_argument(
        "--method",
        choices=["paper", "trapezoidal"],
        help="transcription (paper; trapezoidal with --robot or --placements)",
    )
    g.add_argument(
        "--obstacle",
        type=float,
        nargs=3,
        action="append",
        metavar=("X", "Y", "R"),
        help="fixed disc obstacle [m] (repeatable)",
    )
    _settings_args(p)


#: argparse options of each kind of settings field (``MPCSettings.FIELDS``' kinds).
_FLAG_KINDS = {
    "int": dict(type=int, metavar="N"),
    "float": dict(type=float, metavar="X"),
    "str": dict(type=str, metavar="NAME"),
    "ints": dict(type=int, nargs="+", metavar="N"),
    "weight": dict(type=float, nargs="+", metavar="W"),
    "obstacles": dict(type=float, nargs=3, action="append", metavar=("X", "Y", "R")),
}
#: Short spellings kept from before the flags were generated.
_FLAG_ALIASES = {("mpc", "horizon"): "--horizon"}


def _settings_args(p: argparse.ArgumentParser) -> None:
    """One flag per field of every settings class, generated from its ``FIELDS`` (help: the
    field's docstring), so that a new field of the core gets its flag."""
    for table, cls in SETTINGS_TABLES.items():
        g = p.add_argument_group(
            f"{cls.__name__} (flags override [{table}] of --config; weights: one number "
            "for w·I or the diagonal)"
        )
        defaults = cls().to_dict()
        for name, kind in cls.FIELDS:
            doc = (getattr(cls, name).__doc__ or name).strip().split("\n\n")[0]
            if defaults[name] is not None and kind not in ("weight", "obstacles"):
                doc = f"{doc.rstrip('.')} (default {defaults[name]})."
            flags = [settings_flag(table, name)]
            if (table, name) in _FLAG_ALIASES:
                flags.append(_FLAG_ALIASES[table, name])
            g.add_argument(
                *flags,
                dest=f"{table}__{name}",
                help=" ".join(doc.split()).replace("%", "%%"),
                **_FLAG_KINDS[kind],
            )


def _settings_from_args(a: argparse.Namespace, sc: Scenario) -> dict:
    """The settings of ``sc`` with the explicit ``--mpc-*``, ``--tvlqr-*``, ``--monitor-*``
    flags on top (a weight given as one number is ``w·I``)."""
    out = {}
    for table, cls in SETTINGS_TABLES.items():
        given = {}
        for name, kind in cls.FIELDS:
            v = getattr(a, f"{table}__{name}", None)
            if v is None:
                continue
            given[name] = v[0] if kind == "weight" and len(v) == 1 else v
        if given:
            where = f"--{table}-* flags"
            out[table] = settings_from(table, given, getattr(sc, table), where=where)
    return out


def scenario_from_args(a: argparse.Namespace, base: Scenario | None = None) -> Scenario:
    """The scenario ``base`` (default: the paper's tracking scenario) with ``--config`` on top,
    overridden by explicit flags: an explicit value always wins, even one equal to a default."""

    sc = load(getattr(a, "config", None), base)
    table = {}
    if a.r2 is not None:
        table["r2"] = a.r2
    table.update(robot_table(a))
    if table:
        method = own_robot_method(table, sc.method)
        sc = sc.with_(robot=robot_from_flags(table, sc.robot), method=method)
    if a.q0 is not None and len(a.q0) != sc.robot.n:
        raise ConfigError(f"--q0 needs {sc.robot.n} angles for a {sc.robot.n}-link robot")
    if getattr(a, "qd0", None) is not None and len(a.qd0) != sc.robot.n:
        raise ConfigError(f"--qd0 needs {sc.robot.n} speeds for a {sc.robot.n}-link robot")
    obstacles = None
    if a.obstacle:
        obstacles = tuple(Obstacle(center=(x, y), radius=r) for x, y, r in a.obstacle)
    return sc.with_(
        q0=tuple(a.q0) if a.q0 is not None else None,
        qd0=tuple(a.qd0) if getattr(a, "qd0", None) is not None else None,
        target=tuple(a.target) if a.target is not None else None,
        T=a.T,
        dt=a.dt,
        method=a.method,
        obstacles=obstacles,
        **_settings_from_args(a, sc),
    )


def _out(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--out", default=default, metavar="DIR", help=f"output folder ({default})")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="brachiation",
        description="Plan and track energy-optimal swings of underactuated brachiation robots. "
        "SI units: m, kg, s, rad, N·m, J.",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("demo", help="plan the paper's swing, track it with MPC, write all figures")
    _scenario_args(p)
    _out(p, "out/demo")

    p = sub.add_parser("plan", help="plan one swing (collocation) and write plan.npz + figure")
    _scenario_args(p)
    _out(p, "out/plan")

    p = sub.add_parser("track", help="plan (or load) a swing and track it in closed loop")
    _scenario_args(p)
    p.add_argument("--plan", metavar="FILE", help="plan.npz to track instead of planning")
    p.add_argument(
        "--controller",
        choices=["mpc", "nmpc", "tvlqr", "pd", "open-loop"],
        default="mpc",
        help="feedback controller (mpc; nmpc: re-optimises the rest of the swing every 5 ms)",
    )
    p.add_argument("--noise", type=float, default=0.0, metavar="RAD", help="sensor noise std")
    p.add_argument("--delay", type=int, default=0, metavar="STEPS", help="measurement delay")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    _out(p, "out/track")

    p = sub.add_parser("avoid", help="obstacle experiment: plans without/with avoidance, tracked")
    _scenario_args(p, target_default="(0.5, 0)")
    _out(p, "out/avoid")

    p = sub.add_parser("robustness", help="hit a free disc mid-swing: MPC against the baselines")
    _scenario_args(p)
    p.add_argument(
        "--t-hit", type=float, metavar="S", help="contact time [s] (0.62; not with --map)"
    )
    p.add_argument("--body-mass", type=float, default=0.4, metavar="KG", help="disc mass [kg]")
    p.add_argument("--body-radius", type=float, default=0.05, metavar="M", help="disc radius [m]")
    p.add_argument(
        "--hit-point",
        type=int,
        metavar="J",
        help="place the disc on the path of joint J (1..n; n = the tip) (3: swinging elbow; "
        "not with --map, which hits every joint)",
    )
    p.add_argument(
        "--map",
        action="store_true",
        help="the hit map instead: every joint and the tip × swing fractions 0.25…0.75, for "
        "MPC, MPC + re-planning, MPC with W = 1e5 + re-planning, TVLQR + re-planning and "
        "NMPC (hitmap.csv, hitmap.png)",
    )
    p.add_argument(
        "--protocol",
        action="store_true",
        help="the double-pendulum benchmark's robustness protocol instead: six categories × "
        "levels × seeds, success = the bar caught (protocol.csv, .json, .png)",
    )
    p.add_argument("--seeds", type=int, metavar="K", help="--protocol only: seeds per level (4)")
    p.add_argument(
        "--no-compensation",
        action="store_true",
        help="--protocol only: the controllers do not compensate the measurement delay",
    )
    p.add_argument(
        "--latency",
        type=float,
        default=None,
        metavar="S",
        help="fixed re-planning latency [s] (reproducible); default: the measured solve times",
    )
    p.add_argument(
        "--workers",
        type=int,
        help="--map/--protocol: local worker processes (2; with measured latencies the "
        "re-planning rows run one at a time after the others)",
    )
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="--map/--protocol: a Dask scheduler"
    )
    _out(p, "out/robustness")

    p = sub.add_parser("sweep", help="arm-length ratio × swing time energy study (parallel)")
    p.add_argument(
        "--r2", type=float, nargs="+", default=[0.2, 0.35, 0.5, 0.65, 0.8], help="ratios r2"
    )
    p.add_argument(
        "--dT",
        type=float,
        nargs="+",
        default=[-0.5, -0.25, 0.0, 0.25, 0.5],
        metavar="S",
        help="swing-time offsets from T* [s]",
    )
    p.add_argument("--workers", type=int, default=2, help="local worker processes, ≥ 1 (2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="dask scheduler (tcp://host:port)")
    p.add_argument("--method", choices=["paper", "trapezoidal"], default="paper")
    p.add_argument("--dt", type=float, metavar="S", help="planner knot spacing [s] (0.01)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _out(p, "out/sweep")

    p = sub.add_parser("ladder", help="travel along several bars: plan, track, re-grasp, repeat")
    _scenario_args(p)
    p.add_argument(
        "--bars",
        type=float,
        nargs="+",
        default=[0.8, 0.0, 1.55, 0.05, 2.3, -0.05],
        metavar="XY",
        help="bar positions x1 y1 x2 y2 ... [m], world frame with the first grip at the origin",
    )
    _out(p, "out/ladder")

    p = sub.add_parser("animate", help="GIF (and MP4 where ffmpeg exists) of a saved run.npz")
    p.add_argument("run", metavar="RUN.npz")
    p.add_argument("--out", metavar="FILE", help="output file (.gif or .mp4; default next to run)")
    p.add_argument("--fps", type=int, default=30)

    p = sub.add_parser("player", help="self-contained HTML page replaying saved runs")
    p.add_argument("runs", nargs="+", metavar="RUN.npz")
    p.add_argument("--out", metavar="FILE", help="output .html (default: first run's name)")
    p.add_argument("--labels", nargs="+", metavar="NAME", help="one name per run")
    p.add_argument(
        "--mode",
        choices=["overlay", "chain"],
        default="overlay",
        help="overlay on one clock, or chain one after another (ladder swings)",
    )
    p.add_argument("--max-frames", type=int, default=2000, metavar="N", help="frames inlined")
    p.add_argument("--title", help="page title")

    p = sub.add_parser("export", help="write the robot as URDF or MJCF")
    _scenario_args(p)
    p.add_argument("--format", choices=["urdf", "mjcf"], required=True)
    p.add_argument("--out", required=True, metavar="FILE")
    identify_parser(sub, _scenario_args, _out)
    return ap


def _cmd_plan(a, sc):
    # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
    from brachiation import plots
    from brachiation.experiments.tracking import make_plan

    out = out_dir(a.out)
    p = make_plan(sc)
    m = plan_metrics(p)
    print(
        f"plan: T = {p.T:.3f} s, cost {p.cost:.1f}, E = {p.energy:.3f} J, "
        f"E_abs = {p.energy_abs:.3f} J, tau in [{m['tau_min_Nm']:.2f}, {m['tau_max_Nm']:.2f}] N·m, "
        f"{1e3 * p.solve_time:.0f} ms, {p.status}"
    )
    p.save(out / "plan.npz")
    write_json(out / "metrics.json", m)
    fig = plots.stick_diagram(
        sc.robot, p.resample(0.001).q, target=sc.target, obstacles=sc.obstacles, title="Plan"
    )
    plots.save(fig, out / "stick.png")
    plots.save(plots.joints(p, None, title="Planned joint trajectories"), out / "joints.png")
    print(f"wrote {out}/plan.npz, metrics.json, stick.png, joints.png")


def _cmd_track(a, sc):
    # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
    from brachiation import plots
    from brachiation.experiments.tracking import make_mpc, make_plan

    out = out_dir(a.out)
    p = Plan.load(a.plan) if a.plan else make_plan(sc)
    robot = p.robot if a.plan else sc.robot
    ctrl = {
        "mpc": lambda: make_mpc(sc.with_(robot=robot)),
        "nmpc": lambda: NMPC(robot, p.target, obstacles=p.obstacles, margin=p.margin, mpc=sc.mpc),
        "tvlqr": lambda: TVLQR(robot, p, settings=sc.tvlqr),
        "pd": lambda: PDFeedforward(robot),
        "open-loop": OpenLoop,
    }[a.controller]()
    run = track(robot, p, controller=ctrl, noise=a.noise, delay=a.delay, seed=a.seed)
    m = run_metrics(run)
    ex, ey = m["final_tip_error_m"]
    print(
        f"track ({a.controller}): final tip error ({1e3 * ex:+.2f}, {1e3 * ey:+.2f}) mm, "
        f"E = {run.energy:.3f} J, status {run.status}"
    )
    write_json(out / "metrics.json", m)
    run.save(out / "run.npz")
    plots.save(plots.tip_tracking(run, p), out / "tip_tracking.png")
    plots.save(plots.joints(p, run), out / "joints.png")
    print(f"wrote {out}/run.npz, metrics.json, tip_tracking.png, joints.png")
    if run.status != "ok":
        print(f"brachiation: track: {run.status}", file=sys.stderr)
        return EXIT_MISSED
    return 0


def _cmd_animate(a):
    # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
    from brachiation.animate import animate

    path = animate(a.run, a.out, fps=a.fps)
    print(f"wrote {path}")


def _cmd_export(a, sc):

    export(sc.robot, a.format, a.out)
    print(f"wrote {a.out}")


def _dispatch(a: argparse.Namespace) -> int:
    """Runs the command of ``a``; returns its exit status."""
    if a.command == "sweep":
        # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
        from brachiation.experiments.sweep import run_sweep

        run_sweep(
            a.r2,
            a.dT,
            a.out,
            workers=a.workers,
            scheduler=a.scheduler,
            method=a.method,
            progress=not a.no_progress,
            **({} if a.dt is None else {"dt": a.dt}),
        )
        return 0
    if a.command == "animate":
        _cmd_animate(a)
        return 0
    if a.command == "player":
        player_cli(a)
        return 0
    if a.command == "avoid":
        # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
        from brachiation.experiments.avoidance import avoid, default_scenario

        avoid(scenario_from_args(a, default_scenario()), a.out)
        return 0
    sc = scenario_from_args(a)
    if a.command == "demo":
        # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
        from brachiation.experiments.tracking import demo

        demo(sc, a.out)
    elif a.command == "plan":
        _cmd_plan(a, sc)
    elif a.command == "track":
        return _cmd_track(a, sc)
    elif a.command == "robustness":
        # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
        from brachiation.experiments.robustness import robustness

        if a.protocol:
            # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
            from brachiation.experiments.protocol import SEEDS, robustness_protocol

            why = "the protocol runs its own perturbations (see --help)"
            refuse(a, {"t_hit": why, "hit_point": why, "latency": why})
            if a.map:
                raise ConfigError("robustness: --protocol and --map are two different studies")
            robustness_protocol(
                sc,
                a.out,
                seeds=SEEDS if a.seeds is None else a.seeds,
                compensate=not a.no_compensation,
                workers=2 if a.workers is None else a.workers,
                scheduler=a.scheduler,
            )
        elif a.map:
            # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
            from brachiation.experiments.hitmap import hit_map

            every = "the map hits every joint and the tip at swing fractions 0.25…0.75"
            refuse(a, {"t_hit": every, "hit_point": every})
            hit_map(
                sc,
                a.out,
                mass=a.body_mass,
                radius=a.body_radius,
                latency=a.latency,
                workers=2 if a.workers is None else a.workers,
                scheduler=a.scheduler,
            )
        else:
            alone = "one hit runs in this process; --workers and --scheduler run --map"
            refuse(a, {"workers": alone, "scheduler": alone, "seeds": "--protocol only"})
            robustness(
                sc,
                a.out,
                t_hit=0.62 if a.t_hit is None else a.t_hit,
                mass=a.body_mass,
                radius=a.body_radius,
                point=3 if a.hit_point is None else a.hit_point,
                latency=a.latency,
            )
    elif a.command == "ladder":
        # local: plots and the experiments import matplotlib (+0.7 s at every CLI start)
        from brachiation.experiments.traversal import ladder_experiment

        if len(a.bars) % 2:
            raise ConfigError("--bars needs pairs of numbers: x1 y1 x2 y2 ...")
        bars = [tuple(a.bars[i : i + 2]) for i in range(0, len(a.bars), 2)]
        ladder_experiment(sc.robot, bars, list(sc.q0), a.out, **ladder_options(a, sc))
    elif a.command == "export":
        _cmd_export(a, sc)
    elif a.command == "identify":
        return identify_command(a, sc)
    return 0


def run(argv: list[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)

    try:
        with HeldWarnings() as held:
            return held.release(_dispatch(a))
    except (PlanningError, SolverError) as e:
        status = getattr(e, "status", "")
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if status and status not in msg:
            msg = f"{msg} (solver status: {status})"
        print(f"brachiation: error: {msg}", file=sys.stderr)
        return EXIT_SOLVER
    except (BrachiationError, OSError) as e:
        # Bad input, or a path the system refuses (unwritable --out, a full disk).
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"brachiation: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"brachiation: interrupted ({interrupted(a)})", file=sys.stderr)
        return 130
    except Exception as e:  # a bug: every error a user can cause is a BrachiationError
        traceback.print_exc()
        print(
            f"brachiation: internal error ({type(e).__name__}; a bug: please report the "
            "traceback above)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
