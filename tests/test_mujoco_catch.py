"""The MuJoCo example: the MPC driven from a MuJoCo loop catches the bar with the exported
``connect`` equality, and the exported frames are there."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import brachiation as br

mujoco = pytest.importorskip("mujoco")
EXAMPLE = Path(__file__).parents[1] / "examples" / "mujoco_catch.py"


def load_example():
    spec = importlib.util.spec_from_file_location("mujoco_catch", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("integrator", ["RK4", "Euler"])
def test_mujoco_loop_catches_the_bar(integrator, capsys):
    out = load_example().main(["--integrator", integrator, "--hang", "1.0"])
    assert out["caught"] and abs(out["t_s"] - 1.04) < 0.05
    assert out["speed_m_s"] <= br.Bar((0, 0)).capture_speed
    assert out["hanging_s"] >= 1.0
    assert out["max_hanging_tip_error_m"] < 2e-3 and out["final_tip_error_m"] < 1e-3
    assert out["fallbacks"] == 0
    assert "'caught': True" in capsys.readouterr().out


def test_the_nmpc_in_a_mujoco_loop_catches_the_bar(capsys):
    """The NMPC driven by MuJoCo's own RK4 (another integrator than the core's, another
    model code): it re-optimises from MuJoCo's states and catches the bar at its own swing
    time, later than the plan's."""
    out = load_example().main(["--controller", "nmpc", "--hang", "0.5"])
    assert out["caught"] and 1.04 < out["t_s"] < 1.2
    assert out["speed_m_s"] <= br.Bar((0, 0)).capture_speed
    # The catch closes up to `capture_radius` off; the equality then pulls the tip onto the bar.
    assert out["max_hanging_tip_error_m"] < 5e-3 and out["final_tip_error_m"] < 1e-3
    assert out["fallbacks"] == 0


def test_exported_bars_and_frames():
    robot = br.Robot.paper()
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf(bars=[(0.8, 0.0), (1.5, 0.1)]))
    assert model.neq == 2 and not model.eq_active0.any()
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "bar1")
    np.testing.assert_allclose(model.site_pos[site], [1.5, 0.1, 0.0])
    # Without bars nothing changes.
    assert "<equality>" not in robot.to_mjcf()
    urdf = robot.to_urdf(bars=[(0.8, 0.0)])
    assert '<link name="grip"/>' in urdf and '<link name="bar0"/>' in urdf
    assert '<origin xyz="0.8 0 0"' in urdf
    with pytest.raises(br.NonFiniteError, match="bars"):
        robot.to_mjcf(bars=[(np.nan, 0.0)])


def test_switching_the_equality_on_pins_the_tip():
    robot = br.Robot.paper()
    q = np.array([-2.0, 0.5, -1.2, 0.4])
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf(bars=[tuple(robot.tip(q))]))
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.eq_active[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")] = 1
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert np.linalg.norm(robot.tip(data.qpos) - robot.tip(q)) < 1e-3
    assert np.abs(data.qpos - q).max() > 1e-2  # it swung, hanging from both points
