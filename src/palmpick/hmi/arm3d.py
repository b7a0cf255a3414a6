"""The arm in the 3D view as the simulator builds it (robots/sim/mjcf.py): per D-H row of eq. (1) a link
capsule from frame {i-1} to frame {i} with the row's servo drawn as a short cylinder on its joint axis
z_{i-1}, and the gripper (palm and jaws) in frame {4}.

Each link is one mesh fixed in its own frame, moved by a pose update (position + quaternion) per refresh:
the page sends a few numbers per link, never the vertices again, which keeps the scene within what
Chromium's software WebGL draws on two cores. The measured arm is solid; the commanded pose is the same
model drawn pale and translucent (the "ghost"), named in the page's legend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from palmpick.arm.kinematics import dh_transform
from palmpick.arm.model import ArmModel
from palmpick.control.keepout import GRIPPER_REACH_M

SERVO_RADIUS_M = 0.024  # the Dynamixel housing on each joint axis, drawn as a cylinder
SERVO_LENGTH_M = 0.05
SECTIONS = 12  # facets around a cylinder: enough to read as round, few triangles for software WebGL


@dataclass(frozen=True)
class ArmLook:
    link_radius_m: float = 0.018  # robots/sim/sim_params.toml [links] radius_m
    jaw_length_m: float = 0.06  # [gripper] jaw_length_m
    jaw_open_m: float = 0.02  # drawn half open
    link_color: tuple[int, int, int] = (190, 190, 205)
    servo_color: tuple[int, int, int] = (45, 45, 50)
    opacity: float | None = None


MEASURED = ArmLook()
GHOST = ArmLook(link_color=(120, 160, 235), servo_color=(120, 160, 235), opacity=0.35)


def sim_look() -> ArmLook:
    """The simulator's own link radius and jaw length (sim_params.toml), when the simulator ships."""
    try:
        from palmpick.robots.sim.mjcf import sim_params
    except ImportError:  # pragma: no cover - a build without the simulator
        return MEASURED
    p = sim_params()
    return ArmLook(
        link_radius_m=float(p["links"]["radius_m"]), jaw_length_m=float(p["gripper"]["jaw_length_m"])
    )


def _segment_capsule(p0: np.ndarray, p1: np.ndarray, radius: float) -> trimesh.Trimesh:
    length = float(np.linalg.norm(p1 - p0))
    cap = trimesh.creation.capsule(height=length, radius=radius, count=[SECTIONS, SECTIONS // 2])
    # trimesh's capsule is centred on the origin along z: put its first end there, then turn +z onto p1 - p0
    cap.apply_translation((0.0, 0.0, length / 2))
    cap.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], (p1 - p0) / length))
    cap.apply_translation(p0)
    return cap


def link_meshes(arm: ArmModel, look: ArmLook = MEASURED) -> list[trimesh.Trimesh]:
    """One mesh per D-H row, in the frame Rz(theta_i) of frame {i-1}, and the gripper in frame {4}."""
    out = []
    for i, row in enumerate(arm.dh):
        parts = []
        end = np.array([row.a - (0.025 if i == len(arm.dh) - 1 else 0.0), 0.0, row.d])  # as mjcf.py
        if float(np.linalg.norm(end)) > 1e-6:
            parts.append(_segment_capsule(np.zeros(3), end, look.link_radius_m))
        servo = trimesh.creation.cylinder(radius=SERVO_RADIUS_M, height=SERVO_LENGTH_M, sections=SECTIONS)
        parts.append(servo)
        out.append(_coloured(parts, look))
    palm = trimesh.creation.box(extents=(0.012, 0.04, 0.1))
    palm.apply_translation((-0.03, 0.0, 0.0))
    jaws = []
    jx = GRIPPER_REACH_M - look.jaw_length_m / 2
    for sign in (1.0, -1.0):
        jaw = trimesh.creation.box(extents=(look.jaw_length_m, 0.024, 0.008))
        jaw.apply_translation((jx, 0.0, sign * (0.004 + look.jaw_open_m)))
        jaws.append(jaw)
    out.append(_coloured([palm, *jaws], look, dark=True))
    return out


def _coloured(parts: list[trimesh.Trimesh], look: ArmLook, dark: bool = False) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)  # meshes in, one mesh out (its stubs say Geometry)
    mesh.metadata["color"] = look.servo_color if dark else look.link_color
    return mesh


def link_poses(arm: ArmModel, joints_deg) -> list[np.ndarray]:
    """The 4x4 pose of each mesh of link_meshes(): T_{0,i-1} Rz(theta_i + offset), then T_04."""
    T = np.eye(4)
    poses = []
    for row, q in zip(arm.dh, joints_deg, strict=True):
        th = math.radians(float(q) + row.theta_offset_deg)
        rz = np.eye(4)
        rz[:2, :2] = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
        poses.append(T @ rz)
        T = T @ dh_transform(th, row.d, row.a, math.radians(row.alpha_deg))
    poses.append(T)
    return poses


def wxyz(T: np.ndarray) -> tuple[float, float, float, float]:
    q = trimesh.transformations.quaternion_from_matrix(T)  # (w, x, y, z)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


class ArmDrawing:
    """An arm's meshes in a viser scene, posed from joint angles; hidden while no angles are known."""

    def __init__(self, scene: Any, name: str, arm: ArmModel, look: ArmLook) -> None:
        self.arm = arm
        self.nodes = []
        for i, mesh in enumerate(link_meshes(arm, look)):
            self.nodes.append(
                scene.add_mesh_simple(
                    f"{name}/link{i + 1}",
                    np.asarray(mesh.vertices, dtype=np.float32),
                    np.asarray(mesh.faces, dtype=np.uint32),
                    color=mesh.metadata["color"],
                    opacity=look.opacity,
                    flat_shading=False,
                    cast_shadow=False,
                    receive_shadow=False,
                    visible=False,
                )
            )
        self.shown = False
        self._last: tuple[float, ...] | None = None

    def pose(self, joints_deg) -> np.ndarray:
        """Place the links at joints_deg; returns frame {4}'s origin (the tool point)."""
        poses = link_poses(self.arm, joints_deg)
        key = tuple(round(float(q), 3) for q in joints_deg)
        if key != self._last:  # a held arm sends nothing
            self._last = key
            for node, T in zip(self.nodes, poses, strict=True):
                node.position = tuple(float(x) for x in T[:3, 3])
                node.wxyz = wxyz(T)
        if not self.shown:
            self.show(True)
        return poses[-1][:3, 3]

    def show(self, visible: bool) -> None:
        self.shown = visible
        for node in self.nodes:
            if node.visible != visible:
                node.visible = visible
        if not visible:
            self._last = None
