"""The replay page, tested in a real headless browser (Debian's chromium driven by Selenium).

Runs are made with ``br.simulate`` (a driven swing of the paper's robot at 1 kHz) plus a
synthetic reference, so the page is tested on data whose kinematics the Rust core defines:
the figure the page draws must put its joints where ``Robot.joint_positions`` does.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

import brachiation as br
from brachiation import player
from brachiation._core import simulate
from brachiation.cli import run as cli_run
from brachiation.closedloop import Run

DT = 0.001
Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


def _hex(c: str) -> tuple[int, int, int]:
    return tuple(int(c[i : i + 2], 16) for i in (1, 3, 5))


def make_run(duration: float = 3.0, amp: float = 0.3, target_at_end: bool = True, **kw) -> Run:
    """A driven swing of the paper's robot at 1 kHz; the reference tip is the tracked tip plus a
    decaying offset (zero at the end), and the target bar is where the tip ends up."""
    robot = br.Robot.paper()
    k = round(duration / DT)
    t = DT * np.arange(k + 1)
    tau = np.zeros((k, 3))
    tau[:, 0] = amp * np.sin(3.0 * t[:-1])
    tau[:, 2] = -0.5 * amp * np.cos(2.0 * t[:-1])
    x = simulate(robot, np.r_[Q0, np.zeros(4)], tau, DT)
    q, qd = x[:, :4], x[:, 4:]
    tip = np.array([robot.tip(qi) for qi in q])
    err = 0.01 * np.c_[np.sin(3 * t), np.cos(2 * t)] * (1 - t / t[-1])[:, None]
    target = tuple(tip[-1]) if target_at_end else (0.8, 0.0)
    return Run(
        t=t,
        q=q,
        qd=qd,
        tau=tau,
        tip=tip,
        tip_ref=tip - err,
        q_ref=q,
        qd_ref=qd,
        tau_ref=tau,
        solve_times=np.zeros(k),
        energy=0.0,
        energy_abs=0.0,
        fallbacks=0,
        status="synthetic",
        controller="",
        dt=DT,
        T=float(t[-1]),
        robot=robot,
        target=target,
        **kw,
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("player")
    a = make_run(obstacles=[br.Obstacle(center=(0.3, -0.45), radius=0.1)])
    pos = np.c_[np.linspace(-0.4, 0.1, len(a.t)), np.full(len(a.t), -0.6)]
    a.bodies = [
        br.BodyTrajectory(
            position=pos,
            velocity=np.zeros_like(pos),
            spin=np.zeros(len(pos)),
            radius=0.05,
            mass=0.4,
        )
    ]
    b = make_run(duration=2.0, amp=-0.4)
    b.meta = {"controller": "PD"}
    pa, pb = a.save(d / "a.npz"), b.save(d / "b.npz")
    return {"dir": d, "a": pa, "b": pb, "run_a": Run.load(pa), "run_b": Run.load(pb)}


def open_page(drv, path: Path) -> None:
    drv.get(path.resolve().as_uri())
    for _ in range(100):
        if drv.execute_script("return window.brachiationPlayerReady === true"):
            break
        time.sleep(0.05)
    problems = drv.execute_script("return window.brachiationPlayerErrors")
    severe = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
    assert problems == [] and severe == [], (problems, severe)
    assert drv.execute_script("return window.brachiationPlayerReady === true")


def pixels(drv) -> bytes:
    url = drv.execute_script("return document.getElementById('view').toDataURL('image/png')")
    return url.encode()


def pixel(drv, x: float, y: float) -> tuple[int, int, int]:
    """RGB of the canvas at world point (x, y) m."""
    return tuple(
        drv.execute_script(
            "const [u, v] = window.brachiationPlayer.toPixel(arguments[0], arguments[1]);"
            "const c = document.getElementById('view').getContext('2d');"
            "return Array.from(c.getImageData(Math.round(u), Math.round(v), 1, 1).data)"
            ".slice(0, 3);",
            x,
            y,
        )
    )


def state(drv) -> dict:
    return drv.execute_script("return window.brachiationPlayer.state()")


def set_tick(drv, i: int) -> None:
    drv.execute_script("window.brachiationPlayer.setTick(arguments[0])", i)


# ---------------------------------------------------------------- the page in a browser


def test_page_loads_without_errors_or_network(browser, runs, tmp_path):
    page = player.write_html([runs["a"]], tmp_path / "a.html")
    text = page.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "<link" not in text
    open_page(browser, page)
    # nothing fetched at view time, and every control is there
    assert browser.execute_script("return performance.getEntriesByType('resource').length") == 0
    for el in ("view", "slider", "play", "speed", "readouts"):
        assert browser.find_element("id", el).is_displayed()
    p = browser.execute_script("return window.brachiationPlayer")
    assert p["nTicks"] <= player.DEFAULT_MAX_FRAMES
    assert p["ticks"][-1] == pytest.approx(3.0)
    row = browser.find_element("css selector", "#readouts tbody tr").text
    assert "-134.6, 0.0, -88.8, 0.0" in row  # q0 in degrees


def test_slider_moves_the_figure(browser, runs, tmp_path):
    from selenium.webdriver.common.keys import Keys

    open_page(browser, player.write_html([runs["a"]], tmp_path / "a.html"))
    first, s0 = pixels(browser), state(browser)
    slider = browser.find_element("id", "slider")
    slider.send_keys(Keys.END)  # a real input event on the range control
    last, s1 = pixels(browser), state(browser)
    assert s1["tick"] == browser.execute_script("return window.brachiationPlayer.nTicks") - 1
    assert last != first
    assert np.linalg.norm(np.subtract(s1["runs"][0]["tip"], s0["runs"][0]["tip"])) > 0.1
    slider.send_keys(Keys.HOME)
    assert pixels(browser) == first  # drawing depends on the slider position only
    for _ in range(5):
        slider.send_keys(Keys.ARROW_RIGHT)
    assert state(browser)["tick"] == 5
    assert pixels(browser) not in (first, last)
    t_text = browser.find_element("id", "time").text
    assert t_text.startswith("t = 0.00")


def test_drawn_joints_match_the_rust_kinematics(browser, runs, tmp_path):
    run = runs["run_a"]
    open_page(browser, player.write_html([runs["a"]], tmp_path / "a.html"))
    ticks = browser.execute_script("return window.brachiationPlayer.ticks")
    for i in (0, 250, 999, len(ticks) - 1):
        set_tick(browser, i)
        s = state(browser)["runs"][0]
        k = int(np.searchsorted(run.t - run.t[0], ticks[i] - 1e-9))
        np.testing.assert_allclose(s["joints"], run.robot.joint_positions(run.q[k]), atol=1e-4)


def test_final_frame_shows_the_tip_on_the_bar(browser, runs, tmp_path):
    run = runs["run_a"]
    open_page(browser, player.write_html([runs["a"]], tmp_path / "a.html"))
    color = _hex(player.COLORS[0])
    green = _hex("#2ca02c")
    # first frame: the tip is far from the target bar, which shows its own colour
    assert np.linalg.norm(np.subtract(state(browser)["runs"][0]["tip"], run.target)) > 0.3
    assert pixel(browser, *run.target) == green
    browser.find_element("id", "slider").send_keys("\ue010")  # End
    s = state(browser)["runs"][0]
    assert s["frame"] == len(browser.execute_script("return window.brachiationPlayer.ticks")) - 1
    assert np.linalg.norm(np.subtract(s["tip"], run.target)) < 1e-3
    assert pixel(browser, *run.target) == color  # the tip marker covers the bar
    err = browser.find_element("css selector", "#readouts tbody tr td:last-child").text
    assert float(err) == pytest.approx(0.0, abs=0.02)


def test_a_general_robot_is_drawn_from_its_own_kinematics(browser, make_general, tmp_path):
    """Rotated frames, a tip off the last link's axis, joints 1 and 3 actuated and joint 2
    passive with their own limits: the page puts every joint and the tip where the core
    does (the tip at ``tip_offset``, not at the end of a rod), and names the actuated joints'
    torques, marking joint 3's at its 0.5 N·m limit."""
    robot = make_general(3, actuated=[True, False, True], torque_limit=[4.0, 0.5])
    k = 800
    t = DT * np.arange(k + 1)
    tau = np.c_[0.8 * np.sin(3.0 * t[:-1]), np.full(k, 0.5)]
    x = simulate(robot, np.r_[-2.0, 0.3, -0.4, np.zeros(3)], tau, DT)
    q = x[:, :3]
    tip = np.array([robot.tip(qi) for qi in q])
    run = types.SimpleNamespace(t=t, q=q, tau=tau, tip=tip, tip_ref=tip, robot=robot)
    open_page(browser, player.write_html(run, tmp_path / "general.html"))
    ticks = browser.execute_script("return window.brachiationPlayer.ticks")
    for i in (0, 400, len(ticks) - 1):
        set_tick(browser, i)
        s = state(browser)["runs"][0]
        kk = int(np.searchsorted(t, ticks[i] - 1e-9))
        np.testing.assert_allclose(s["joints"], robot.joint_positions(q[kk]), atol=1e-4)
        np.testing.assert_allclose(s["tip"], robot.tip(q[kk]), atol=1e-4)
        # A rod chain would end |tip_offset| along the last frame's x axis: far from this tip.
        frame = np.sum(np.asarray(robot.placements)[:, 2]) + q[kk].sum()
        rod_end = (
            s["joints"][-2] + np.linalg.norm(robot.tip_offset) * np.r_[np.cos(frame), np.sin(frame)]
        )
        assert np.linalg.norm(rod_end - s["tip"]) > 1e-2
    cell = browser.find_element("css selector", "#readouts tbody tr td:nth-child(4)")
    assert re.fullmatch(r"τ1 -?\d+\.\d\d, τ3 0\.50", cell.text), cell.text
    sat = cell.find_elements("css selector", "span.sat")
    assert [e.text for e in sat] == ["0.50"]


def test_tip_off_the_bar_is_not_drawn_on_it(browser, tmp_path):
    run = make_run(duration=1.0, target_at_end=False)
    open_page(browser, player.write_html(run, tmp_path / "miss.html"))
    set_tick(browser, 10**6)
    assert np.linalg.norm(np.subtract(state(browser)["runs"][0]["tip"], run.target)) > 0.1
    assert pixel(browser, *run.target) == _hex("#2ca02c")


def test_overlay_of_two_runs(browser, runs, tmp_path):
    page = player.write_html(
        [runs["a"], runs["b"]],
        tmp_path / "ab.html",
        labels=["MPC", "PD baseline"],
        max_frames=4000,
    )
    open_page(browser, page)
    rows = browser.find_elements("css selector", "#readouts tbody tr")
    assert [r.text.split("\n")[0].split()[0] for r in rows] == ["MPC", "PD"]
    legend = browser.find_element("id", "legend").text
    assert "MPC (tracked tip)" in legend and "PD baseline (tracked tip)" in legend
    ticks = browser.execute_script("return window.brachiationPlayer.ticks")
    assert ticks[-1] == pytest.approx(3.0)  # the longer run sets the clock
    # a time where the two tips are well apart: each tip pixel shows its own run's colour
    a, b = runs["run_a"], runs["run_b"]
    k = int(np.argmax(np.linalg.norm(a.tip[: len(b.t)] - b.tip, axis=1)))
    set_tick(browser, int(np.searchsorted(ticks, b.t[k] - 1e-9)))
    s = state(browser)["runs"]
    assert [r["frame"] for r in s] == [k, k]  # decimation keeps both grids in step
    # the first run is drawn on top; the other shows where it is not covered
    assert pixel(browser, *s[0]["tip"]) == _hex(player.COLORS[0])
    assert pixel(browser, *s[1]["tip"]) == _hex(player.COLORS[1])
    # past the end of the shorter run it holds its final frame
    set_tick(browser, len(ticks) - 1)
    s = state(browser)["runs"]
    assert s[1]["frame"] == len(b.t) - 1
    np.testing.assert_allclose(s[1]["tip"], b.tip[-1], atol=1e-4)


def test_chained_swings_in_world_coordinates(browser, runs, tmp_path):
    a, b = runs["run_a"], runs["run_b"]
    origin_b = np.array(a.target)  # the second swing hangs from where the first one ended
    b.meta = {"origin": origin_b.tolist()}
    page = player.write_html([a, b], tmp_path / "chain.html", mode="chain", max_frames=1000)
    open_page(browser, page)
    p = browser.execute_script("return window.brachiationPlayer")
    assert p["nTicks"] <= 1000
    assert p["ticks"][-1] == pytest.approx(5.0)
    set_tick(browser, 0)
    s = state(browser)
    assert s["activeRun"] == 0
    set_tick(browser, p["nTicks"] - 1)
    s = state(browser)
    assert s["activeRun"] == 1
    np.testing.assert_allclose(s["runs"][1]["joints"][0], origin_b, atol=1e-9)
    np.testing.assert_allclose(s["runs"][1]["tip"], origin_b + b.target, atol=1e-3)
    assert pixel(browser, *(origin_b + b.target)) == _hex(player.COLORS[1])
    rows = browser.find_elements("css selector", "#readouts tbody tr")
    assert [r.get_attribute("class") for r in rows] == ["inactive", ""]


def test_play_pause_and_speed(browser, runs, tmp_path):
    open_page(browser, player.write_html([runs["a"]], tmp_path / "a.html"))
    browser.execute_script("window.brachiationPlayer.setSpeed(5)")
    assert browser.execute_script("return window.brachiationPlayer.speed()") == 2
    browser.execute_script("window.brachiationPlayer.setSpeed(0.01)")
    assert browser.execute_script("return window.brachiationPlayer.speed()") == pytest.approx(0.1)
    browser.execute_script("window.brachiationPlayer.setSpeed(2)")
    assert browser.find_element("id", "speedval").text == "2.00×"
    # The page's clock is performance.now(): replaced by one the test advances, so that the
    # simulated time reached does not depend on how busy the machine is.
    browser.execute_script("window.fakeNow = 1000; performance.now = () => window.fakeNow;")
    button = browser.find_element("id", "play")
    set_tick(browser, 0)
    button.click()
    assert browser.execute_script("return window.brachiationPlayer.isPlaying()")
    browser.execute_script("window.fakeNow += 500")  # 0.5 s of wall time at 2×
    button.click()
    t, i = state(browser)["t"], state(browser)["tick"]
    browser.execute_script("window.fakeNow += 2000")
    assert state(browser)["t"] == t  # paused: the clock moves, the frame does not
    assert "Play" in button.text
    # It stopped on the last frame at or before 1 s of simulated time.
    set_tick(browser, i + 1)
    assert t <= 1.0 + 1e-9 < state(browser)["t"]
    # playing into the end stops on the final frame
    n = browser.execute_script("return window.brachiationPlayer.nTicks")
    set_tick(browser, n - 10)
    button.click()
    browser.execute_script("window.fakeNow += 60000")
    for _ in range(100):  # the next animation frame sees the end
        if not browser.execute_script("return window.brachiationPlayer.isPlaying()"):
            break
        time.sleep(0.02)
    assert not browser.execute_script("return window.brachiationPlayer.isPlaying()")
    assert state(browser)["tick"] == n - 1


def test_link_opens_a_given_moment(browser, runs, tmp_path):
    page = player.write_html([runs["a"]], tmp_path / "a.html")
    browser.get(page.resolve().as_uri() + "#t=1.5")
    s = state(browser)
    assert s["t"] == pytest.approx(1.5, abs=2e-3) and s["t"] <= 1.5
    browser.get(page.resolve().as_uri() + "#end")
    browser.refresh()  # a new fragment alone does not reload the page
    assert state(browser)["tick"] == browser.execute_script(
        "return window.brachiationPlayer.nTicks - 1"
    )


def test_labels_cannot_break_the_page(browser, runs, tmp_path):
    label = "</script><script>window.pwned=1</script> & <b>"
    open_page(browser, player.write_html([runs["a"]], tmp_path / "x.html", labels=[label]))
    assert browser.execute_script("return window.pwned === undefined")
    assert label in browser.find_element("css selector", "#readouts tbody tr").text


# ---------------------------------------------------------------- data and errors (no browser)


def test_decimation_keeps_the_final_frame():
    t = DT * np.arange(3001)
    idx = player.decimate(t, 2000)
    assert len(idx) <= 2000 and idx[0] == 0 and idx[-1] == 3000
    assert np.all(np.diff(idx) > 0)
    assert np.max(np.diff(t[idx])) <= 2.0 * (t[-1] / 1999)  # evenly spread in time
    np.testing.assert_array_equal(player.decimate(t[:100], 2000), np.arange(100))


def test_page_is_compact(runs):
    data = player.page_data([runs["a"]])
    r = data["runs"][0]
    assert len(r["t"]) <= 2000 and r["frames_total"] == 3001
    assert r["t"][-1] == pytest.approx(3.0)
    np.testing.assert_allclose(r["tip"][-2:], runs["run_a"].tip[-1], atol=1e-5)
    size = len(player.render_html([runs["a"]]))
    assert size < 350_000, size  # a 3 s run at 1 kHz


def test_write_html_and_bad_arguments(runs, tmp_path):
    out = br.write_html(runs["run_a"], tmp_path / "via_method.html", max_frames=300)
    data = json.loads(re.search(r'id="player-data">(.*?)</script>', out.read_text(), re.S).group(1))
    assert len(data["ticks"]) <= 300
    plain = tmp_path / "plain.txt"
    plain.write_text("")
    assert out.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777  # not mkstemp's 0600
    with pytest.raises(br.ParameterError, match="mode"):
        player.write_html([runs["a"]], tmp_path / "x.html", mode="side-by-side")
    with pytest.raises(br.ParameterError, match="labels"):
        player.write_html([runs["a"]], tmp_path / "x.html", labels=["a", "b"])
    with pytest.raises(br.ParameterError, match=r"\.html"):
        player.write_html([runs["a"]], tmp_path / "x.png")
    with pytest.raises(br.ParameterError, match="max_frames"):
        player.write_html([runs["a"]], tmp_path / "x.html", max_frames=1)
    bad = make_run(duration=0.1)
    bad.q = bad.q[:-1]
    with pytest.raises(br.ParameterError, match=r"runs\[0\]\.q has shape"):
        player.write_html(bad, tmp_path / "x.html")
    bad = make_run(duration=0.1)
    bad.tau[3, 1] = np.nan
    with pytest.raises(br.ParameterError, match=r"runs\[0\]\.tau contains NaN"):
        player.write_html(bad, tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_a_ladder_traversal_is_chained_with_its_origins():
    class Traversal(list):  # the shape of brachiation.traversal.Traversal
        pass

    a, b = make_run(duration=0.5), make_run(duration=0.5, amp=-0.4)
    trav = Traversal([a, b])
    trav.robots = [a.robot, a.robot.reversed()]
    trav.origins = [np.zeros(2), np.array([0.8, 0.0])]
    trav.bars = [[0.8, 0.0], [1.6, 0.1]]
    for r in trav:
        del r.robot  # a live Run need not carry its robot
        r.controller = "MPC"
    obstacle = br.Obstacle(center=(0.5, -0.2), radius=0.1)
    data = player.page_data(trav, mode="chain", max_frames=600, obstacles=[[obstacle], []])
    assert [r["label"] for r in data["runs"]] == ["MPC", "MPC"]
    assert data["runs"][0]["obstacles"] == [[0.5, -0.2, 0.1]] and data["runs"][1]["obstacles"] == []
    assert [r["origin"] for r in data["runs"]] == [[0.0, 0.0], [0.8, 0.0]]
    np.testing.assert_allclose(data["runs"][1]["target"], [0.8, 0.1])
    assert data["runs"][1]["lengths"] == list(trav.robots[1].lengths)
    assert len(data["ticks"]) <= 600 and data["ticks"][-1] == pytest.approx(1.0)
    assert np.all(np.diff(data["ticks"]) >= 0)
    with pytest.raises(br.ParameterError, match="no robot"):
        player.page_data(list(trav))


def _damaged(d: Path, good: Path) -> dict[str, Path]:
    raw = good.read_bytes()
    files = {}
    files["truncated"] = d / "truncated.npz"
    files["truncated"].write_bytes(raw[: len(raw) // 2])
    flipped = bytearray(raw)
    for i in range(len(raw) // 3, len(raw) // 3 + 64):
        flipped[i] ^= 0x5A
    files["corrupted"] = d / "corrupted.npz"
    files["corrupted"].write_bytes(bytes(flipped))
    files["not_npz"] = d / "notes.npz"
    files["not_npz"].write_text("this is not a run\n")
    files["foreign"] = d / "foreign.npz"
    np.savez(files["foreign"], x=np.zeros(3))
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    info = json.loads(bytes(arrays["info_json"]).decode())
    del info["robot"]
    files["no_robot"] = d / "no_robot.npz"
    np.savez(
        files["no_robot"],
        **{**arrays, "info_json": np.frombuffer(json.dumps(info).encode(), dtype=np.uint8)},
    )
    files["wrong_shape"] = d / "wrong_shape.npz"
    np.savez(files["wrong_shape"], **{**arrays, "q": arrays["q"][:, :3]})
    files["missing"] = d / "does_not_exist.npz"
    return files


def test_damaged_run_files_give_one_line_errors(runs, tmp_path, capsys):
    out = tmp_path / "page.html"
    out.write_text("previous page")
    for kind, f in _damaged(tmp_path, runs["a"]).items():
        code = cli_run(["player", str(runs["b"]), str(f), "--out", str(out)])
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        assert code == 2, (kind, cap.err)
        assert len(lines) == 1 and lines[0].startswith("brachiation: error: "), (kind, cap.err)
        assert f.name in lines[0], (kind, lines[0])
        assert cap.out == ""
        assert out.read_text() == "previous page", kind  # never a broken page
    assert sorted(p.name for p in tmp_path.glob("*.tmp")) == []


def test_cli_subprocess(runs, tmp_path):
    exe = [sys.executable, "-m", "brachiation"]
    out = tmp_path / "both.html"
    ok = subprocess.run(
        [*exe, "player", str(runs["a"]), str(runs["b"]), "--out", str(out), "--labels", "A", "B"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith(f"wrote {out}")
    assert '"label":"A"' in out.read_text() and '"label":"B"' in out.read_text()
    bad = _damaged(tmp_path, runs["a"])["truncated"]
    res = subprocess.run(
        [*exe, "player", str(bad), "--out", str(tmp_path / "bad.html")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert res.stderr.strip().count("\n") == 0
    assert res.stderr.startswith("brachiation: error: ") and "truncated.npz" in res.stderr
    assert not (tmp_path / "bad.html").exists()


def test_default_output_next_to_the_run(runs, tmp_path):
    src = tmp_path / "swing.npz"
    shutil.copy(runs["b"], src)
    assert cli_run(["player", str(src)]) == 0
    assert (tmp_path / "swing.html").is_file()
