"""Fruit perception on the simulator's own frames, against the scene's ground truth.

The frames are rendered once, in a subprocess (MuJoCo's EGL context is set up before mujoco is imported,
as tests/test_sim_robot.py does), with MuJoCo's segmentation image beside them: which fruit each pixel
shows. A detection belongs to the fruit that holds most of its pixels.

The 3D tolerance: the depth image is exact up to its buffer's resolution, at worst a 24-bit fixed-point
z-buffer, whose step at depth z is z^2 (1/near - 1/far) / 2^24 (a fraction of a micrometre here, with
near = znear * extent = 12 mm); what is left is the silhouette's and the support's pixel grid, one pixel's
footprint z / f at the fruit's range. So a fruit in full view is located within that footprint plus the
depth step. Ranged by size alone, a radius off by a pixel (tests/test_perception.py bounds it) scales the
distance D by 1 / r_px: the tolerance is D / r_px plus the footprint.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import REPO, need_extra

# frame {4} this far short of a fruit, along the ray from the base (the camera sits 6 cm behind frame {4})
STANDOFF_M = 0.08
SIZE = (240, 320)


def render_frames(path: str) -> None:
    """Render the test's frames to an .npz (run in a subprocess)."""
    import mujoco

    from palmpick.arm.selection import solve
    from palmpick.config import load_config
    from palmpick.robots.sim.camera import SimCamera, camera_pose
    from palmpick.robots.sim.mjcf import build_mjcf
    from palmpick.robots.sim.scene import make_scene

    cfg = load_config()
    scene = make_scene(cfg, 6, 21)
    model = mujoco.MjModel.from_xml_string(build_mjcf(cfg, scene))
    data = mujoco.MjData(model)
    jq = [model.jnt_qposadr[model.joint(j.name).id] for j in cfg.arm.joints]
    fruit_geom = {model.geom(f"{f.name}_geom").id: i for i, f in enumerate(scene.fruits)}
    h, w = SIZE
    cam = SimCamera(model, w, h)
    seg_r = mujoco.Renderer(model, h, w)
    seg_r.enable_segmentation_rendering()
    out: dict[str, list] = {
        k: [] for k in ("rgb", "depth", "pos", "mat", "fovy", "owner", "label", "fruit", "tree")
    }
    tree_geoms = {
        i
        for i in range(model.ngeom)
        if model.geom(i).name.startswith(("leaf", "branch_", "trunk"))
        or model.geom(i).name.endswith("_stalk")
    }

    from palmpick.perception import CameraIntrinsics, CameraPose

    def shares(owner, pose, k):
        return [
            _visible_share(owner, fi, np.array(f.position_m), f.radius_m, k, pose)[0]
            for fi, f in enumerate(scene.fruits)
        ]

    def shoot(target, label, want=None):
        """Render at the pose that puts frame {4} at target; with `want`, keep the frame only when
        want(visible shares of the fruit) names a fruit (stored beside the frame)."""
        q = solve(cfg.arm, target).joints_deg
        if q is None:
            return False
        data.qpos[jq] = np.radians(q)
        mujoco.mj_forward(model, data)
        seg_r.update_scene(data, camera="gripper_cam")
        seg = seg_r.render()
        owner = np.full((h, w), -1, dtype=np.int8)
        for gid, fi in fruit_geom.items():
            owner[(seg[..., 0] == gid) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)] = fi
        pos, mat, fovy = camera_pose(model, data, "gripper_cam")
        tree = float(
            (np.isin(seg[..., 0], list(tree_geoms)) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)).mean()
        )
        fi = -1
        if want is not None:
            pose, k = CameraPose.from_mujoco(pos, mat), CameraIntrinsics.from_fovy(fovy, w, h)
            fi = want(shares(owner, pose, k), tree)
            if fi is None:
                return False
        for k, v in (
            ("rgb", cam.render(data, "gripper_cam")),
            ("depth", cam.render_depth(data, "gripper_cam")),
            ("pos", pos),
            ("mat", mat),
            ("fovy", fovy),
            ("owner", owner),
            ("label", f"{label}{len(out['label'])}"),
            ("fruit", fi),  # the fruit `want` chose, -1 for none
            ("tree", tree),
        ):
            out[k].append(v)
        return True

    def first(lo, hi):
        return lambda sh, tree: next((i for i, x in enumerate(sh) if lo <= x < hi), None)

    def no_fruit(sh, tree):  # no fruit pixel, and some of the tree in view
        return -1 if max(sh) == 0 and tree > 0.02 else None

    # each fruit from STANDOFF_M in front, the waist turned 12 deg so that it shows beside the knife: kept
    # when some fruit is in full view; then from straight in front and lower, where the knife, a leaf or
    # the image's edge hides part of it: kept when some fruit is 50-90 % visible
    clean = occluded = 0

    def aim(p, standoff, dz, dth):
        r, th = math.hypot(p[0], p[1]) - standoff, math.atan2(p[1], p[0]) + math.radians(dth)
        return [r * math.cos(th), r * math.sin(th), p[2] + dz]

    for f in scene.fruits:
        p = np.array(f.position_m)
        if clean < 2 and shoot(aim(p, STANDOFF_M, -0.02, 12.0), "clean", first(0.95, 2.0)):
            clean += 1
        for standoff, dz in ((STANDOFF_M, -0.08), (0.10, -0.06)):
            if occluded < 2 and shoot(aim(p, standoff, dz, 0.0), "occluded", first(0.5, 0.9)):
                occluded += 1
    # away from every fruit, toward the sector's ends, where the tree's outer leaves and branches are
    away = 0
    for th in (40.0, 140.0, 50.0, 130.0, 30.0, 150.0):
        for z in (0.25, -0.05):
            t = math.radians(th)
            if away < 2 and shoot([0.3 * math.cos(t), 0.3 * math.sin(t), z], "away", no_fruit):
                away += 1
    # a sweep of the waist past fruit 0, 8 frames over 18 deg: from behind the knife out to the side
    p = np.array(scene.fruits[0].position_m)
    for k, dth in enumerate(np.linspace(2.0, 20.0, 8)):
        shoot(aim(p, STANDOFF_M, -0.02, float(dth)), f"sweep{k}")
    cam.close()
    seg_r.close()
    np.savez_compressed(
        path,
        **{k: np.array(v) for k, v in out.items()},
        centres=np.array([f.position_m for f in scene.fruits]),
        radii=np.array([f.radius_m for f in scene.fruits]),
        near=model.vis.map.znear * model.stat.extent,
        far=model.vis.map.zfar * model.stat.extent,
    )


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    need_extra("mujoco")
    path = tmp_path_factory.mktemp("perception") / "frames.npz"
    code = f"import sys; sys.path.insert(0, {str(REPO)!r}); from tests.test_perception_sim import render_frames; render_frames({str(path)!r})"
    env = dict(os.environ, MUJOCO_GL="egl")
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, cwd=REPO
    )
    assert out.returncode == 0, out.stderr
    z = np.load(path)
    return {k: z[k] for k in z.files}


def _frame(frames, label):
    """(rgb, depth, owner, intrinsics, pose) of a frame, or None when its pose was out of the arm's reach."""
    if label not in list(frames["label"]):
        return None
    i = list(frames["label"]).index(label)
    from palmpick.perception import CameraIntrinsics, CameraPose

    k = CameraIntrinsics.from_fovy(float(frames["fovy"][i]), SIZE[1], SIZE[0])
    pose = CameraPose.from_mujoco(frames["pos"][i], frames["mat"][i])
    return frames["rgb"][i], frames["depth"][i], frames["owner"][i], k, pose


def _owner(det, owner):
    ids = owner[det.support]
    ids = ids[ids >= 0]
    if ids.size == 0:
        return None
    best = np.bincount(ids).argmax()
    return int(best) if np.count_nonzero(ids == best) > 0.5 * det.support[0].size else None


def _visible_share(owner, fi, centre, radius, k, pose):
    """Visible pixels of fruit fi over its full silhouette's (the cone within asin(R / D) of its centre)."""
    pc = (centre - pose.position_m) @ pose.rotation
    dist = float(np.linalg.norm(pc))
    if pc[2] <= radius:
        return 0.0, float(pc[2])  # behind the camera, or around it
    vv, uu = np.mgrid[-200 : SIZE[0] + 200, -200 : SIZE[1] + 200]
    rays = k.rays(uu.ravel(), vv.ravel())
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    full = np.count_nonzero(rays @ (pc / dist) >= math.cos(math.asin(radius / dist)))
    if full == 0:
        return 0.0, float(pc[2])  # far outside the image
    return np.count_nonzero(owner == fi) / full, pc[2]


def _tolerance(z, k, near, far):
    step = z * z * (1 / near - 1 / far) / 2**24
    return z / k.fy + step


def test_rendered_fruit_are_located_within_a_pixel_footprint(frames, record_property):
    from palmpick.perception import ColourCircleDetector, locate_with_depth, locate_with_diameter

    det = ColourCircleDetector()
    full_view = 0
    worst = 0.0
    for lab, i in zip(frames["label"], frames["fruit"], strict=True):
        lab, i = str(lab), int(i)
        if not lab.startswith("clean"):
            continue
        centre = frames["centres"][i]
        rgb, depth, owner, k, pose = _frame(frames, lab)
        share, z = _visible_share(owner, i, centre, frames["radii"][i], k, pose)
        assert share >= 0.95
        full_view += 1
        mine = [d for d in det.detect(rgb, depth) if _owner(d, owner) == i]
        assert len(mine) == 1, f"fruit {i} in full view: {len(mine)} detections"
        d = mine[0]
        tol = _tolerance(z, k, float(frames["near"]), float(frames["far"]))
        f3 = locate_with_depth(d, depth, k, pose)
        err = float(np.linalg.norm(f3.position_m - centre))
        assert err < tol, f"fruit {i}: {err * 1e3:.2f} mm off, tolerance {tol * 1e3:.2f} mm"
        assert abs(f3.radius_m - frames["radii"][i]) < tol
        dist = float(np.linalg.norm(centre - pose.position_m))
        by_size = locate_with_diameter(d, k, 2 * frames["radii"][i], pose)
        tol_size = dist / d.radius_px + z / k.fy
        assert np.linalg.norm(by_size.position_m - centre) < tol_size
        worst = max(worst, err)
        print(
            f"fruit {i}: z {z:.3f} m, r {d.radius_px:.1f} px, error {err * 1e3:.3f} mm (tol {tol * 1e3:.2f})"
        )
    print(f"{full_view} fruit in full view, worst 3D error {worst * 1e3:.3f} mm")
    record_property("full_view_fruit", full_view)
    assert full_view >= 2


def test_occluded_rendered_fruit_are_found_and_placed(frames, record_property):
    """A fruit more than half visible behind a leaf or the knife is found, within 2 footprints (the fit
    has the visible part of the silhouette only; tests/test_perception.py has the exact occlusions)."""
    from palmpick.perception import ColourCircleDetector, locate_with_depth

    det = ColourCircleDetector()
    occluded = 0
    for lab, i in zip(frames["label"], frames["fruit"], strict=True):
        lab, i = str(lab), int(i)
        if not lab.startswith("occluded"):
            continue
        centre = frames["centres"][i]
        rgb, depth, owner, k, pose = _frame(frames, lab)
        share, z = _visible_share(owner, i, centre, frames["radii"][i], k, pose)
        assert 0.5 <= share < 0.9
        occluded += 1
        mine = [d for d in det.detect(rgb, depth) if _owner(d, owner) == i]
        assert mine, f"fruit {i}, {share:.0%} visible, not found"
        f3 = locate_with_depth(mine[0], depth, k, pose)
        err = float(np.linalg.norm(f3.position_m - centre))
        tol = 2 * _tolerance(z, k, float(frames["near"]), float(frames["far"]))
        print(f"fruit {i}: {share:.0%} visible, error {err * 1e3:.2f} mm (tol {tol * 1e3:.2f})")
        assert err < tol
    record_property("occluded_fruit", occluded)
    assert occluded >= 1


def test_no_fruit_in_view_no_detection(frames):
    from palmpick.perception import ColourCircleDetector

    det = ColourCircleDetector()
    empty = 0
    for i, lab in enumerate(frames["label"]):
        if not str(lab).startswith("away"):
            continue
        rgb, depth, owner, _, _ = _frame(frames, str(lab))
        assert not (owner >= 0).any()
        empty += 1
        print(f"{lab}: {frames['tree'][i]:.0%} of the frame is tree (bark, leaves, stalks)")
        assert det.detect(rgb, depth) == [] and det.detect(rgb) == []
    assert (
        empty >= 2
        and max(frames["tree"][i] for i, lab in enumerate(frames["label"]) if str(lab).startswith("away"))
        > 0.02
    )


def test_tracker_ids_are_stable_over_a_moving_camera(frames, record_property):
    from palmpick.perception import FruitPerception

    fp = FruitPerception()
    fruit_of_id: dict[int, int] = {}
    id_of_fruit: dict[int, int] = {}
    seen: dict[int, list[tuple[float, float]]] = {}
    sweep = [str(lab) for lab in frames["label"] if str(lab).startswith("sweep")]
    for lab in sweep:
        rgb, depth, owner, k, pose = _frame(frames, lab)
        for t in fp.update(rgb, depth, k, pose):
            fi = _owner(t.last.detection, owner)
            assert fi is not None
            assert fruit_of_id.setdefault(t.id, fi) == fi, (
                f"id {t.id} moved from fruit {fruit_of_id[t.id]} to {fi}"
            )
            assert id_of_fruit.setdefault(fi, t.id) == t.id, f"fruit {fi} got a second id {t.id}"
            seen.setdefault(t.id, []).append(t.last.detection.centre_px)
    # the camera's motion moved the fruit across the image: by more than a fruit's width, where a tracker in
    # pixels with the same gate would have lost them
    moved = {i: float(np.ptp(np.array(c)[:, 0])) for i, c in seen.items()}
    print(
        f"{len(sweep)} frames; ids -> fruit {fruit_of_id}; frames per id {[len(c) for c in seen.values()]}; "
        f"image travel (px) {moved}"
    )
    record_property("image_travel_px", max(moved.values(), default=0.0))
    assert (
        max(len(c) for c in seen.values()) >= len(sweep) - 2
    )  # confirmed at the 3rd frame, then every frame
    assert max(moved.values()) > 60


def test_the_camera_process_gives_depth_and_pose_beside_rgb(config):
    """robots/sim/camera_process.py's DepthCameraProcess, as the interface runs it: its own process, the
    arm's joints copied under the lock; the frame it returns places the fruit in view as the tests above."""
    need_extra("mujoco")
    import threading
    import time

    from palmpick.arm.selection import solve
    from palmpick.perception import (
        CameraIntrinsics,
        CameraPose,
        FruitPerception,
        PerceptionConfig,
        TrackerConfig,
    )
    from palmpick.robots.sim.camera_process import DepthCameraProcess
    from palmpick.robots.sim.robot import SimRobot
    from palmpick.robots.sim.scene import make_scene

    scene = make_scene(config, 6, 21)  # the scene of the frames above, fruit 0 beside the knife
    p = np.array(scene.fruits[0].position_m)
    r, th = math.hypot(p[0], p[1]) - STANDOFF_M, math.atan2(p[1], p[0]) + math.radians(12.0)
    q = solve(config.arm, [r * math.cos(th), r * math.sin(th), p[2] - 0.02]).joints_deg
    robot = SimRobot(config, scene, initial_deg=q)
    cam = DepthCameraProcess(robot, threading.RLock(), SIZE)
    try:
        deadline = time.monotonic() + 120.0  # the renderer's imports take seconds on a busy machine
        frame = cam()
        while frame is None:
            assert time.monotonic() < deadline, "the camera process never became ready"
            time.sleep(0.2)
            frame = cam()
    finally:
        cam.close()
    rgb, depth, pos, mat, fovy = frame
    assert rgb.shape == (*SIZE, 3) and rgb.dtype == np.uint8 and depth.shape == SIZE
    assert np.isfinite(depth).all() and depth.min() > 0
    assert fovy == 70.0  # gripper_cam in robots/sim/mjcf.py
    k = CameraIntrinsics.from_fovy(fovy, SIZE[1], SIZE[0])
    fp = FruitPerception(PerceptionConfig(tracker=TrackerConfig(confirm_frames=1)))
    tracks = fp.update(rgb, depth, k, CameraPose.from_mujoco(pos, mat))
    err = min(np.linalg.norm(t.position_m - p) for t in tracks)
    z = float(((p - pos) @ CameraPose.from_mujoco(pos, mat).rotation)[2])
    assert err < z / k.fy, f"{err * 1e3:.2f} mm"  # one pixel's footprint (the module docstring)


def test_bench_perception_command_line():
    need_extra("mujoco")
    from tests.conftest import run_cli

    out = run_cli("bench", "perception", "--json", "--frames", "3", "--seed", "5", timeout=300)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["kind"] == "perception" and res["frames"] == 3 and res["seed"] == 5
    for key in ("recall", "precision", "position_error_mm", "latency_ms", "eligible", "detections"):
        assert key in res
    bad = run_cli("bench", "perception", "--json", "--frames", "0")
    assert bad.returncode == 2 and "--frames" in bad.stderr
