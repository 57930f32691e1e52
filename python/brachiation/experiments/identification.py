"""``brachiation identify``: fit a robot to joint logs (:func:`brachiation.identify`) and write
the identified robot (TOML ``[robot]`` table and URDF), the parameter table and a prediction
figure."""

from __future__ import annotations

import csv
import io as _io
import math
from pathlib import Path

import numpy as np

from brachiation import io
from brachiation._core import simulate
from brachiation.config import JOINT_KEYS
from brachiation.errors import ConfigError
from brachiation.experiments.common import out_dir, write_json
from brachiation.export import export
from brachiation.identification import identify
from brachiation.logs import DEFAULT_ORDER, DEFAULT_WINDOW, Log

__all__ = ["identify_command", "identify_parser", "robot_toml"]

#: The ``[robot]`` keys :func:`robot_toml` writes: the general chain's keys a config reads (its
#: joint keys are the config's own list, so a new one is written without an edit here).
TOML_KEYS = ("placements", "tip_offset", "masses", "coms", "inertias", *JOINT_KEYS)


def identify_parser(sub, scenario_args, out) -> None:
    """Adds the ``identify`` sub-command to ``sub`` (the robot flags of ``scenario_args``)."""
    p = sub.add_parser(
        "identify", help="fit masses, inertias, friction and armature to joint logs (CSV/npz)"
    )
    p.add_argument("logs", nargs="+", metavar="LOG", help="logs (.csv, or .npz of Log.to_npz)")
    scenario_args(p)
    p.add_argument(
        "--columns",
        nargs="+",
        metavar="KEY=COLS",
        help="CSV columns: time=NAME q=A,B,… tau=C,… [qd=…] (default: time, pos1…posN, "
        "tau<j> for each actuated joint j, vel1…velN if present)",
    )
    p.add_argument(
        "--params", nargs="+", default=["all"], metavar="P", help="groups or names to fit (all)"
    )
    p.add_argument(
        "--window", type=float, default=DEFAULT_WINDOW, metavar="S", help="Savitzky–Golay window"
    )
    p.add_argument("--order", type=int, default=DEFAULT_ORDER, metavar="K", help="its order")
    p.add_argument(
        "--validate",
        metavar="LOG",
        help="held-out log for the prediction check (default: the last of several logs)",
    )
    out(p, "out/identify")


def _columns(spec, robot, header: list[str]) -> dict:
    """``Log.from_csv`` keywords from ``--columns`` (or the double-pendulum defaults)."""
    if spec is None:
        act = [j + 1 for j, a in enumerate(robot.actuated) if a]
        vel = [f"vel{i + 1}" for i in range(robot.n)]
        return {
            "time": "time",
            "q": [f"pos{i + 1}" for i in range(robot.n)],
            "tau": [f"tau{j}" for j in act],
            "qd": vel if all(v in header for v in vel) else None,
        }
    out = {"qd": None}
    for item in spec:
        key, sep, cols = item.partition("=")
        if not sep or key not in ("time", "q", "qd", "tau") or not cols:
            raise ConfigError(
                f"--columns: {item!r} is not KEY=COLS with KEY one of time, q, qd, tau"
            )
        names = [c.strip() for c in cols.split(",") if c.strip()]
        out[key] = names[0] if key == "time" else names
    for key in ("time", "q", "tau"):
        if key not in out:
            raise ConfigError(f"--columns needs {key}=…")
    return out


def _read(path: str, spec, robot) -> Log:
    p = Path(path)
    if p.suffix == ".npz":
        return Log.from_npz(p)
    header: list[str] = []
    if p.is_file():
        with p.open(newline="", encoding="utf-8-sig", errors="replace") as f:
            header = [h.strip() for h in next(csv.reader(f), [])]
    return Log.from_csv(p, **_columns(spec, robot, header))


def robot_toml(robot) -> str:
    """``robot`` as a TOML ``[robot]`` table that :func:`brachiation.config.load` reads back
    into an equal robot (floats written with Python's shortest round-trip ``repr``)."""
    d = robot.to_dict()

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int | float):
            return repr(float(v))
        return "[" + ", ".join(value(x) for x in v) + "]"

    lines = ["# The identified robot (brachiation identify). SI units.", "[robot]"]
    lines += [f"{k} = {value(d[k])}" for k in TOML_KEYS]
    return "\n".join(lines) + "\n"


def _table_csv(result) -> str:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["name", "prior", "value", "std_error", "identifiable", "fitted", "base"])
    for r in result.parameters:
        se = "" if math.isnan(r.std_error) else repr(r.std_error)
        w.writerow([r.name, repr(r.prior), repr(r.value), se, r.identifiable, r.fitted, r.base])
    return buf.getvalue()


def _figure(result, log: Log, validation, horizon: float):
    # local: plots imports matplotlib (+0.7 s at every CLI start)
    from brachiation import plots

    plt = plots.plt

    n = log.n
    fig, axes = plt.subplots(n + 1, 1, figsize=(7.0, 1.8 * (n + 1)), sharex=False)
    dt = log.dt()
    qs, qd, _ = log.derivatives(result.window, result.order)
    if log.qd is not None:
        qd = log.qd
    steps = max(1, round(horizon / dt))
    starts = range(0, len(log) - steps - 1, max(steps, 1))
    for j in range(n):
        ax = axes[j]
        ax.plot(log.t, log.q[:, j], "k", lw=1.2, label="log")
        for k, s in enumerate(starts):
            x0 = np.concatenate([qs[s], qd[s]])
            tt = log.t[s : s + steps + 1]
            for robot, style, name in (
                (result.robot, "C0", "identified"),
                (result.prior, "C3--", "prior"),
            ):
                x = simulate(robot, x0, log.tau[s : s + steps], dt)
                ax.plot(tt, x[:, j], style, lw=1.0, label=name if k == 0 else None)
        ax.set_ylabel(f"{log.names[j]} [rad]")
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(f"open-loop predictions over {horizon} s from the logged state")
    ax = axes[n]
    h = np.asarray(validation.horizons)
    ax.semilogy(h, 1e3 * validation.identified.mean(axis=1), "C0o-", label="identified")
    ax.semilogy(h, 1e3 * validation.prior.mean(axis=1), "C3s--", label="prior")
    ax.set_xlabel("horizon [s]")
    ax.set_ylabel("RMS error [mrad]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, plots


def identify_command(a, sc) -> int:
    """Runs ``brachiation identify`` with the parsed flags ``a`` and the scenario ``sc`` (its
    robot is the prior); writes ``robot.toml``, ``robot.urdf``, ``parameters.csv``,
    ``parameters.txt``, ``validation.json`` and ``prediction.png`` into ``--out``."""
    prior = sc.robot
    logs = [_read(p, a.columns, prior) for p in a.logs]
    if a.validate is not None:
        held = _read(a.validate, a.columns, prior)
        fit = logs
    elif len(logs) > 1:
        held, fit = logs[-1], logs[:-1]
    else:
        held, fit = logs[0], logs
    params = a.params[0] if len(a.params) == 1 else a.params
    result = identify(prior, fit, params=params, window=a.window, order=a.order)
    horizons = tuple(h for h in (0.05, 0.1, 0.2, 0.5) if h < 0.5 * held.duration) or (
        0.25 * held.duration,
    )
    validation = result.validate(held, horizons=horizons)
    out = out_dir(a.out)
    io.write_text(out / "robot.toml", robot_toml(result.robot))
    export(result.robot, "urdf", out / "robot.urdf")
    io.write_text(out / "parameters.csv", _table_csv(result))
    io.write_text(out / "parameters.txt", f"{result}\n\n{validation}\n")
    write_json(
        out / "validation.json",
        {
            "horizons_s": list(validation.horizons),
            "identified_rad": validation.identified.tolist(),
            "prior_rad": validation.prior.tolist(),
            "in_sample": a.validate is None and len(logs) == 1,
            "residual_rms_Nm": result.residual_rms.tolist(),
        },
    )
    fig, plots = _figure(result, held, validation, horizons[-1])
    plots.save(fig, out / "prediction.png")
    print(result)
    print(validation)
    print(
        f"wrote {out}/robot.toml, robot.urdf, parameters.csv, parameters.txt, "
        "validation.json, prediction.png"
    )
    return 0
