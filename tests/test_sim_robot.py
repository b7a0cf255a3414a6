"""The MuJoCo robot: built from the config, speed-limited servos, fruit on stalks, a pick into the basket."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from palmpick.arm.kinematics import fk
from palmpick.arm.selection import solve
from palmpick.robots.sim.mjcf import build_mjcf
from palmpick.robots.sim.robot import SimRobot, bus_time_s
from palmpick.robots.sim.scene import FRUIT_R_M, MIN_SEPARATION_M, make_scene
from tests.robot_protocol import assert_is_a_robot


@pytest.fixture(scope="module")
def scene3(config):
    return make_scene(config, 3, 7)


def grasp_site(sim):
    return sim.data.site_xpos[sim.model.site("grasp").id].copy()


def test_model_follows_the_config_dh(config, scene3):
    m = mujoco.MjModel.from_xml_string(build_mjcf(config, scene3))
    d = mujoco.MjData(m)
    for q in ([90, 90, 0, 0], [30, 40, -80, 40], [150, 120, -140, 20], [60, 10, -30, 100]):
        for j, v in zip(config.arm.joints, q, strict=True):
            d.qpos[m.jnt_qposadr[m.joint(j.name).id]] = math.radians(v)
        mujoco.mj_forward(m, d)
        assert np.allclose(d.site_xpos[m.site("grasp").id], fk(config.arm, q), atol=1e-9)
    for j in config.arm.joints:
        assert np.allclose(np.degrees(m.jnt_range[m.joint(j.name).id]), j.limits_deg)


def test_scene_is_seeded_and_inside_the_working_region(config):
    a, b, c = make_scene(config, 12, 7), make_scene(config, 12, 7), make_scene(config, 12, 8)
    assert a.fruits == b.fruits and a.fruits != c.fruits
    p = np.array([f.position_m for f in a.fruits])
    r = np.hypot(p[:, 0], p[:, 1])
    th = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    assert np.all((r >= FRUIT_R_M[0]) & (r <= FRUIT_R_M[1]))
    assert np.all((th >= 30) & (th <= 150)) and np.all((p[:, 2] >= -0.09) & (p[:, 2] <= 0.27))
    dist = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p))
    assert dist.min() >= MIN_SEPARATION_M
    assert any(f.behind_leaf for f in a.fruits)
    for f in a.fruits:
        assert solve(config.arm, f.position_m).joints_deg is not None


def test_sim_robot_is_a_robot(config, scene3):
    sim = SimRobot(config, scene3)
    assert_is_a_robot(sim)  # the Robot protocol's every method, with its parameters in order
    st = sim.connect()
    assert st.joints_deg == pytest.approx(tuple(config.arm.zero_pose_deg), abs=1e-6)
    assert sim.capabilities.can_pick and sim.capabilities.reports_fruit_held


def test_servos_keep_their_top_speed(config, scene3):
    sim = SimRobot(config, scene3, initial_deg=[90, 90, -60, 0])
    sim.advance_to(0.2)
    ack = sim.command_joints([150.0, 90.0, -60.0, 0.0], 1000.0)  # asks more than the MX-28 can
    assert ack.error_bits == ()
    top = config.arm.joints[0].max_speed_deg_s  # 55 rpm = 330 deg/s
    vmax, t0 = 0.0, sim.clock.now_s()
    while sim.joints_deg()[0] < 149.5:
        sim.advance_to(sim.clock.now_s() + 0.002)
        vmax = max(vmax, abs(math.degrees(sim.data.qvel[sim._jv][0])))
    assert vmax <= top
    assert sim.clock.now_s() - t0 >= 60.0 / top
    assert sim.violations == {"position": 0, "speed": 0}


def test_moving_speed_register_is_obeyed(config, scene3):
    sim = SimRobot(config, scene3, initial_deg=[90, 90, -60, 0])
    sim.command_joints([120.0, 90.0, -60.0, 0.0], 30.0)
    t0 = sim.clock.now_s()
    while sim.joints_deg()[0] < 119.0:
        sim.advance_to(sim.clock.now_s() + 0.01)
    # 29 deg at 30 deg/s (quantised to 0.114 rpm steps: 29.96 deg/s) ~ 0.97 s
    assert sim.clock.now_s() - t0 == pytest.approx(29.0 / 30.0, abs=0.06)


def test_out_of_limit_goal_is_refused_with_the_angle_limit_bit(config, scene3):
    sim = SimRobot(config, scene3, initial_deg=[90, 90, -60, 0])
    ack = sim.command_joints([90.0, 90.0, 20.0, 0.0], 60.0)
    assert ack.error_bits and ack.error_bits[0] & 0b10
    sim.advance_to(0.5)
    assert sim.joints_deg()[2] == pytest.approx(-60.0, abs=0.3)


def test_ack_takes_the_bus_time(config, scene3):
    sim = SimRobot(config, scene3)
    # SYNC_WRITE (28 bytes) + 4 x READ (16 bytes) at 1 Mbps, 10 bits a byte
    assert bus_time_s(1_000_000, 0) == pytest.approx(92 * 10 / 1e6)
    t0 = sim.clock.now_s()
    ack = sim.command_joints(tuple(config.arm.zero_pose_deg), 60.0)
    assert ack.response_s == pytest.approx(0.00092)
    assert sim.clock.now_s() - t0 == pytest.approx(0.00092, abs=sim.dt)


def test_fruit_hangs_on_its_stalk(config, scene3):
    sim = SimRobot(config, scene3)
    sim.advance_to(2.0)
    rest = np.array([f.position_m for f in scene3.fruits])
    assert np.max(np.abs(sim.fruit_positions() - rest)) < 0.002
    assert all(sim.on_stalk()) and not any(sim.in_basket())


def approach_and_pick(sim, config, i):
    """Reach fruit i from in front (as the operator does), then run the pick."""
    f = sim.fruit_positions()[i]
    r = math.hypot(f[0], f[1])
    front = np.array([f[0] * (r - 0.08) / r, f[1] * (r - 0.08) / r, f[2]])
    q1 = solve(config.arm, front, sim.joints_deg()).joints_deg
    sim.command_joints(q1, 90.0)
    sim.advance_to(sim.clock.now_s() + 3.0)
    q2 = solve(config.arm, f, q1).joints_deg
    sim.command_joints(q2, 30.0)
    sim.advance_to(sim.clock.now_s() + 1.5)
    sim.start_pick(return_deg=tuple(q1))
    held, knife_while_open = False, False
    while sim.pick.phase not in ("done", "aborted"):
        sim.advance_to(sim.clock.now_s() + 0.01)
        st = sim.state()
        held |= bool(st.fruit_held and st.pick_phase == "carrying")
        knife_while_open |= st.knife_on and sim.pick.gripper_us != config.pick.gripper_closed_us
    sim.advance_to(sim.clock.now_s() + 1.0)  # the fruit falls
    return held, knife_while_open


def test_a_pick_puts_the_fruit_in_the_basket(config, scene3):
    sim = SimRobot(config, scene3)
    sim.advance_to(0.5)
    held, knife_while_open = approach_and_pick(sim, config, 0)
    assert sim.pick.phase == "done" and sim.pick.picks_done == 1
    assert held and not knife_while_open
    assert sim.in_basket() == [True, False, False]
    assert sim.on_stalk() == [False, True, True]
    assert sim.violations == {"position": 0, "speed": 0}


def test_closing_on_nothing_holds_nothing_and_cuts_nothing(config, scene3):
    sim = SimRobot(config, scene3, initial_deg=[20.0, 63.16, -115.36, 52.21])  # far from every fruit
    sim.advance_to(0.3)
    sim.start_pick(return_deg=(20.0, 63.16, -115.36, 52.21))
    while sim.pick.phase not in ("done", "aborted"):
        sim.advance_to(sim.clock.now_s() + 0.02)
        assert not sim.state().fruit_held
    assert all(sim.on_stalk()) and not any(sim.in_basket())


def test_stop_during_a_pick_turns_the_knife_off_and_holds(config, scene3):
    sim = SimRobot(config, scene3)
    sim.advance_to(0.2)
    sim.start_pick()
    while not sim.state().knife_on:
        sim.advance_to(sim.clock.now_s() + 0.005)
    sim.stop()
    st = sim.state()
    assert not st.knife_on and st.pick_phase == "aborted"
    q = np.array(sim.joints_deg())
    ack = sim.command_joints([60.0, 60.0, -60.0, 0.0], 60.0)
    assert ack.error_bits  # refused while stopped
    sim.advance_to(sim.clock.now_s() + 1.0)
    assert np.allclose(sim.joints_deg(), q, atol=0.3)


def test_gripper_camera_renders_the_scene(config, scene3):
    # the gripper 8 cm in front of fruit 0, level (eq. 22), as the operator approaches it
    f = np.array(scene3.fruits[0].position_m)
    r = math.hypot(f[0], f[1])
    q = solve(config.arm, [f[0] * (r - 0.08) / r, f[1] * (r - 0.08) / r, f[2]]).joints_deg
    assert q is not None and q[3] == pytest.approx(abs(q[2]) - q[1], abs=1e-6)
    code = (
        "from palmpick.config import load_config\n"
        "from palmpick.robots.sim.scene import make_scene\n"
        "from palmpick.robots.sim.robot import SimRobot\n"
        "from palmpick.robots.sim.camera import SimCamera, png_bytes\n"
        f"cfg = load_config(); sim = SimRobot(cfg, make_scene(cfg, 3, 7), initial_deg={list(map(float, q))})\n"
        "cam = SimCamera(sim.model, 160, 120); img = cam.render(sim.data, 'gripper_cam')\n"
        "fruit = ((img[..., 0] > 180) & (img[..., 1] > 80) & (img[..., 1] < 180) & (img[..., 2] < 80)).mean()\n"
        "print(img.shape, round(float(img.std()), 1), round(float(fruit), 4), png_bytes(img)[:4] == b'\\x89PNG')\n"
    )
    env = dict(os.environ, MUJOCO_GL="egl")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    shape, std, fruit, png = out.stdout.strip().rsplit(" ", 3)
    assert shape.startswith("(120, 160, 3)") and png == "True"
    assert float(std) > 5.0  # a picture, not a blank
    assert float(fruit) > 0.01  # the orange fruit in front of the jaws is in view


def test_servos_move_on_the_synchronised_path_the_keepout_check_assumes(config, scene3):
    from palmpick.control.keepout import KeepOut

    a, b = np.array([60.0, 63.0, -115.0, 52.0]), np.array([120.0, 63.0, -100.0, 52.0])
    sim = SimRobot(config, scene3, initial_deg=a)
    sim.command_joints(tuple(b), 60.0)
    path = KeepOut(config.arm, config.safety).motion_poses(a, b, 60.0)
    worst, elbow_at_90 = 0.0, None
    while sim.joints_deg()[0] < 119.0:
        sim.advance_to(sim.clock.now_s() + 0.02)
        q = np.array(sim.joints_deg())
        worst = max(worst, float(np.min(np.max(np.abs(path - q), axis=1))))
        if elbow_at_90 is None and q[0] >= 90.0:
            elbow_at_90 = q[2]
    assert worst < 1.5  # within the servo's tracking lag of the modelled path
    # physics: the elbow runs 15 deg in the waist's 1 s, so it is half-way (-107.5) when the waist is
    # (equal speeds would have it at -100 already); the lag of both joints blurs this by well under 1.5 deg
    assert elbow_at_90 == pytest.approx(-107.5, abs=1.5)


def test_the_pick_never_moves_faster_than_the_moving_speed_sent(config, scene3):
    sim = SimRobot(config, scene3, initial_deg=[20.0, 63.16, -115.36, 52.21])
    sim.command_joints([20.0, 63.16, -115.36, 52.21], 20.0)  # the settings window's moving speed: 20 deg/s
    sim.start_pick(return_deg=(20.0, 63.16, -115.36, 52.21))
    vmax = 0.0
    while sim.pick.phase not in ("done", "aborted"):
        sim.advance_to(sim.clock.now_s() + 0.01)
        if sim.pick.phase in ("carrying", "returning"):
            vmax = max(vmax, float(np.max(np.abs(np.degrees(sim.data.qvel[sim._jv])))))
    assert sim.pick.phase == "done"
    assert 15.0 < vmax <= 20.0 * 1.05  # the servo set-point ramps at 20 deg/s; the joint tracks it


def test_a_servo_set_point_never_runs_away_from_a_shaft_that_lags(config):
    """The set-point waits at the lead where the actuator gives its full torque (kp e - kv w = stall): a shaft
    that cannot follow (held here at its start) is not left 60 deg behind a ramp that ran on regardless."""
    from palmpick.robots.sim.mjcf import sim_params
    from palmpick.robots.sim.servo import ServoBank

    params = sim_params()["servo"]
    start = np.array([90.0, 90.0, -60.0, 0.0])
    goal = np.array([150.0, 90.0, -60.0, 0.0])
    free, bounded = ServoBank(config.arm, start), ServoBank(config.arm, start, params)
    for bank in (free, bounded):
        assert bank.set_goal(goal, None) == 0
    for _ in range(500):  # 1 s of 2 ms steps: the free ramp reaches the goal at 330 deg/s
        free.advance(0.002)
        bounded.advance(0.002, start, np.zeros(4))
    p = params[config.arm.joints[0].servo.name]
    lead = math.degrees(p["stall_torque_nm"] / p["kp_nm_per_rad"])  # the shaft at rest: kv w = 0
    assert free.setpoint[0] == pytest.approx(150.0)  # the old model: 60 deg ahead of the shaft
    assert bounded.setpoint[0] == pytest.approx(90.0 + lead, abs=1e-9)
    np.testing.assert_array_equal(bounded.setpoint[1:], start[1:])


def test_a_servo_set_point_slows_into_its_goal_as_its_stall_torque_can_brake(config):
    """v <= sqrt(2 a d) with a = stall / I: the set-point's speed falls to nothing at the goal, and follows
    that bound from afar (a shaft that tracks it exactly, so the lead bound stays out of the way)."""
    from palmpick.robots.sim.mjcf import sim_params
    from palmpick.robots.sim.servo import ServoBank

    params = sim_params()["servo"]
    bank = ServoBank(config.arm, [90.0, 90.0, -60.0, 0.0], params)
    inertia = np.array([0.05, 0.05, 0.05, 0.05])
    stall = np.array([params[j.servo.name]["stall_torque_nm"] for j in config.arm.joints])
    brake = np.degrees(stall / inertia)
    bank.set_goal([150.0, 90.0, -60.0, 0.0], None)
    dt, speeds, checked = 0.002, [], 0
    while bank.setpoint[0] < 150.0 - 1e-9 and len(speeds) < 5000:
        before = bank.setpoint.copy()
        v = np.zeros(4) if not speeds else np.array([speeds[-1], 0, 0, 0])
        bank.advance(dt, before, v, inertia)
        speeds.append((bank.setpoint[0] - before[0]) / dt)
        bound = math.sqrt(2.0 * brake[0] * (150.0 - before[0]))
        assert speeds[-1] <= min(bound, bank.top[0]) + 1e-6
        checked += bound < bank.top[0]
    assert bank.setpoint[0] == pytest.approx(150.0)
    assert checked > 10, checked  # the braking bound, not the top speed, set the last steps' speeds
    assert speeds[-1] < 0.2 * bank.top[0]
