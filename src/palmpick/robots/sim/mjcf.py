"""MJCF generated from the robot config (D-H rows, limits, servos) and a Scene: the MuJoCo world.

The world frame is the robot base frame {0}. Body i carries joint i about its local z (the z_{i-1} axis of
standard D-H, eq. 1) and the link of D-H row i, Rz(theta_offset) Tz(d) Tx(a) Rx(alpha), to the next body,
so the MuJoCo joint angles are the D-H angles. Collision groups: the world (ground, pedestal, basket)
and fruit collide; fruit and the jaws collide; fruit do not collide with each other; arm links, leaves,
stalks and the tree are visual only (the safety layer keeps the arm out of the world's volumes).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

from palmpick.config import RobotConfig
from palmpick.control.keepout import GRIPPER_REACH_M
from palmpick.robots.sim.scene import Scene

WORLD = 'contype="1" conaffinity="1"'
FRUIT = 'contype="2" conaffinity="1"'
JAW = 'contype="4" conaffinity="2"'
VISUAL = 'contype="0" conaffinity="0"'


@cache
def sim_params() -> dict[str, Any]:
    return tomllib.loads(resources.files("palmpick.robots.sim").joinpath("sim_params.toml").read_text())


def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _quat_x(deg: float) -> str:
    h = math.radians(deg) / 2
    return _f(math.cos(h), math.sin(h), 0, 0)


def _quat_z(deg: float) -> str:
    h = math.radians(deg) / 2
    return _f(math.cos(h), 0, 0, math.sin(h))


@dataclass(frozen=True)
class ModelNames:
    joints: tuple[str, ...] = ("waist", "shoulder", "elbow", "wrist")


def build_mjcf(cfg: RobotConfig, scene: Scene) -> str:
    p = sim_params()
    arm = cfg.arm
    lr = p["links"]["radius_m"]
    masses = p["links"]["mass_kg"]
    g = p["gripper"]
    ground = scene.ground_z_m
    out: list[str] = []
    w = out.append
    w(f'<mujoco model="palmpick-{cfg.name}">')
    w('<compiler angle="radian" autolimits="true"/>')
    ph = p["physics"]
    w(f'<option timestep="{ph["timestep_s"]}" integrator="{ph["integrator"]}" gravity="0 0 -9.81"/>')
    w('<visual><global offwidth="640" offheight="480"/><quality shadowsize="1024"/></visual>')
    w("<asset>")
    w(
        '<texture name="grid" type="2d" builtin="checker" rgb1=".45 .38 .28" rgb2=".4 .33 .24" width="256" height="256"/>'
    )
    w('<material name="ground" texture="grid" texrepeat="8 8"/>')
    w('<material name="fruit" rgba="1 .55 .05 1"/><material name="leaf" rgba=".15 .55 .15 1"/>')
    w('<material name="wood" rgba=".45 .3 .15 1"/><material name="arm" rgba=".75 .75 .8 1"/>')
    w("</asset>")
    w("<default>")
    w('<geom solref="0.004 1" solimp="0.95 0.99 0.001"/>')
    w("</default>")
    w("<worldbody>")
    w('<light pos="0 -0.8 1.5" dir="0 0.5 -1" diffuse=".8 .8 .8"/>')
    w(f'<geom name="ground" type="plane" pos="0 0 {ground:.6g}" size="2 2 0.05" material="ground" {WORLD}/>')
    w(
        f'<geom name="pedestal" type="cylinder" fromto="0 0 {ground:.6g} 0 0 -0.005" size="0.07" '
        f'rgba=".3 .3 .3 1" {WORLD}/>'
    )
    # basket: floor and four walls
    b = scene.basket
    cx, cy = b.centre_m
    h, t = b.inner_m / 2, 0.005
    zc = ground + b.height_m / 2
    w(f'<body name="basket" pos="{_f(cx, cy, 0)}">')
    w(
        f'<geom name="basket_floor" type="box" pos="0 0 {ground + t:.6g}" size="{_f(h + t, h + t, t)}" rgba=".6 .4 .2 1" {WORLD}/>'
    )
    for i, (dx, dy, sx, sy) in enumerate(
        [(h + t, 0, t, h + t), (-h - t, 0, t, h + t), (0, h + t, h + t, t), (0, -h - t, h + t, t)]
    ):
        w(
            f'<geom name="basket_wall{i}" type="box" pos="{_f(dx, dy, zc)}" size="{_f(sx, sy, b.height_m / 2)}" '
            f'rgba=".6 .4 .2 1" {WORLD}/>'
        )
    w("</body>")
    # tree: trunk and a branch to every stalk's anchor (visual)
    tx, ty = scene.trunk_m
    top = max([f.position_m[2] + f.radius_m + f.stalk_m for f in scene.fruits], default=0.3) + 0.05
    w(
        f'<geom name="trunk" type="capsule" fromto="{_f(tx, ty, ground, tx, ty, top)}" size="0.035" material="wood" {VISUAL}/>'
    )
    for f in scene.fruits:
        ax, ay, az = f.position_m[0], f.position_m[1], f.position_m[2] + f.radius_m + f.stalk_m
        w(
            f'<geom name="branch_{f.name}" type="capsule" fromto="{_f(tx, ty, az + 0.06, ax, ay, az)}" size="0.006" '
            f'material="wood" {VISUAL}/>'
        )
    for i, leaf in enumerate(scene.leaves):
        w(
            f'<geom name="leaf{i}" type="ellipsoid" pos="{_f(*leaf.position_m)}" size="{_f(*leaf.size_m)}" '
            f'quat="{_quat_z(leaf.yaw_deg)}" material="leaf" {VISUAL}/>'
        )
    w('<camera name="operator" pos="0 -0.55 0.35" xyaxes="1 0 0 0 0.45 0.89" fovy="60"/>')
    # the arm: one body per D-H row
    for i, (row, joint) in enumerate(zip(arm.dh, arm.joints, strict=True)):
        lo, hi = (math.radians(v) for v in joint.limits_deg)
        sp = p["servo"][joint.servo.name]
        w(f'<body name="link{i + 1}">')
        w(
            f'<joint name="{joint.name}" type="hinge" axis="0 0 1" range="{_f(lo, hi)}" '
            f'armature="{sp["armature_kgm2"]}" damping="{sp["damping_nms_per_rad"]}"/>'
        )
        w(f'<body name="link{i + 1}_dh" quat="{_quat_z(row.theta_offset_deg)}">')
        end = (row.a - 0.025, 0, row.d) if i == 3 else (row.a, 0, row.d)
        if math.hypot(end[0], end[2]) > 1e-6:
            w(
                f'<geom name="link{i + 1}_geom" type="capsule" fromto="{_f(0, 0, 0, *end)}" size="{lr}" '
                f'mass="{masses[i]}" material="arm" {VISUAL}/>'
            )
        else:
            w(
                f'<geom name="link{i + 1}_geom" type="cylinder" size="0.04 0.02" mass="{masses[i]}" material="arm" {VISUAL}/>'
            )
        w(f'<body name="frame{i + 1}" pos="{_f(row.a, 0, row.d)}" quat="{_quat_x(row.alpha_deg)}">')
    # frame {4}: the gripper (x4 along the end link, y4 up when level, z4 the jaws' closing axis)
    jl = g["jaw_length_m"]
    jx = GRIPPER_REACH_M - jl / 2
    w('<site name="grasp" pos="0 0 0" size="0.004" rgba="1 0 0 1"/>')
    w('<body name="gripper">')
    w('<joint name="twist" type="hinge" axis="1 0 0" range="-2.4 2.4" armature="0.001" damping="0.01"/>')
    w(
        f'<geom name="palm" type="box" pos="-0.03 0 0" size="0.006 0.02 0.05" mass="{g["mass_kg"]}" rgba=".2 .2 .2 1" {VISUAL}/>'
    )
    w(
        '<geom name="knife" type="cylinder" pos="0.0 0.045 0" size="0.018 0.002" quat="0.7071 0.7071 0 0" mass="0.01" rgba=".8 .8 .85 1" contype="0" conaffinity="0"/>'
    )
    w('<camera name="gripper_cam" pos="-0.06 0.05 0" xyaxes="0 0 1 0.3 0.95 0" fovy="70"/>')
    for side, sign in (("left", 1), ("right", -1)):
        w(f'<body name="jaw_{side}">')
        w(
            f'<joint name="jaw_{side}" type="slide" axis="0 0 {sign}" range="0 {g["finger_open_m"]}" damping="2"/>'
        )
        w(
            f'<geom name="jaw_{side}_geom" type="box" pos="{_f(jx, 0, sign * 0.004)}" size="{_f(jl / 2, 0.012, 0.004)}" mass="0.01" friction="1.5 0.02 0.001" rgba=".1 .1 .1 1" {JAW}/>'
        )
        w("</body>")
    w("</body>")
    w("</body></body></body>" * 4)
    # fruit, each on a stalk: a ball-joint constraint at the stalk's top holds it until the knife cuts it
    for f in scene.fruits:
        stalk_top = f.radius_m + f.stalk_m
        w(f'<body name="{f.name}" pos="{_f(*f.position_m)}">')
        w(f'<joint name="{f.name}_free" type="free" damping="{sim_params()["fruit"]["stalk_damping"]}"/>')
        w(
            f'<geom name="{f.name}_geom" type="sphere" size="{f.radius_m:.6g}" mass="{p["fruit"]["mass_kg"]}" '
            f'material="fruit" friction="1.5 0.02 0.001" {FRUIT}/>'
        )
        w(
            f'<geom name="{f.name}_stalk" type="capsule" fromto="{_f(0, 0, f.radius_m, 0, 0, stalk_top)}" size="0.002" mass="0.001" rgba=".3 .5 .1 1" {VISUAL}/>'
        )
        w("</body>")
    w("</worldbody>")
    w("<equality>")
    for f in scene.fruits:
        # a stalk gives a little (solref 30 ms): a jaw that brushes a fruit pushes it aside, as on a tree
        w(
            f'<connect name="stalk_{f.name}" body1="{f.name}" anchor="{_f(0, 0, f.radius_m + f.stalk_m)}" '
            'solref="0.03 1"/>'
        )
        w(f'<weld name="grasp_{f.name}" body1="gripper" body2="{f.name}" active="false"/>')
    w("</equality>")
    w("<actuator>")
    for joint in arm.joints:
        sp = p["servo"][joint.servo.name]
        kp, kv, tau = sp["kp_nm_per_rad"], sp["kv_nms_per_rad"], sp["stall_torque_nm"]
        lo, hi = (math.radians(v) for v in joint.limits_deg)
        w(
            f'<general name="{joint.name}" joint="{joint.name}" gainprm="{kp}" biastype="affine" '
            f'biasprm="0 {-kp} {-kv}" ctrlrange="{_f(lo, hi)}" forcerange="{_f(-tau, tau)}"/>'
        )
    w(
        '<general name="twist" joint="twist" gainprm="5" biastype="affine" biasprm="0 -5 -0.2" ctrlrange="-2.4 2.4" forcerange="-1 1"/>'
    )
    for side in ("left", "right"):
        fn = g["finger_force_n"]
        w(
            f'<general name="jaw_{side}" joint="jaw_{side}" gainprm="400" biastype="affine" biasprm="0 -400 -10" '
            f'ctrlrange="0 {g["finger_open_m"]}" forcerange="{_f(-fn, fn)}"/>'
        )
    w("</actuator>")
    w("</mujoco>")
    return "\n".join(out)
