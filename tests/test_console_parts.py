"""The console's parts without a browser: the arm drawn from the D-H model (eq. 1) as the simulator builds
it, the tree from the simulator's scene, the 3D scene's budget for software WebGL, the status bar, the
sent/received areas of a robot without a serial line, words instead of emoji, and a taken port."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from palmpick.arm.kinematics import dh_transform, fk_matrix, frame_origins
from palmpick.config import load_config
from palmpick.control.payloads import JointsAck, JointsCommand, JointsState, ModeChange, RobotModeChange
from palmpick.hmi import arm3d, tree3d
from palmpick.hmi.selfcheck import CheckItem, format_check
from palmpick.hmi.server import PortTaken, check_port
from palmpick.hmi.state import InterfaceState
from palmpick.hmi.status_bar import status_bar


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def _joint_draws(cfg, n: int = 50) -> np.ndarray:
    lim = cfg.arm.limits_deg
    return np.random.default_rng(3).uniform(lim[:, 0], lim[:, 1], size=(n, 4))


def test_each_link_is_posed_on_its_dh_frames(cfg) -> None:
    """Link i's mesh sits in T_{0,i-1} Rz(theta_i): its origin on frame {i-1}, its far end (a_i, 0, d_i) on
    frame {i}, its servo's axis the joint's axis z_{i-1}; the gripper in frame {4} (T_04 of eq. 1)."""
    arm = cfg.arm
    for q in _joint_draws(cfg):
        poses = arm3d.link_poses(arm, q)
        origins = frame_origins(arm, q)
        T = np.eye(4)  # T_{0,i-1}
        for i, (row, qi) in enumerate(zip(arm.dh, q, strict=True)):
            assert poses[i][:3, 3] == pytest.approx(origins[i], abs=1e-12)
            far = poses[i] @ np.array([row.a, 0.0, row.d, 1.0])
            assert far[:3] == pytest.approx(origins[i + 1], abs=1e-9)
            assert poses[i][:3, 2] == pytest.approx(T[:3, 2], abs=1e-9)  # the joint turns about z_{i-1}
            T = T @ dh_transform(
                np.radians(qi + row.theta_offset_deg), row.d, row.a, np.radians(row.alpha_deg)
            )
        assert poses[-1] == pytest.approx(fk_matrix(arm, q), abs=1e-9)


def test_the_link_meshes_have_the_simulators_size(cfg) -> None:
    """Each link capsule runs from its frame's origin to (a_i, 0, d_i) with the simulator's link radius
    (robots/sim/sim_params.toml), the end link 0.025 m short of frame {4} as robots/sim/mjcf.py builds it."""
    look = arm3d.sim_look()
    assert look.link_radius_m == pytest.approx(0.018)
    meshes = arm3d.link_meshes(cfg.arm, look)
    assert len(meshes) == len(cfg.arm.dh) + 1
    r = look.link_radius_m
    for i, (row, mesh) in enumerate(zip(cfg.arm.dh, meshes, strict=False)):
        lo, hi = mesh.bounds
        reach = row.a - (0.025 if i == len(cfg.arm.dh) - 1 else 0.0)
        if row.a > 0:
            assert hi[0] == pytest.approx(reach + r, abs=1e-3), (i, hi)
            assert lo[0] == pytest.approx(-max(r, arm3d.SERVO_RADIUS_M), abs=1e-3)
        else:  # the waist: a vertical link of length d1 over its servo
            assert hi[2] == pytest.approx(max(row.d + r, arm3d.SERVO_LENGTH_M / 2), abs=1e-3), hi


def test_the_tree_is_the_simulators_scene(cfg) -> None:
    from palmpick.robots.sim.scene import make_scene

    scene = make_scene(cfg, 12, 7)
    tree = tree3d.tree_of(scene)
    trunk = tree.wood[0]
    assert trunk[0] == (scene.trunk_m[0], scene.trunk_m[1], scene.ground_z_m)
    assert trunk[1][2] > max(f.position_m[2] for f in scene.fruits)  # above every fruit
    assert len(tree.wood) == 1 + len(scene.fruits)  # a branch to every fruit's stalk
    for f, branch, stalk in zip(scene.fruits, tree.wood[1:], tree.stalks, strict=True):
        anchor = (f.position_m[0], f.position_m[1], f.position_m[2] + f.radius_m + f.stalk_m)
        assert branch[1] == pytest.approx(anchor) and stalk[1] == pytest.approx(anchor)
    assert len(tree.leaves) == len(scene.leaves) > 0
    meshes = tree3d.meshes(tree)
    wood = meshes["wood"][0]
    assert wood.bounds[0][2] == pytest.approx(scene.ground_z_m - 0.035, abs=1e-3)  # the trunk's round foot


def test_the_scene_fits_software_webgl(cfg) -> None:
    """The 3D view for Chromium's software WebGL on two cores: the tree in three meshes (draw calls)
    however many fruit hang, the arm and its ghost five meshes each; triangles counted."""
    from palmpick.robots.sim.scene import make_scene

    scene = make_scene(cfg, 12, 7)
    tree = tree3d.meshes(tree3d.tree_of(scene))
    arm = arm3d.link_meshes(cfg.arm, arm3d.sim_look())
    tri_tree = sum(len(m.faces) for m, _ in tree.values())
    tri_arm = sum(len(m.faces) for m in arm)
    total = tri_tree + 2 * tri_arm
    print(f"tree {len(tree)} meshes {tri_tree} triangles; arm {len(arm)} meshes {tri_arm} triangles (x2)")
    assert len(tree) == 3 and len(arm) == 5
    assert total < 20_000, total  # swiftshader draws ~1e5 triangles a frame at a few frames/s on 2 cores


def _state(*events) -> InterfaceState:
    st = InterfaceState(clock=lambda: 100.0)  # every event received at 100 s; the bar is asked at `now`
    for topic, payload in events:
        st(topic, 0, payload)
    return st


def test_the_status_bar_names_the_state_the_hold_and_the_link() -> None:
    st = _state(
        ("mode", ModeChange("ready", collaborative=True)),
        ("joints/state", JointsState((90, 60, -100, 40), "cutting")),
        ("joints/command", JointsCommand((90, 60, -100, 40), 60.0, True, "keepout:basket")),
        ("joints/ack", JointsAck(7, 1.25, (90, 60, -100, 40), (0, 32))),
    )
    text = status_bar(st.view(), "sim (MuJoCo)", True, "dragged", 100.2)
    assert "**Robot**: connected: sim (MuJoCo)" in text
    assert "**Mode**: ready · collaborative on" in text
    assert "**Pick phase**: cutting" in text
    assert "**Holds**: keepout:basket" in text
    assert "**Link**: OK, last reply 0.20 s ago, response 1.2 ms, servo error bits 0x20" in text
    assert "SILENT for 2.5 s" in status_bar(st.view(), "sim (MuJoCo)", True, "dragged", 102.5)


def test_after_a_disconnect_the_bar_shows_nothing_of_the_old_robot() -> None:
    st = _state(
        ("mode", ModeChange("ready", collaborative=True)),
        ("joints/state", JointsState((90, 60, -100, 40), "idle")),
        ("joints/ack", JointsAck(7, 1.25, (90, 60, -100, 40), ())),
        ("mode", RobotModeChange("stopped", collaborative=False, robot=None)),  # what detach() publishes
    )
    st.forget_arm()
    text = status_bar(st.view(), "not connected (disconnected)", False, "dragged", 100.0)
    assert "NOT CONNECTED (disconnected): the arm is not drawn" in text
    assert "**Mode**: stopped · collaborative off" in text
    assert "ready" not in text and "Link" not in text and "Pick phase" not in text


def test_a_robot_without_a_line_shows_its_commands_and_acknowledgements() -> None:
    st = _state(
        ("joints/command", JointsCommand((90.0, 60.5, -100.25, 40.0), 60.0, False, None)),
        ("joints/ack", JointsAck(3, 0.9, (90.0, 60.0, -100.0, 40.0), ())),
    )
    v = st.view()
    assert v.traffic == "calls"
    assert v.tx[-1][1] == "joints   90.00   60.50 -100.25   40.00 at 60 deg/s"
    assert v.rx[-1][1] == "ack 3 joints   90.00   60.00 -100.00   40.00 in 0.9 ms"
    st("serial/tx", 0, {"line": "c 4 9000 6050 -10025 4000"})  # a lower computer: its own lines
    assert st.view().traffic == "serial" and st.view().tx[-1][1] == "c 4 9000 6050 -10025 4000"


def test_self_check_results_are_words() -> None:
    text = format_check([CheckItem("communication", True, "ok"), CheckItem("Leap data", False, "none")])
    assert text.startswith("PASS **communication**") and "FAIL **Leap data**" in text
    assert all(ord(c) < 0x2000 for c in text)  # nothing an emoji font would be needed for


def test_a_taken_port_is_an_error_unless_any_port_was_asked(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortTaken, match=f"port {port} on 127.0.0.1 is taken"):
            check_port("127.0.0.1", port)
        check_port("127.0.0.1", 0)  # any free one: nothing to check
        session = tmp_path / "s.mcap"
        r = subprocess.run(
            [sys.executable, "-m", "palmpick.cli", "serve", "--port", str(port), "--record", str(session)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.strip().splitlines() == [
        f"palmpick serve: port {port} on 127.0.0.1 is taken (another palmpick serve or demo?): stop that "
        "one, or give another --port (--port 0 picks a free one)"
    ]
    assert not session.exists()  # nothing was opened, nothing recorded
