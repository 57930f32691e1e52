"""The tables of the results page, computed from ``benchmarks/results/*.json`` at build time.

Each table function takes ``load`` (file name → parsed JSON) and returns ``(rows, sources)``:
the first row is the header, every cell is reStructuredText. The paper's own figures (its text
and Table/Figure captions) are the only numbers written here; everything this project measured
is read from the files that ``brachiation demo|avoid|robustness|sweep|ladder``,
``benchmarks/*.py`` and ``examples/monte_carlo.py`` wrote.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from functools import cache
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"

Load = Callable[[str], dict]
Table = tuple[list[list[str]], list[str]]


@cache
def load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text("utf-8"))


def _mm(x: float) -> str:
    return f"{1e3 * x:+.2f}"


def _rate(k: int, n: int) -> str:
    """``k`` of ``n`` in % with its Wilson 95 % interval (the package's own, SciPy's)."""
    from brachiation.experiments.protocol import wilson

    lo, hi = wilson(k, n)
    return f"{100 * k / n:.0f} % ({100 * lo:.0f}–{100 * hi:.0f})"


def tracking(load: Load) -> Table:
    demo, mpc, plan = load("experiments.json")["demo"], load("mpc.json"), load("plan.json")
    p, r = demo["plan"], demo["run"]
    v = mpc["variants"]["default (20×1 ms, blocks 2+6+12, 9 vars)"]
    auto = plan["timings"]["auto"]
    ex, ey = r["final_tip_error_m"]
    rows = [
        ["", "paper", "plan (this project)", "MPC run (this project)"],
        [
            "final tip error x, y [mm]",
            "< 20",
            "0 (a constraint, verified < 1e-3)",
            f"{_mm(ex)}, {_mm(ey)}",
        ],
        [
            "torque range [N·m]",
            "[−2.5, +4]",
            f"[{p['tau_min_Nm']:+.2f}, {p['tau_max_Nm']:+.2f}]",
            f"[{r['tau_min_Nm']:+.2f}, {r['tau_max_Nm']:+.2f}]",
        ],
        ["energy E [J]", "5.27 (plan), 5.31 (MPC)", f"{p['energy_J']:.3f}", f"{r['energy_J']:.3f}"],
        ["absolute work E_abs [J]", "—", f"{p['energy_abs_J']:.3f}", f"{r['energy_abs_J']:.3f}"],
        ["cost Σ‖q̇‖² + 10‖τ‖²", "—", f"{p['cost']:.1f}", "—"],
        [
            "solve time",
            "< 200 ms (SNOPT)",
            f"{auto['first_solve_incl_build_s']:.2f} s first (incl. build), "
            f"{1e3 * auto['replan_warm_s']:.0f} ms warm re-plan",
            f"MPC step {v['step_median_us']:.0f} µs median, {v['step_p99_us']:.0f} µs p99",
        ],
    ]
    return rows, ["experiments.json", "mpc.json", "plan.json"]


def avoidance(load: Load) -> Table:
    d = load("experiments.json")["avoid"]
    rows = [
        [
            "",
            "cost",
            "E [J]",
            "E_abs [J]",
            "least clearance, plan [mm]",
            "least clearance, run [mm]",
        ]
    ]
    for name, m in d.items():
        rows.append(
            [
                name,
                f"{m['plan']['cost']:.0f}",
                f"{m['plan']['energy_J']:.3f}",
                f"{m['plan']['energy_abs_J']:.3f}",
                f"{1e3 * m['plan_min_clearance_m']:+.1f}",
                f"{1e3 * m['run_min_clearance_m']:+.1f}",
            ]
        )
    return rows, ["experiments.json"]


def robustness(load: Load) -> Table:
    d = load("experiments.json")["robustness"]
    rows = [
        [
            "controller",
            "first contact [s]",
            "final tip error [mm]",
            "largest [mm]",
            "disc speed after [m/s]",
        ]
    ]
    for c in d["controllers"]:
        rows.append(
            [
                c["controller"],
                f"{c['first_contact_s']:.3f}",
                f"{c['final_tip_error_mm']:.1f}",
                f"{c['max_tip_error_mm']:.1f}",
                f"{c['body_speed_after_m_s']:.2f}",
            ]
        )
    return rows, ["experiments.json"]


def replan_hitmap(load: Load) -> Table:
    d = load("hitmap.json")
    rows = [["controller", "hits recovered", "re-plans (applied)", "re-plan solve median / p95"]]
    for name, c in d["controllers"].items():
        applied = sum(r["replans_applied"] for r in d["cells"] if r["controller"] == name)
        solve = "—"
        if c["replan_solve_median_s"] is not None:
            med, p95 = 1e3 * c["replan_solve_median_s"], 1e3 * c["replan_solve_p95_s"]
            solve = f"{med:.0f} / {p95:.0f} ms"
        recovered = f"{c['recovered']} of {c['hits']}: {_rate(c['recovered'], c['hits'])}"
        rows.append([name, recovered, f"{c['replans']} ({applied})", solve])
    for name in d["controllers"]:
        counts = [r[name] for r in d.get("runs", [])]
        if len(counts) > 1:
            lo, hi = min(counts), max(counts)
            span = f"{lo}" if lo == hi else f"{lo}–{hi}"
            rows.append([f"{name}: over {len(counts)} runs", span, "", ""])
    load_1min = d["machine"]["load_1min"]
    rows.append(["measured at 1-minute load", f"{load_1min:.1f}", "", ""])
    return rows, ["hitmap.json"]


def replan_speed(load: Load) -> Table:
    s = load("replan.json")["summary"]
    rows = [
        ["from the hit map's post-impact states", "median", "p95", "verified"],
        [
            "warm ``Replanner.solve``",
            f"{1e3 * s['warm_median_s']:.0f} ms",
            f"{1e3 * s['warm_p95_s']:.0f} ms",
            f"{s['warm_success']} of {s['states']}",
        ],
        [
            "Rust ``Replanner(solver='rust')`` (RK4 knots)",
            f"{1e3 * s['rust_median_s']:.1f} ms",
            f"{1e3 * s['rust_p95_s']:.1f} ms",
            f"{s['rust_success']} of {s['states']}",
        ],
        [
            "its core solve alone (no Python checks)",
            f"{1e3 * s['rust_core_median_s']:.1f} ms",
            f"{1e3 * s['rust_core_p95_s']:.1f} ms",
            f"{s['rust_iterations_median']:.0f} DDP iterations (median)",
        ],
        [
            "IPOPT on the same RK4 transcription",
            f"{1e3 * s['rk4_ipopt_median_s']:.0f} ms",
            "",
            f"{s['rk4_ipopt_success']} of {s['states']}; Rust cost within "
            f"{100 * s['cost_gap_max']:.4f} % on {s['cost_gap_states']}",
        ],
        [
            "cold ``br.plan(..., T='free')``",
            f"{s['cold_median_s']:.2f} s",
            "",
            f"{s['cold_success']} of {s['states']}",
        ],
        ["cold ÷ warm (medians)", f"{s['ratio_of_medians']:.0f}×", "", ""],
    ]
    return rows, ["replan.json"]


def scaling(load: Load) -> Table:
    d = load("scaling.json")
    rows_ = [r for r in d["rows"] if "plan_failed" not in r]
    cols = [
        ("rollout_us_per_step", "RK4 rollout [µs/step]", 1.0, 2),
        ("mpc_step_median_us", "MPC step median [µs]", 1.0, 0),
        ("mpc_step_p99_us", "MPC step p99 [µs]", 1.0, 0),
        ("first_plan_s", "first plan [s]", 1.0, 2),
        ("warm_replan_s", "warm re-plan [ms]", 1e3, 0),
        ("rust_cold_s", "Rust solver, cold [ms]", 1e3, 1),
        ("rust_warm_s", "Rust solver, warm from the plan [ms]", 1e3, 1),
        ("nmpc_update_median_us", "NMPC update median [µs]", 1.0, 0),
        ("nmpc_update_p99_us", "NMPC update p99 [µs]", 1.0, 0),
    ]
    rows = [["", "grows as", *(f"n = {r['n']}" for r in rows_)]]
    for key, label, scale, digits in cols:
        cells = [f"{scale * r[key]:.{digits}f}" for r in rows_]
        rows.append([label, f"n^{d['exponents'][key]:.2f}", *cells])
    for r in d["rows"]:
        if "plan_failed" in r:
            rows.append(
                [f"n = {r['n']}", "no verified first plan", r["plan_failed"]]
                + [""] * (len(rows_) - 1)
            )
    return rows, ["scaling.json"]


def nmpc(load: Load) -> Table:
    d = load("nmpc.json")
    u, rp = d["updates"], d["replan"]
    hits = d["hits"]
    rows = [
        ["", "median", "p99 / p95", "outcome"],
        [
            f"NMPC update (shift, {d['settings']['iterations']} box-FDDP iteration, hand-over), "
            f"{u['count']} updates",
            f"{1e3 * u['median_s']:.2f} ms",
            f"{1e3 * u['p99_s']:.2f} ms (p99); max {1e3 * u['max_s']:.2f} ms",
            f"every {1e3 * d['settings']['period']:.0f} ms ({u['rate_hz']:.0f} Hz)",
        ],
    ]
    for solver, label in (("ipopt", "IPOPT"), ("rust", "Rust")):
        r = rp[solver]
        rows.append(
            [
                f"{label} re-plan from the NMPC runs' post-impact states",
                f"{1e3 * r['median_s']:.1f} ms",
                f"{1e3 * r['p95_s']:.1f} ms (p95)",
                f"{r['verified']} of {r['states']} verified; p95 ÷ NMPC update p99 = "
                f"{r['p95_s'] / u['p99_s']:.0f}×",
            ]
        )
    rows.append(
        [
            "hit map, NMPC: recovered / caught with ``grasp=``",
            "",
            "",
            f"{d['recovered']} of {hits}: {_rate(d['recovered'], hits)} / "
            f"{d['caught_with_grasp']} of {hits}",
        ]
    )
    for loss in d["losses"]:
        full, weak = loss["cold"][0], loss["cold"][1]
        full_txt = "infeasible"
        if full["feasible"]:
            peak = max(full["peak_torque_over_limit"])
            full_txt = f"T = {full['T_s']:.2f} s, peak torque ÷ limit {peak:.2f}"
        weak_txt = "a swing" if weak["feasible"] else "no swing (IPOPT: infeasible)"
        rows.append(
            [
                f"lost: point {loss['point']} at {loss['fraction']:.2f}; a cold plan 1 ms after "
                "the contact",
                "",
                "",
                f"full limits: {full_txt}; at the NMPC's {weak['torque_scale']:.0%} headroom: "
                f"{weak_txt}",
            ]
        )
    for r in d["load_runs"]:
        c = r["recovered"]
        rows.append(
            [
                f"hit map with {r['busy_processes']} busy processes (load {r['load_1min']:.1f})",
                "",
                "",
                f"NMPC {c['NMPC']}, IPOPT re-planning {c['MPC + re-planning']} of {hits}",
            ]
        )
    return rows, ["nmpc.json"]


MC_SCENARIOS = ("nominal", "mismatch", "noise", "delay", "push", "all", "all ×3")


def monte_carlo(load: Load) -> Table:
    d = load("monte_carlo.json")
    rows = [["controller", *MC_SCENARIOS]]
    for ctrl, by in d["summary"].items():
        cells = [
            f"{_rate(round(by[s]['success_rate'] * n), n)}, {by[s]['median_error_mm']:.1f} mm"
            for s, n in zip(
                MC_SCENARIOS, [1] + [d["trials"]] * (len(MC_SCENARIOS) - 1), strict=True
            )
        ]
        rows.append([ctrl, *cells])
    rows.append(["trials per scenario", "1", *[str(d["trials"])] * (len(MC_SCENARIOS) - 1)])
    for ctrl, by in d.get("replan_runs", {}).items():
        counts = [by[s] for s in MC_SCENARIOS]
        if len(counts[0]) > 1:
            cells = [f"{min(c)}" if min(c) == max(c) else f"{min(c)}–{max(c)}" for c in counts]
            rows.append([f"{ctrl}: successes over {len(counts[0])} runs", *cells])
    return rows, ["monte_carlo.json"]


def sweep(load: Load) -> Table:
    d = load("sweep.json")
    e, ea = d["E"], d["E_abs"]
    rows = [["r2", *[f"dT = {x:+.2f} s" for x in e["dT_s"]], "least E_abs at"]]
    for i, r2 in enumerate(e["r2"]):
        cells = []
        for j in range(len(e["dT_s"])):
            v, va = e["energy_J"][i][j], ea["energy_J"][i][j]
            ok = v is not None and not (isinstance(v, float) and math.isnan(v))
            cells.append(f"{v:+.2f} / {va:.2f}" if ok else "infeasible")
        rows.append([f"{r2:.2f}", *cells, f"dT = {ea['best_dT_per_r2_s'][i]:+.2f} s"])
    walls = d.get("wall_times_s", [d["wall_time_s"]])
    spread = ""
    if len(walls) > 1:
        spread = f" ({min(walls):.1f}–{max(walls):.1f} s over {len(walls)} runs)"
    wall = f"{d['wall_time_s']:.1f} s with {d['workers']} workers{spread}"
    rows.append(["wall time", wall, *[""] * (len(rows[0]) - 2)])
    return rows, ["sweep.json"]


def ladder(load: Load) -> Table:
    d = load("experiments.json")["ladder"]
    rows = [["swing", "bar [m]", "T [s]", "final tip error x, y [mm]", "E [J]", "E_abs [J]"]]
    for i, (s, bar) in enumerate(zip(d["swings"], d["bars"], strict=True)):
        ex, ey = s["final_tip_error_m"]
        rows.append(
            [
                str(i + 1),
                f"({bar[0]:.2f}, {bar[1]:.2f})",
                f"{s['T_s']:.3f}",
                f"{_mm(ex)}, {_mm(ey)}",
                f"{s['energy_J']:.3f}",
                f"{s['energy_abs_J']:.3f}",
            ]
        )
    t = d["total"]
    rows.append(
        [
            "all",
            "",
            f"{t['time_s']:.2f} (with settling)",
            "",
            f"{t['energy_J']:.2f}",
            f"{t['energy_abs_J']:.2f}",
        ]
    )
    return rows, ["experiments.json"]


def speed(load: Load) -> Table:
    d = load("dynamics.json")
    per = d["rollout_us_per_step"]
    rows = [["simulation, paper's robot, RK4 at 1 ms", "µs per step"]]
    for name, us in sorted(per.items(), key=lambda kv: kv[1]):
        rows.append([name, f"{us:.2f}"])
    return rows, ["dynamics.json"]


def agreement(load: Load) -> Table:
    d = load("dynamics.json")
    rows = [["compared", "largest absolute difference"]]
    for name, v in d["agreement_max_abs"].items():
        rows.append([name.replace("_", " "), f"{v:.1e}"])
    return rows, ["dynamics.json"]


def mpc_speed(load: Load) -> Table:
    d = load("mpc.json")
    rows = [
        [
            "MPC variant",
            "QP variables",
            "step median [µs]",
            "step p99 [µs]",
            "final tip error [mm]",
            "× real time",
        ]
    ]
    for name, v in d["variants"].items():
        err = math.hypot(*v["final_tip_error_mm"])
        rows.append(
            [
                name,
                str(v["n_variables"]),
                f"{v['step_median_us']:.0f}",
                f"{v['step_p99_us']:.0f}",
                f"{err:.2f}",
                f"{v['x_real_time']:.1f}",
            ]
        )
    return rows, ["mpc.json"]


def avoidance_pushes(load: Load) -> Table:
    d = load("avoidance_pushes.json")
    w = f"{d['tip_weight']:.0e}".replace("e+0", "e")
    names = {
        "mpc": "MPC",
        "mpc_rows": "MPC with clearance rows",
        "mpc_rows_w": f"MPC with clearance rows, W = {w}",
    }
    rows = [["controller", "runs touching", "least clearance [mm]", "step median / p99 [µs]"]]
    for key, label in names.items():
        c = d[key]
        rows.append(
            [
                label,
                f"{c['touches']} of {c['runs']}",
                f"{1e3 * min(c['min_clearance_m']):+.2f}",
                f"{c['step_median_us']:.0f} / {c['step_p99_us']:.0f}",
            ]
        )
    return rows, ["avoidance_pushes.json"]


def replan_limits(load: Load) -> Table:
    d = load("replan_limits.json")
    rows = [
        [
            "case",
            "MPC alone [mm]",
            "MPC + re-planning: recovered",
            "final error [mm] (speed [m/s]) per run",
        ]
    ]
    for c in d["cases"]:
        runs = c["runs"]
        rows.append(
            [
                c["case"],
                f"{c['mpc_alone_error_mm']:.0f}",
                f"{sum(r['recovered'] for r in runs)} of {len(runs)} runs",
                ", ".join(f"{r['final_error_mm']:.1f} ({r['final_speed_m_s']:.2f})" for r in runs),
            ]
        )
    return rows, ["replan_limits.json"]


def protocol(load: Load) -> Table:
    d = load("protocol.json")
    cats = list(d["levels"])
    rows = [["controller", *cats, "score"]]
    for ctrl, s in d["scores"].items():
        cells = [_rate(s["categories"][c]["caught"], s["categories"][c]["runs"]) for c in cats]
        lo, hi = s["wilson95"]
        rows.append([ctrl, *cells, f"**{100 * s['score']:.0f} %** ({100 * lo:.0f}–{100 * hi:.0f})"])
    for ctrl, s in d["without_compensation"].items():
        cells = [
            _rate(s["categories"][c]["caught"], s["categories"][c]["runs"])
            if c in s["categories"]
            else ""
            for c in cats
        ]
        rows.append([f"{ctrl}, no compensation", *cells, ""])
    rows.append(["levels", *[", ".join(d["levels"][c]) for c in cats], f"{d['seeds']} seeds"])
    return rows, ["protocol.json"]


TABLES: dict[str, Callable[[Load], Table]] = {
    "tracking": tracking,
    "avoidance": avoidance,
    "avoidance_pushes": avoidance_pushes,
    "robustness": robustness,
    "monte_carlo": monte_carlo,
    "protocol": protocol,
    "sweep": sweep,
    "ladder": ladder,
    "speed": speed,
    "agreement": agreement,
    "mpc_speed": mpc_speed,
    "replan_hitmap": replan_hitmap,
    "replan_speed": replan_speed,
    "replan_limits": replan_limits,
    "nmpc": nmpc,
    "scaling": scaling,
}
