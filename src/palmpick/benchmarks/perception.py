"""`palmpick bench perception`: the fruit detector against the simulated scene's ground truth.

Seeded scenes (robots/sim/scene.py, the demo's tree) are seen through the gripper camera from gripper poses
drawn in the working region (the paper's sector ring, Fig. 10: waist 30..150 deg, r 0.24..0.44 m, z
-0.09..0.27 m; r and z uniform, the waist within AIM_DEG of one of the tree's fruit), the gripper level
(eq. 22) and looking out at the tree; a pose the IK cannot take inside the limits' margin, or one with the
camera against a fruit, is drawn again. Per frame the truth is MuJoCo's segmentation
image (which pixels each fruit's geom covers) and each fruit's centre; a fruit's full silhouette is the cone
of rays within asin(R / D) of its centre, counted on the pixel grid extended past the image's edges.

- recall: of the fruit in view (centre in front of the camera and inside the image) and hidden by no more
  than half (visible pixels >= half the full silhouette's), the share a detection matched;
- a detection matches the fruit whose visible pixels hold most (over half) of the detection's own pixels,
  one detection a fruit; precision: of all detections (after FruitPerception's size check), the share that
  matched; precision_within_radius: the share that matched and was placed within the fruit's own radius of
  its centre (a target an assist can use);
- position error: |estimated - true centre| in frame {0}, over the matched fruit that count for recall, from
  the depth image (the simulator's; the sphere fit, and the central ray alone for comparison) and from the
  known diameter alone (a USB camera's way, with the config's diameter, where the scene's fruit are 52-60 mm);
- latency: detection + 3D location per frame (wall and process CPU time), the render apart.
"""

from __future__ import annotations

import math
import os
import platform
import time
from typing import Any

import numpy as np

from palmpick.config import RobotConfig

REGION_WAIST_DEG = (30.0, 150.0)
REGION_R_M = (0.24, 0.44)
REGION_Z_M = (-0.09, 0.27)
SIZE = (240, 320)  # the page's gripper camera (hmi/robot_view.py)
AIM_DEG = 25.0
MIN_CLEARANCE_M = 0.03  # camera to a fruit's surface: nearer, the view is a wall of orange


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _gt(cam_pos, cam_rot_cv, k, seg, fruit_geoms, radii, centres) -> list[dict[str, Any]]:
    """Per fruit: projected centre and radius (px), visible and full silhouette pixels, in front or not."""
    h, w = SIZE
    out = []
    geom_ids = seg[..., 0]
    is_geom = seg[..., 1] == 5  # mjOBJ_GEOM
    for gid, rad, c in zip(fruit_geoms, radii, centres, strict=True):
        pc = (c - cam_pos) @ cam_rot_cv  # into the OpenCV camera frame
        dist = float(np.linalg.norm(pc))
        visible = int(np.count_nonzero(is_geom & (geom_ids == gid)))
        if pc[2] <= 0 or dist <= rad:
            out.append({"front": False, "visible": visible, "full": 0, "in_image": False})
            continue
        u = k.fx * pc[0] / pc[2] + k.cx
        v = k.fy * pc[1] / pc[2] + k.cy
        alpha = math.asin(rad / dist)
        # the silhouette's pixels on the grid extended around the image (a fruit cut by the edge is hidden there)
        r_px = k.fy * math.tan(alpha) * 1.5 + 2
        u0, u1 = int(math.floor(u - r_px)), int(math.ceil(u + r_px))
        v0, v1 = int(math.floor(v - r_px)), int(math.ceil(v + r_px))
        vv, uu = np.mgrid[v0 : v1 + 1, u0 : u1 + 1]
        rays = k.rays(uu.ravel(), vv.ravel())
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        full = int(np.count_nonzero(rays @ (pc / dist) >= math.cos(alpha)))
        out.append(
            {
                "front": True,
                "u": u,
                "v": v,
                "r_px": k.fy * math.tan(alpha),
                "visible": visible,
                "full": full,
                "in_image": -0.5 <= u < w - 0.5 and -0.5 <= v < h - 0.5,
            }
        )
    return out


def run(
    cfg: RobotConfig,
    seed: int = 1,
    frames: int = 200,
    scenes: int = 4,
    fruits: int = 12,
    misses: list | None = None,
) -> dict[str, Any]:
    """The figures of the module docstring; `misses`, when given, collects (rgb, depth, fruit's truth) of
    every counted fruit the detector missed, to look at."""
    # headless rendering through EGL unless the user chose another back-end; before mujoco is first imported
    # (palmpick.robots.sim does the same, but mujoco comes first here)
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from palmpick.arm.selection import solve
    from palmpick.perception import CameraIntrinsics, CameraPose, FruitPerception
    from palmpick.perception.colour_detector import ColourCircleDetector
    from palmpick.perception.geometry import locate_with_depth, locate_with_diameter
    from palmpick.robots.sim.camera import SimCamera, camera_pose
    from palmpick.robots.sim.mjcf import build_mjcf
    from palmpick.robots.sim.scene import make_scene

    rng = np.random.default_rng(seed)
    fp = FruitPerception(cfg.perception)
    det: ColourCircleDetector = fp.detector  # type: ignore[assignment]
    diameter = fp.config.fruit_diameter_m
    h, w = SIZE
    eligible = found = detections = true_pos = within_radius = dropped_by_size = 0
    err_depth: list[float] = []
    err_diam: list[float] = []
    err_ray: list[float] = []
    lat_ms: list[float] = []
    cpu_ms: list[float] = []
    render_ms: list[float] = []
    no_fruit_frames = no_fruit_false = 0
    per_scene = max(1, math.ceil(frames / scenes))
    done = 0
    lim = cfg.arm.limits_deg
    margin = cfg.safety.limit_margin_deg
    for s in range(scenes):
        if done >= frames:
            break
        scene = make_scene(cfg, fruits, seed * 1000 + s)
        model = mujoco.MjModel.from_xml_string(build_mjcf(cfg, scene))
        data = mujoco.MjData(model)
        jq = [model.jnt_qposadr[model.joint(j.name).id] for j in cfg.arm.joints]
        fruit_geoms = [model.geom(f"{f.name}_geom").id for f in scene.fruits]
        radii = [f.radius_m for f in scene.fruits]
        centres = [np.array(f.position_m) for f in scene.fruits]
        cam = SimCamera(model, w, h)
        seg_r = mujoco.Renderer(model, h, w)
        seg_r.enable_segmentation_rendering()
        try:
            n_here = 0
            tries = 0
            while n_here < per_scene and done < frames:
                tries += 1
                if tries > 200 * per_scene:
                    raise RuntimeError("could not draw reachable gripper poses in the working region")
                # the waist toward one of the tree's fruit, give or take AIM_DEG: looking at the tree
                aim = centres[int(rng.integers(len(centres)))]
                th0 = math.degrees(math.atan2(aim[1], aim[0]))
                th = math.radians(float(np.clip(th0 + rng.uniform(-AIM_DEG, AIM_DEG), *REGION_WAIST_DEG)))
                r = rng.uniform(*REGION_R_M)
                z = rng.uniform(*REGION_Z_M)
                target = np.array([r * math.cos(th), r * math.sin(th), z])
                q = solve(cfg.arm, target).joints_deg
                if q is None or np.any(q < lim[:, 0] + margin) or np.any(q > lim[:, 1] - margin):
                    continue
                data.qpos[jq] = np.radians(q)
                mujoco.mj_forward(model, data)
                pos, mat, fovy = camera_pose(model, data, "gripper_cam")
                if any(
                    np.linalg.norm(c - pos) - rr < MIN_CLEARANCE_M
                    for c, rr in zip(centres, radii, strict=True)
                ):
                    continue
                k = CameraIntrinsics.from_fovy(fovy, w, h)
                pose = CameraPose.from_mujoco(pos, mat)
                t0 = time.perf_counter()
                rgb = cam.render(data, "gripper_cam")
                depth = cam.render_depth(data, "gripper_cam")
                render_ms.append((time.perf_counter() - t0) * 1e3)
                seg_r.update_scene(data, camera="gripper_cam")
                seg = seg_r.render()
                truth = _gt(pos, pose.rotation, k, seg, fruit_geoms, radii, centres)

                c0, t0 = time.process_time(), time.perf_counter()
                # what FruitPerception.update does before the tracker: detect, place, drop implausible sizes
                all_dets = det.detect(rgb, depth)
                located = fp.locate(all_dets, depth, k, pose)
                dets = [f.detection for f in located]
                lat_ms.append((time.perf_counter() - t0) * 1e3)
                cpu_ms.append((time.process_time() - c0) * 1e3)

                n_here += 1
                done += 1
                detections += len(dets)
                dropped_by_size += len(all_dets) - len(dets)
                claimed: set[int] = set()
                matched: dict[int, int] = {}
                for di, d in enumerate(dets):
                    # the fruit whose visible pixels hold most of the detection's own pixels
                    owner = None
                    if d.support is not None and d.support[0].size:
                        ids = seg[d.support[0], d.support[1], 0]
                        kinds = seg[d.support[0], d.support[1], 1]
                        votes = [int(np.count_nonzero((ids == g) & (kinds == 5))) for g in fruit_geoms]
                        best = int(np.argmax(votes))
                        if votes[best] > 0.5 * d.support[0].size:
                            owner = best
                    if owner is not None and owner not in claimed:
                        claimed.add(owner)
                        matched[owner] = di
                        true_pos += 1
                        f3 = located[di]
                        if f3 is not None and np.linalg.norm(f3.position_m - centres[owner]) <= radii[owner]:
                            within_radius += 1
                any_visible = any(t["visible"] > 0 for t in truth)
                if not any_visible:
                    no_fruit_frames += 1
                    no_fruit_false += len(dets)
                for fi, t in enumerate(truth):
                    if not (
                        t["front"] and t["in_image"] and t["full"] > 0 and t["visible"] >= 0.5 * t["full"]
                    ):
                        continue
                    eligible += 1
                    if fi not in matched:
                        if misses is not None:
                            misses.append((rgb.copy(), depth.copy(), t, all_dets))
                        continue
                    found += 1
                    d = dets[matched[fi]]
                    f3 = located[matched[fi]]
                    if f3 is not None:
                        err_depth.append(float(np.linalg.norm(f3.position_m - centres[fi])) * 1e3)
                    f2 = locate_with_diameter(d, k, diameter, pose)
                    err_diam.append(float(np.linalg.norm(f2.position_m - centres[fi])) * 1e3)
                    f1 = locate_with_depth(d, depth, k, pose, sphere=False)
                    if f1 is not None:
                        err_ray.append(float(np.linalg.norm(f1.position_m - centres[fi])) * 1e3)
        finally:
            cam.close()
            seg_r.close()

    def stats(v: list[float]) -> dict[str, float | None]:
        return {"median": _percentile(v, 50), "p90": _percentile(v, 90), "n": len(v)}

    return {
        "kind": "perception",
        "seed": seed,
        "frames": done,
        "scenes": scenes,
        "fruits_per_scene": fruits,
        "image": {"width": w, "height": h, "camera": "gripper_cam"},
        "detector": type(det).__name__,
        "components_backend": det.config.backend,
        "eligible": eligible,
        "found": found,
        "recall": found / eligible if eligible else None,
        "detections": detections,
        "detections_dropped_by_size": dropped_by_size,
        "true_positives": true_pos,
        "precision": true_pos / detections if detections else None,
        # detections placed within the fruit's own radius of its true centre (a target the assist can use)
        "precision_within_radius": within_radius / detections if detections else None,
        "frames_without_fruit": no_fruit_frames,
        "false_detections_without_fruit": no_fruit_false,
        "position_error_mm": {
            "depth": stats(err_depth),
            "depth_central_ray": stats(err_ray),
            "known_diameter": stats(err_diam),
        },
        "fruit_diameter_m": diameter,
        "latency_ms": stats(lat_ms),
        "cpu_ms": stats(cpu_ms),
        "render_ms": stats(render_ms),
        "machine": {
            "python": platform.python_version(),
            "processor": platform.machine(),
            "load_average": os.getloadavg()[0],  # the machine is shared: latency is read against it
        },
    }


def from_cli(cfg: RobotConfig, args) -> dict[str, Any]:
    seed = getattr(args, "seed", None)
    frames = getattr(args, "frames", None)
    if getattr(args, "quick", False) and frames is None:
        frames = 40
    return run(cfg, seed=1 if seed is None else int(seed), frames=200 if frames is None else int(frames))
