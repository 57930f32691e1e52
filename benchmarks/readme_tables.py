# ruff: noqa: E501  (the templates are Markdown table rows, one README line each)
"""Rewrites the README's numeric block (the front page's short results table) from
``benchmarks/results/*.json``; every other table is on the docs' results page, which reads the
same files at build time.

A block sits between ``<!-- BEGIN NAME (benchmarks/readme_tables.py) -->`` and
``<!-- END NAME -->``; everything between is generated here from the results files, so the
README cannot drift from the measurements (``tests/test_readme_numbers.py`` fails when they
disagree). Run: ``python benchmarks/readme_tables.py`` (rewrites README.md) or ``--check``
(exit 1 naming the blocks that differ).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from brachiation.config import LOW_TIP_WEIGHT_ROW
from brachiation.experiments.protocol import wilson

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


def summary() -> str:
    """The front page's short table: one line per result, the rest is on the results page."""
    e, mc, plan, dyn = load("experiments"), load("monte_carlo"), load("plan"), load("dynamics")
    demo, avoid = e["demo"], e["avoid"]
    rob = {c["controller"]: c for c in e["robustness"]["controllers"]}
    tip = {c["controller"]: c for c in e["robustness_tip"]["controllers"]}
    hm = load("hitmap")
    err = 1e3 * math.hypot(*demo["run"]["final_tip_error_m"])
    clear = [
        1e3 * avoid[k]["plan_min_clearance_m"] for k in ("with avoidance", "without avoidance")
    ]
    per_step = dyn["rollout_us_per_step"]
    rec = {k: c["recovered"] for k, c in hm["controllers"].items()}
    hits = {k: c["hits"] for k, c in hm["controllers"].items()}
    ci = {k: rate(rec[k], hits[k]).split(" ", 2)[2][:-1] + " %)" for k in rec}  # "(lo–hi %)"
    spread = [r["MPC + re-planning"] for r in hm.get("runs", [])]
    if len(spread) > 1:
        same = min(spread) == max(spread)
        spread = (
            f" (in each of {len(spread)} runs)"
            if same
            else f" ({min(spread)}–{max(spread)} over {len(spread)} runs)"
        )
    else:
        spread = ""
    sw = load("sweep")
    walls = sw.get("wall_times_s", [sw["wall_time_s"]])
    walls = (
        f" ({min(walls):.1f}–{max(walls):.1f} s over {len(walls)} runs)" if len(walls) > 1 else ""
    )
    replanning = ("MPC + re-planning", LOW_TIP_WEIGHT_ROW)

    def mc_rate(c: str, scenario: str) -> str:
        k = round(mc["summary"][c][scenario]["success_rate"] * mc["trials"])
        return rate(k, mc["trials"])

    stress = " / ".join(mc_rate(c, "all ×3") for c in ("MPC", *replanning, "NMPC"))
    counts = [mc.get("replan_runs", {}).get(c, {}).get("all ×3", []) for c in replanning]
    if all(len(n) > 1 for n in counts):
        spans = [f"{min(n)}" if min(n) == max(n) else f"{min(n)}–{max(n)}" for n in counts]
        stress += f" (successes over {len(counts[0])} runs: {' / '.join(spans)} of {mc['trials']})"
    gm = load("general_model")
    gm_ratio = gm["ratio_general_over_original"]
    gm_med = gm["median"]
    tr = load("transcription")["summary"]
    pushed = load("avoidance_pushes")
    plain, rows, low_w = pushed["mpc"], pushed["mpc_rows"], pushed["mpc_rows_w"]
    w_label = f"{pushed['tip_weight']:.0e}".replace("e+0", "e")
    rp = load("replan")["summary"]
    nm = load("nmpc")
    nm_u, nm_rp = nm["updates"], nm["replan"]
    nm_loads = sorted({r["recovered"]["NMPC"] for r in nm["load_runs"]})
    nm_loads = "–".join(str(k) for k in nm_loads) if nm_loads else "—"
    score = load("protocol")["scores"]
    proto = " / ".join(
        f"{100 * score[c]['score']:.0f} %" for c in ("MPC", "MPC + re-planning", "TVLQR")
    )
    return f"""| | paper | this project |
|---|---|---|
| tracking: final tip error, MPC at 1 kHz | < 20 mm | **{err:.2f} mm** |
| tracking: planned energy E / absolute work E_abs | 5.27 J / — | {num(demo["plan"]["energy_J"], 3)} J / {demo["plan"]["energy_abs_J"]:.3f} J |
| obstacle: least clearance of the plan, with / without avoidance | clear / hits | {num(clear[0], 1, True)} mm / {num(clear[1], 1, True)} mm |
| hit by a free 0.4 kg disc: final tip error, MPC / TVLQR | < 20 mm | **{rob["MPC"]["final_tip_error_mm"]:.1f} mm** / {rob["TVLQR"]["final_tip_error_mm"]:.1f} mm |
| the disc on the tip's path (`--hit-point 4`): MPC / MPC + re-planning | — | {tip["MPC"]["final_tip_error_mm"]:.0f} mm / {tip["MPC + re-planning"]["final_tip_error_mm"]:.1f} mm |
| hit map, 24 hits recovered (Wilson 95 %): MPC / MPC + re-planning (load {hm["machine"]["load_1min"]:.1f}) | — | {rec["MPC"]} {ci["MPC"]} / **{rec["MPC + re-planning"]}** {ci["MPC + re-planning"]}{spread} |
| obstacle scenario, {rows["runs"]} pushed runs touching the disc: MPC / with clearance rows / rows and W = {w_label} | — | {plain["touches"]} / {rows["touches"]} / **{low_w["touches"]}** (step {low_w["step_median_us"]:.0f} µs median) |
| Monte-Carlo, all disturbances at once: MPC success ({mc["trials"]} trials, Wilson 95 %) | — | {mc_rate("MPC", "all")} |
| Monte-Carlo "all ×3": MPC / MPC + re-planning / {LOW_TIP_WEIGHT_ROW} / NMPC | — | {stress} |
| the 5 × 5 energy sweep, warm-started, {sw["workers"]} worker processes: wall time (load {sw["machine"]["load_average"][0]:.1f}) | — | **{sw["wall_time_s"]:.1f} s**{walls} |
| planner: warm re-plan | < 200 ms (SNOPT) | **{1e3 * plan["timings"]["auto"]["replan_warm_s"]:.0f} ms** |
| re-plan from the hit map's 24 post-impact states, median / p95 (verified): IPOPT / Rust solver (its core solve alone) | — | {1e3 * rp["warm_median_s"]:.0f} / {1e3 * rp["warm_p95_s"]:.0f} ms ({rp["warm_success"]}) / **{1e3 * rp["rust_median_s"]:.1f} / {1e3 * rp["rust_p95_s"]:.1f} ms** ({rp["rust_success"]}; {1e3 * rp["rust_core_median_s"]:.1f} / {1e3 * rp["rust_core_p95_s"]:.1f} ms), cost = IPOPT's on the same transcription to {100 * rp["cost_gap_max"]:.4f} % |
| NMPC (`br.NMPC`, one box-FDDP iteration every 5 ms): update median / p99, and IPOPT's re-plan p95 from the same post-impact states | — | **{1e3 * nm_u["median_s"]:.2f} / {1e3 * nm_u["p99_s"]:.2f} ms** vs {1e3 * nm_rp["ipopt"]["p95_s"]:.0f} ms ({nm["ipopt_p95_over_update_p99"]:.0f}×) |
| hit map with the NMPC: recovered / caught with `grasp=` / recovered with 0–{max((r["busy_processes"] for r in nm["load_runs"]), default=0)} busy processes | — | **{nm["recovered"]}** / {nm["caught_with_grasp"]} of {nm["hits"]} / {nm_loads} in each of {len(nm["load_runs"])} runs |
| RK4 rollout, µs per step: this / MuJoCo's C rollout | — | {per_step["brachiation simulate (Python binding)"]:.2f} / {per_step["MuJoCo rollout (C loop)"]:.2f} ({dyn["rollout_speedup_vs_mujoco"]:.0f}×) |
| general planar chain vs the rods-only core, paper robot: RK4 µs/step / MPC step median µs | — | {gm_med["general"]["rollout_us_per_step"]:.3f} vs {gm_med["original"]["rollout_us_per_step"]:.3f} (×{gm_ratio["rollout_us_per_step"]:.2f}) / {gm_med["general"]["mpc_step_median_us"]:.1f} vs {gm_med["original"]["mpc_step_median_us"]:.1f} (×{gm_ratio["mpc_step_median_us"]:.2f}) |
| robustness protocol (the double-pendulum benchmark's 6 categories): score, MPC / MPC + re-planning / TVLQR | — | {proto} |
| transcriptions over 2-, 3-, 4-, 5-link chains × 3 swing times: tracked tip error median / max, trapezoidal vs paper | — | {tr["trapezoidal"]["median_tip_error_mm"]:.2f} / {tr["trapezoidal"]["max_tip_error_mm"]:.2f} mm vs {tr["paper"]["median_tip_error_mm"]:.2f} / {tr["paper"]["max_tip_error_mm"]:.1f} mm |
"""


SCALING = {
    "rollout_us_per_step": ("RK4 rollout", "µs/step", 1.0, 2),
    "mpc_step_median_us": ("MPC step, median", "µs", 1.0, 0),
    "mpc_step_p99_us": ("MPC step, p99", "µs", 1.0, 0),
    "first_plan_s": ("first plan", "s", 1.0, 2),
    "warm_replan_s": ("warm re-plan", "ms", 1e3, 0),
    "rust_cold_s": ("Rust solver, cold", "ms", 1e3, 1),
    "rust_warm_s": ("Rust solver, warm from the plan", "ms", 1e3, 1),
    "nmpc_update_median_us": ("NMPC update, median", "µs", 1.0, 0),
    "nmpc_update_p99_us": ("NMPC update, p99", "µs", 1.0, 0),
}


def scaling() -> str:
    """How the cost grows with the chain (``scaling.json`` of ``benchmarks/bench_scaling.py``)."""
    d = load("scaling")
    rows = [r for r in d["rows"] if "plan_failed" not in r]
    ns = [r["n"] for r in rows]
    head = " | ".join(f"n = {n}" for n in ns)
    out = [f"| | grows as | {head} |", "|---|---|" + "---|" * len(ns)]
    for key, (label, unit, scale, digits) in SCALING.items():
        cells = " | ".join(f"{scale * r[key]:.{digits}f}" for r in rows)
        out.append(f"| {label} [{unit}] | n^{d['exponents'][key]:.1f} | {cells} |")
    b = d["budget"]
    failed = [r["n"] for r in d["rows"] if "plan_failed" in r]
    med, p99 = b["median_first_n_over"], b["p99_first_n_over"]
    over = (
        f"by the median step from n = {med}"
        if med
        else f"by the p99 step from n = {p99}"
        if p99
        else f"by neither the median nor the p99 step up to n = {max(ns)}"
    )
    note = (
        f"The 1 kHz budget (1000 µs) is left {over}; the fitted median reaches it at "
        f"n ≈ {b['median_fit_reaches_budget_at_n']:.0f} (load {d['machine']['load_average'][0]:.1f})."
    )
    if failed:
        note += f" No verified first plan for n = {', '.join(map(str, failed))} (left out)."
    return "\n".join(out) + "\n\n" + note + "\n"


def rate(k: int, n: int) -> str:
    """``k`` of ``n`` as a percentage with its Wilson 95 % interval."""
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.0f} % ({100 * lo:.0f}–{100 * hi:.0f})"


def protocol() -> str:
    """The robustness protocol's score table (``protocol.json`` of ``benchmarks/protocol.py``)."""
    d = load("protocol")
    cats = list(d["levels"])
    out = [
        "| controller | " + " | ".join(cats) + " | score |",
        "|---|" + "---|" * (len(cats) + 1),
    ]
    for ctrl, s in d["scores"].items():
        cells = [rate(c["caught"], c["runs"]) for c in (s["categories"][k] for k in cats)]
        lo, hi = s["wilson95"]
        score = f"**{100 * s['score']:.0f} %** ({100 * lo:.0f}–{100 * hi:.0f})"
        out.append(f"| {ctrl} | " + " | ".join(cells) + f" | {score} |")
    off = d["without_compensation"]

    def falls(cat: str) -> str:
        return ", ".join(
            f"{ctrl} {rate(s['categories'][cat]['caught'], s['categories'][cat]['runs'])}"
            for ctrl, s in off.items()
        )

    levels = sum(len(v) for v in d["levels"].values())
    note = (
        f"{levels} levels × {d['seeds']} seeds per controller (success: the bar caught; in "
        "brackets the Wilson 95 % interval). Without the compensation (the prediction over the "
        "delay and the inversion of the motors' known response) the delay category falls to "
        f"{falls('delay')}, and the torque-response category is {falls('torque response')}."
    )
    return "\n".join(out) + "\n\n" + note + "\n"


BLOCKS = {"summary": summary, "scaling": scaling, "protocol": protocol}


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
