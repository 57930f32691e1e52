"""The README's numbers are the measurements: its marked blocks are generated from
``benchmarks/results/*.json`` (and must agree with them), and the program reproduces those
files at tolerances a few times the run-to-run spread (the runs are deterministic: seeded noise,
a fixed plan; the tolerances leave room for another CPU's floating-point rounding)."""

import csv
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import brachiation as br

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # so that worker processes find its functions by name
    spec.loader.exec_module(mod)
    return mod


def _results(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def test_readme_blocks_agree_with_the_results_files():
    tables = _module(ROOT / "benchmarks" / "readme_tables.py", "readme_tables")
    text = (ROOT / "README.md").read_text()
    new, names = tables.render(text)
    assert set(names) == set(tables.BLOCKS), "every generator has its README block"
    old = {m["name"]: m["body"] for m in tables.BLOCK.finditer(text)}
    for m in tables.BLOCK.finditer(new):
        assert old[m["name"]] == m["body"], f"README block {m['name']!r} differs from the JSON"


def test_the_dynamics_timings_are_of_this_tree_on_a_quiet_machine():
    """The binding timings beside MuJoCo's and Pinocchio's are of the code in this tree: the
    stored digest of the sources the extension is built from must be the tree's (a file timed
    on a build before the conversion fast path once said 3.4 µs for a 1.4 µs call)."""
    provenance = _module(ROOT / "benchmarks" / "provenance.py", "provenance")
    stamp = _results("dynamics")["provenance"]
    assert stamp["source_digest"] == provenance.source_digest(), (
        "benchmarks/results/dynamics.json timed another build of the core: re-run "
        "`python benchmarks/bench_dynamics.py` and `python benchmarks/readme_tables.py`"
    )
    assert stamp["quiet"], f"timed under load {stamp['load_before']} → {stamp['load_after']}"


def test_the_source_digest_sees_every_rust_edit(tmp_path):
    provenance = _module(ROOT / "benchmarks" / "provenance.py", "provenance")
    (tmp_path / "rust").mkdir()
    for name in ("Cargo.toml", "Cargo.lock"):
        (tmp_path / name).write_text(name)
    (tmp_path / "rust" / "lib.rs").write_text("fn f() {}\n")
    before = provenance.source_digest(tmp_path)
    (tmp_path / "rust" / "lib.rs").write_text("fn f() { }\n")
    assert provenance.source_digest(tmp_path) != before
    (tmp_path / "rust" / "lib.rs").write_text("fn f() {}\n")
    assert provenance.source_digest(tmp_path) == before
    # A module in a subfolder counts; the integration tests and benches are not the extension.
    (tmp_path / "rust" / "ocp").mkdir()
    (tmp_path / "rust" / "ocp" / "mod.rs").write_text("fn g() {}\n")
    with_module = provenance.source_digest(tmp_path)
    assert with_module != before
    for folder in ("tests", "benches"):
        (tmp_path / "rust" / folder).mkdir()
        (tmp_path / "rust" / folder / "t.rs").write_text("#[test] fn t() {}\n")
    assert provenance.source_digest(tmp_path) == with_module


def test_a_changed_result_changes_the_readme(monkeypatch):
    tables = _module(ROOT / "benchmarks" / "readme_tables.py", "readme_tables")
    real = tables.load

    def drifted(name):
        d = real(name)
        if name == "dynamics":
            d["rollout_us_per_step"]["brachiation simulate (Python binding)"] = 0.37
        return d

    monkeypatch.setattr(tables, "load", drifted)
    text = (ROOT / "README.md").read_text()
    assert tables.render(text)[0] != text


@pytest.fixture(scope="module")
def mc():
    return _module(ROOT / "examples" / "monte_carlo.py", "monte_carlo")


def test_seeded_reduced_monte_carlo_reproduces_the_study(mc):
    # The first 3 trials of two scenarios, for every controller, against the rows of the
    # 50-trial study (each trial draws from its own seeded generator, so they are the same
    # draws), and the README's ordering of the controllers.
    study = json.loads((RESULTS / "monte_carlo.json").read_text())
    with (RESULTS / "monte_carlo.csv").open() as f:
        stored = {(r["controller"], r["scenario"], int(r["trial"])): r for r in csv.DictReader(f)}
    # (re-planning: wall-time latencies; the NMPC reads no clock)
    names = ("MPC", "NMPC", "TVLQR", "PD + feedforward", "open loop")
    rows, _ = mc.run_all(3, study["seed"], workers=2, names=names, scenarios=("push", "all"))
    assert len(rows) == 5 * 2 * 3
    for r in rows:
        s = stored[(r["controller"], r["scenario"], r["trial"])]
        assert r["final_error_m"] == pytest.approx(float(s["final_error_m"]), rel=1e-3, abs=1e-6)
        assert r["success"] == (s["success"] == "True")
    med = {
        c: np.median(
            [r["final_error_m"] for r in rows if r["controller"] == c and r["scenario"] == "all"]
        )
        for c in ("MPC", "TVLQR", "PD + feedforward", "open loop")
    }
    # (3 trials do not order PD and open loop, the 50 of the study do: 39.3 < 130.6 mm)
    assert med["MPC"] < med["TVLQR"] < min(med["PD + feedforward"], med["open loop"])


def test_the_nmpc_hit_cells_reproduce_the_benchmark():
    """Two cells of ``nmpc.json`` (a recovered hit and the lost one), run again: the NMPC reads
    no clock, so its runs are the benchmark's to rounding."""
    from brachiation.config import load
    from brachiation.experiments.tracking import make_plan

    _module(ROOT / "benchmarks" / "provenance.py", "provenance")  # bench_nmpc imports it
    bench = _module(ROOT / "benchmarks" / "bench_nmpc.py", "bench_nmpc")
    stored = {(c["point"], c["fraction"]): c for c in _results("nmpc")["cells"]}
    rows, walls = bench.nmpc_cells(make_plan(load(None)), (3,), (0.45, 0.75))
    assert len(walls) > 100
    for r in rows:
        s = stored[(r["point"], r["fraction"])]
        assert r["final_tip_error_mm"] == pytest.approx(s["final_tip_error_mm"], rel=1e-3, abs=1e-3)
        assert (r["recovered"], r["caught"]) == (s["recovered"], s["caught"])


def test_robustness_ordering_and_numbers(tmp_path):
    from brachiation.config import Scenario
    from brachiation.experiments.robustness import robustness

    want = {c["controller"]: c for c in _results("experiments")["robustness"]["controllers"]}
    got = robustness(Scenario(), tmp_path, quiet=True)["controllers"]
    order = ("MPC", "TVLQR", "PD + feedforward", "open loop")
    err = {c["controller"]: c["final_tip_error_mm"] for c in got}
    assert [err[k] for k in order] == sorted(err[k] for k in order), " < ".join(order)
    for c in got:
        if c["controller"] not in order:
            continue  # the re-planning row depends on measured solve times (wall clock)
        w = want[c["controller"]]
        assert c["final_tip_error_mm"] == pytest.approx(w["final_tip_error_mm"], rel=0.02)
        assert c["first_contact_s"] == pytest.approx(w["first_contact_s"], abs=2e-3)
        assert c["body_speed_after_m_s"] == pytest.approx(w["body_speed_after_m_s"], rel=0.02)
    assert err["MPC"] < 20.0 < err["TVLQR"]
    assert got[0]["contacts"] >= 1
    assert (tmp_path / "robustness.csv").read_text().count("\n") == 1 + len(got)
    run = br.Run.load(tmp_path / "run_mpc.npz")
    assert np.linalg.norm(run.bodies[0].velocity[-1]) > 0.5  # the disc was knocked away


def test_avoidance_numbers(tmp_path):
    from brachiation.experiments.avoidance import avoid, default_scenario

    want = _results("experiments")["avoid"]
    got = avoid(default_scenario(), tmp_path, quiet=True)
    for key in ("without avoidance", "with avoidance"):
        g, w = got[key], want[key]
        assert g["plan"]["cost"] == pytest.approx(w["plan"]["cost"], rel=1e-4)
        assert g["plan"]["energy_J"] == pytest.approx(w["plan"]["energy_J"], abs=2e-3)
        assert g["plan"]["energy_abs_J"] == pytest.approx(w["plan"]["energy_abs_J"], abs=2e-3)
        for c in ("plan_min_clearance_m", "run_min_clearance_m"):
            assert g[c] == pytest.approx(w[c], abs=2e-4), c
    assert got["with avoidance"]["plan_min_clearance_m"] >= 0.01 - 1e-6


def test_sweep_conclusions_on_a_reduced_grid(tmp_path):
    from brachiation.experiments.sweep import run_sweep, t_star

    study = _results("sweep")
    r2s, dTs = (0.35, 0.8), (-0.25, 0.0, 0.25)
    rows = run_sweep(r2s, dTs, tmp_path, workers=2, progress=False, quiet=True)
    summary = json.loads((tmp_path / "metrics.json").read_text())
    # 1. The least energy (E and E_abs) is at T* for every r2.
    assert summary["E_abs"]["best_dT_per_r2_s"] == [0.0, 0.0]
    assert summary["E"]["best_dT_per_r2_s"] == [0.0, 0.0]
    # 3. The longest lower arm is the cheapest at T*: the paper's "shorter is cheaper" fails.
    at = {r["r2"]: r for r in rows if r["dT_s"] == 0.0}
    assert at[0.8]["energy_abs_J"] < at[0.35]["energy_abs_J"]
    cells = {(c["r2"], c["dT_s"]): c for c in study["cells"]}
    for r in rows:
        w = cells[(r["r2"], r["dT_s"])]
        assert r["success"] == w["success"]
        assert r["energy_abs_J"] == pytest.approx(w["energy_abs_J"], rel=1e-3)
    # 2. T* is not monotone in r2: least near 0.5.
    ts = [t_star(r) for r in study["E_abs"]["r2"]]
    np.testing.assert_allclose(ts, study["T_star_s"], rtol=1e-9)
    assert int(np.argmin(ts)) == 2


def test_ladder_swings_match(tmp_path):
    from brachiation.experiments.traversal import ladder_experiment

    want = _results("experiments")["ladder"]
    robot = br.Robot.paper()
    got = ladder_experiment(
        robot,
        [(0.8, 0.0), (1.55, 0.05)],
        [-2.35, 0.0, -1.55, 0.0],
        tmp_path,
        quiet=True,
        method="paper",  # as benchmarks/experiments.py runs it (the paper's scenario)
    )
    for g, w in zip(got["swings"], want["swings"][:2], strict=True):
        np.testing.assert_allclose(g["final_tip_error_m"], w["final_tip_error_m"], atol=2e-5)
        assert g["energy_J"] == pytest.approx(w["energy_J"], abs=5e-3)
