# ruff: noqa: E501  (the templates are Markdown table rows, one README line each)
"""Rewrites the README's numeric blocks from ``benchmarks/results/*.json``.

A block sits between ``<!-- BEGIN NAME (benchmarks/readme_tables.py) -->`` and
``<!-- END NAME -->``; everything between is generated here from the results files, so the
README cannot drift from the measurements (``tests/test_readme_numbers.py`` fails when they
disagree). Run: ``python benchmarks/readme_tables.py`` (rewrites README.md) or ``--check``
(exit 1 naming the blocks that differ).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
README = ROOT / "README.md"
BLOCK = re.compile(
    r"(<!-- BEGIN (?P<name>[\w-]+) \(benchmarks/readme_tables\.py\) -->\n)(?P<body>.*?)"
    r"([ \t]*<!-- END (?P=name) -->)",
    re.S,
)


def load(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def num(x: float, digits: int, sign: bool = False) -> str:
    """``x`` with ``digits`` decimals, a typographic minus (and ``+`` with ``sign``)."""
    s = f"{x:+.{digits}f}" if sign else f"{x:.{digits}f}"
    return s.replace("-", "−")


def tracking() -> str:
    e, p, m = load("experiments")["demo"], load("plan"), load("mpc")
    plan, run = e["plan"], e["run"]
    ex, ey = (1e3 * v for v in run["final_tip_error_m"])
    t = p["timings"]["auto"]
    v = next(iter(m["variants"].values()))
    return f"""| | paper | plan (this project) | MPC run (this project) |
|---|---|---|---|
| final tip error x, y | < 20 mm | 0 (constraint, verified < 1e-6 m) | **{num(ex, 2)} mm, {num(ey, 2)} mm** |
| torque range | [−2.5, +4] N·m | [{num(plan["tau_min_Nm"], 2)}, {num(plan["tau_max_Nm"], 2, True)}] N·m | [{num(run["tau_min_Nm"], 2)}, {num(run["tau_max_Nm"], 2, True)}] N·m |
| energy E = Σ∫q̇ᵢτᵢ dt | 5.27 J (plan), 5.31 J (MPC) | **{num(plan["energy_J"], 3)} J** | {num(run["energy_J"], 3)} J |
| absolute work E_abs = Σ∫\\|q̇ᵢτᵢ\\| dt | — | {num(plan["energy_abs_J"], 3)} J | {num(run["energy_abs_J"], 3)} J |
| cost Σ‖q̇‖² + 10‖τ‖² | — | {plan["cost"]:.1f} | — |
| solve time | < 200 ms (SNOPT, C++) | {t["first_solve_incl_build_s"]:.2f} s first (incl. NLP build), **{1e3 * t["replan_warm_s"]:.0f} ms** warm re-plan | MPC step {v["step_median_us"]:.0f} µs median, {v["step_p99_us"]:.0f} µs p99 |
"""


def avoidance() -> str:
    a = load("experiments")["avoid"]
    rows = []
    for key, label, note in (
        ("without avoidance", "without the constraint", " (hits the disc)"),
        ("with avoidance", "with it", " (= margin)"),
    ):
        r = a[key]
        cp, cr = 1e3 * r["plan_min_clearance_m"], 1e3 * r["run_min_clearance_m"]
        rows.append(
            f"| {label} | {r['plan']['cost']:.0f} | {num(r['plan']['energy_J'], 3)} J | "
            f"{num(r['plan']['energy_abs_J'], 3)} J | **{num(cp, 1, True)} mm**{note} | "
            f"{num(cr, 1, True)} mm |"
        )
    head = (
        "| | cost | E | E_abs | least clearance, plan on the 1 ms grid | least clearance, "
        "MPC run |\n|---|---|---|---|---|---|\n"
    )
    return head + "\n".join(rows) + "\n"


def avoidance_pushes() -> str:
    a = load("avoidance_pushes")
    rows = []
    for key, label in (("mpc", "MPC"), ("mpc_rows", "MPC + clearance rows")):
        r = a[key]
        rows.append(
            f"| {label} | **{r['touches']} of {r['runs']}** | "
            f"{num(1e3 * min(r['min_clearance_m']), 2, True)} mm | {r['fallbacks']} | "
            f"{r['step_median_us']:.1f} µs | {r['step_p99_us']:.0f} µs |"
        )
    load1 = a["machine"]["loadavg_before"][0]
    head = (
        "| pushed runs (10–40 N, 10 ms) | touch the disc | least clearance | QP fallbacks | "
        "step median | step p99 |\n|---|---|---|---|---|---|\n"
    )
    return head + "\n".join(rows) + f"\n\n(load average {load1:.1f} on 2 shared cores)\n"


def robustness() -> str:
    r = load("experiments")["robustness"]["controllers"]
    out = [
        "| controller | first contact | final tip error | largest tip error | disc speed after |",
        "|---|---|---|---|---|",
    ]
    for i, c in enumerate(r):
        name, err = c["controller"], f"{c['final_tip_error_mm']:.1f} mm"
        if i == 0:
            name, err = f"**{name}**", f"**{err}**"
        out.append(
            f"| {name} | {c['first_contact_s']:.3f} s | {err} | {c['max_tip_error_mm']:.1f} mm | "
            f"{c['body_speed_after_m_s']:.2f} m/s |"
        )
    return "\n".join(out) + "\n"


def robustness_tip() -> str:
    r = {c["controller"]: c for c in load("experiments")["robustness_tip"]["controllers"]}
    mpc, lqr = r["MPC"]["final_tip_error_mm"], r["TVLQR"]["final_tip_error_mm"]
    rp = r["MPC + re-planning"]
    return (
        "A disc on the *tip's* path (`brachiation robustness --hit-point 4`) is hit at 4 m/s: "
        f"tracking\nalone does not recover within the swing (MPC {mpc:.0f} mm, TVLQR {lqr:.0f} "
        "mm); with re-planning inside the\nloop the tip ends "
        f"{rp['final_tip_error_mm']:.1f} mm from the bar, {rp['t_end_s']:.3f} s after the start "
        f"({rp['replans']} re-plan{'s' if rp['replans'] != 1 else ''}).\n"
    )


def replan_hitmap() -> str:
    h = load("hitmap")
    out = [
        "| controller | hits recovered | re-plans (applied) | re-plan solve median / p95 |",
        "|---|---|---|---|",
    ]
    for name, c in h["controllers"].items():
        cells = [r for r in h["cells"] if r["controller"] == name]
        applied = sum(r["replans_applied"] for r in cells)
        solve = "—"
        if c["replan_solve_median_s"] is not None:
            solve = (
                f"{1e3 * c['replan_solve_median_s']:.0f} / {1e3 * c['replan_solve_p95_s']:.0f} ms"
            )
        rec = f"{c['recovered']} of {c['hits']}"
        if "re-planning" in name and name.startswith("MPC"):
            name, rec = f"**{name}**", f"**{rec}**"
        out.append(f"| {name} | {rec} | {c['replans']} ({applied}) | {solve} |")
    load_1min = h["machine"]["load_1min"]
    out.append(
        f"\n(2 worker processes, 1-minute load {load_1min:.1f} on {h['machine']['cpus']} cores.)"
    )
    return "\n".join(out) + "\n"


def replan_speed() -> str:
    s = load("replan")["summary"]
    return f"""| re-plan from the hit map's {s["states"]} post-impact states | median | p95 | verified |
|---|---|---|---|
| **warm** `Replanner.solve` (free T, built NLPs) | **{1e3 * s["warm_median_s"]:.0f} ms** | {1e3 * s["warm_p95_s"]:.0f} ms | {s["warm_success"]} of {s["states"]} |
| cold `br.plan(..., T="free")`, every guess | {s["cold_median_s"]:.2f} s | — | {s["cold_success"]} of {s["states"]} |
| cold ÷ warm | **{s["ratio_of_medians"]:.0f}×** (medians), ≥ {s["ratio_min"]:.0f}× per state | | |

(1-minute load {load("replan")["machine"].get("load_1min", float("nan")):.1f} on {load("replan")["machine"]["cpus"]} cores; target p95 ≤ 50 ms.)
"""


def monte_carlo() -> str:
    mc = load("monte_carlo")
    scen = ("nominal", "mismatch", "noise", "delay", "push", "all", "all ×3")
    out = ["| controller | " + " | ".join(scen) + " |", "|---" * (len(scen) + 1) + "|"]
    for ctrl, by in mc["summary"].items():
        cells = [
            f"{100 * by[s]['success_rate']:.0f} % ({by[s]['median_error_mm']:.1f})" for s in scen
        ]
        out.append(f"| {ctrl} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def speed_sim() -> str:
    d = load("dynamics")["rollout_us_per_step"]
    return f"""| simulation, paper's robot, RK4 at 1 ms | µs per step |
|---|---|
| **brachiation `simulate`**, 2000-step rollout | **{d["brachiation simulate (Python binding)"]:.2f}** |
| MuJoCo 4.0 `rollout` (C loop), RK4 | {d["MuJoCo rollout (C loop)"]:.1f} |
| MuJoCo 4.0 `mj_step` in a Python loop, RK4 | {d["MuJoCo mj_step loop (Python)"]:.1f} |
| Pinocchio 4.1 `aba` ×4 + RK4 in Python | {d["Pinocchio aba + RK4 loop (Python)"]:.1f} |

The rollout is **{load("dynamics")["rollout_speedup_vs_mujoco"]:.0f}× faster than MuJoCo's RK4** (target ≥ 10×).
"""


def speed_plan() -> str:
    t = load("plan")["timings"]
    a = t["auto"]
    return f"""| planner, tracking swing | wall time |
|---|---|
| first solve incl. NLP build (fatrop, 3 initial guesses) | {a["first_solve_incl_build_s"]:.2f} s |
| re-plan, cold, all 3 guesses | {1e3 * a["replan_cold_all_guesses_s"]:.0f} ms |
| **re-plan, warm-started** (target ≤ 100 ms; paper < 200 ms with SNOPT) | **{1e3 * a["replan_warm_s"]:.0f} ms** |
| plain CasADi Opti, same NLP, built and solved from scratch | {1e3 * t["opti_from_scratch"]["solve_incl_build_s"]:.0f} ms |
| Drake DirectCollocation, 151 knots, IPOPT (MEASUREMENTS.md) | 10.9 s |
"""


def speed_mpc() -> str:
    m = load("mpc")
    v = list(m["variants"].values())
    d, unblocked = v[0], m["variants"]["unblocked (20×1 ms, 60 vars)"]
    q = m["same_qps_default"]
    return f"""| MPC (20 × 1 ms horizon, 3 input blocks = 9 QP variables) | |
|---|---|
| **step: linearise + condense + Clarabel solve**, median / p99 (targets 100 / 300 µs) | **{d["step_median_us"]:.0f} µs / {d["step_p99_us"]:.0f} µs** |
| of which the Clarabel solve | {d["qp_median_us"]:.0f} µs |
| same QPs from Python: quadprog / Clarabel's Python package (wall) | {q["quadprog_python_us"]:.0f} µs / {q["clarabel_python_wall_us"]:.0f} µs |
| unblocked (60 variables), Rust step median | {unblocked["step_median_us"]:.0f} µs |
| **whole closed-loop swing** ({round(d["swing_T_s"] / 0.001)} steps) against real time (target ≥ 10×) | **{d["x_real_time"]:.1f}×** |
"""


def sweep_table() -> str:
    s = load("sweep")
    r2s, dTs = s["E_abs"]["r2"], s["E_abs"]["dT_s"]
    cells = {(c["r2"], c["dT_s"]): c for c in s["cells"]}
    head = "| E_abs [J] | " + " | ".join(f"dT = {num(d, 2, True)} s" for d in dTs) + " |"
    out = [head, "|---" * (len(dTs) + 1) + "|"]
    for r in r2s:
        row = []
        for d in dTs:
            c = cells[(r, d)]
            row.append(f"{c['energy_abs_J']:.2f}" if c["success"] else "infeasible")
        out.append(f"| r2 = {r:.2f} | " + " | ".join(row) + " |")
    failed = sum(not c["success"] for c in s["cells"])
    out.append("")
    out.append(
        f"The 5 × 5 sweep took **{s['wall_time_s']:.1f} s** with {s['workers']} worker "
        f"processes on this 2-core machine (load average {s['machine']['load_average'][0]:.1f} "
        f"at the end); {failed} of {len(s['cells'])} cells have no verified plan."
    )
    return "\n".join(out) + "\n"


def sweep_t_star() -> str:
    ts = load("sweep")["T_star_s"]
    return "   T* = " + ", ".join(f"{t:.3f}" for t in ts) + " s\n"


def scaling() -> str:
    s = load("scaling")
    out = [
        "| links n | rollout µs/step | MPC step median / p99 µs | first plan s | warm re-plan ms |",
        "|---|---|---|---|---|",
    ]
    for r in s["rows"]:
        out.append(
            f"| {r['n']} | {r['rollout_us_per_step']:.2f} | {r['mpc_step_median_us']:.0f} / "
            f"{r['mpc_step_p99_us']:.0f} | {r['first_plan_s']:.2f} | {1e3 * r['warm_replan_s']:.0f} |"
        )
    k = s["exponents"]
    b = s["budget"]
    med = b["median_first_n_over"]
    p99 = b["p99_first_n_over"]
    budget = (
        "the MPC step's median leaves the 1 kHz budget (1000 µs) "
        + (f"at n = {med}" if med is not None else f"beyond n = {s['rows'][-1]['n']}")
        + f" (the fit reaches it at n ≈ {b['median_fit_reaches_budget_at_n']:.0f}), its p99 "
        + (f"at n = {p99}" if p99 is not None else "nowhere in the range")
    )
    out += [
        "",
        f"Fitted growth (least squares in log-log): rollout ∝ n^{k['rollout_us_per_step']:.2f}, "
        f"MPC step median ∝ n^{k['mpc_step_median_us']:.2f}, p99 ∝ n^{k['mpc_step_p99_us']:.2f}, "
        f"first plan ∝ n^{k['first_plan_s']:.2f}, warm re-plan ∝ n^{k['warm_replan_s']:.2f}; "
        f"{budget}. Measured with load average {s['machine']['load_average'][0]:.1f} on 2 cores (other "
        "jobs running): the p99 column is dominated by preemption, the medians are the figures "
        "to read.",
    ]
    return "\n".join(out) + "\n"


BLOCKS = {
    "tracking": tracking,
    "avoidance": avoidance,
    "avoidance-pushes": avoidance_pushes,
    "robustness": robustness,
    "robustness-tip": robustness_tip,
    "monte-carlo": monte_carlo,
    "replan-hitmap": replan_hitmap,
    "replan-speed": replan_speed,
    "sweep": sweep_table,
    "sweep-t-star": sweep_t_star,
    "speed-sim": speed_sim,
    "speed-plan": speed_plan,
    "speed-mpc": speed_mpc,
    "scaling": scaling,
}


def render(text: str) -> tuple[str, list[str]]:
    """``text`` with every marked block regenerated; and the names of the blocks found."""
    names = []

    def sub(m):
        names.append(m["name"])
        if m["name"] not in BLOCKS:
            raise KeyError(f"README block {m['name']!r} has no generator in {__file__}")
        return m.group(1) + BLOCKS[m["name"]]() + m.group(4)

    return BLOCK.sub(sub, text), names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 on a difference")
    a = ap.parse_args(argv)
    text = README.read_text()
    new, names = render(text)
    if a.check:
        old_blocks = {m["name"]: m["body"] for m in BLOCK.finditer(text)}
        new_blocks = {m["name"]: m["body"] for m in BLOCK.finditer(new)}
        bad = [k for k in names if old_blocks[k] != new_blocks[k]]
        if bad:
            print(f"README blocks out of date with benchmarks/results: {bad}", file=sys.stderr)
            return 1
        print(f"README blocks {names} agree with benchmarks/results")
        return 0
    README.write_text(new)
    print(f"rewrote README blocks {names}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
