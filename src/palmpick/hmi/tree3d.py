"""The simulated tree in the 3D view, shaped as the simulator builds it (robots/sim/mjcf.py): the trunk, a
branch to every fruit's stalk, the stalks, and the leaves (flat ellipsoids turned about z).

The wood is one mesh and the leaves another: two draw calls however many fruit hang, which Chromium's
software WebGL on two cores draws at the page's rate; the fruit stay spheres of their own (they move when
picked and turn green when in the basket).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

Segment = tuple[tuple[float, float, float], tuple[float, float, float], float]  # from, to, radius (m)
SECTIONS = 8
WOOD, LEAF, STALK = (115, 78, 40), (40, 140, 40), (80, 125, 30)


@dataclass(frozen=True)
class TreeShape:
    wood: tuple[Segment, ...]  # the trunk and the branches
    stalks: tuple[Segment, ...]
    leaves: tuple[
        tuple[tuple[float, float, float], tuple[float, float, float], float], ...
    ]  # centre, semi-axes, yaw deg


def tree_of(scene: Any) -> TreeShape:
    """The tree of a robots/sim Scene, with mjcf.py's dimensions (trunk 0.035 m, branches 0.006 m)."""
    tx, ty = scene.trunk_m
    ground = scene.ground_z_m
    fruits = scene.fruits
    top = max([f.position_m[2] + f.radius_m + f.stalk_m for f in fruits], default=0.3) + 0.05
    wood: list[Segment] = [((tx, ty, ground), (tx, ty, top), 0.035)]
    stalks: list[Segment] = []
    for f in fruits:
        x, y, z = f.position_m
        az = z + f.radius_m + f.stalk_m
        wood.append(((tx, ty, az + 0.06), (x, y, az), 0.006))
        stalks.append(((x, y, z + f.radius_m), (x, y, az), 0.002))
    leaves = tuple((tuple(lf.position_m), tuple(lf.size_m), float(lf.yaw_deg)) for lf in scene.leaves)
    return TreeShape(tuple(wood), tuple(stalks), leaves)


def _capsule(seg: Segment, sections: int = SECTIONS) -> trimesh.Trimesh:
    p0, p1, r = np.asarray(seg[0], float), np.asarray(seg[1], float), float(seg[2])
    length = float(np.linalg.norm(p1 - p0))
    cap = trimesh.creation.capsule(height=max(length, 1e-4), radius=r, count=[sections, sections // 2])
    cap.apply_translation((0.0, 0.0, length / 2))  # trimesh centres it on the origin: its first end there
    if length > 1e-9:
        cap.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], (p1 - p0) / length))
    cap.apply_translation(p0)
    return cap


def _leaf(centre, semi_axes, yaw_deg: float) -> trimesh.Trimesh:
    leaf = trimesh.creation.icosphere(subdivisions=1)
    leaf.apply_scale(semi_axes)
    leaf.apply_transform(trimesh.transformations.rotation_matrix(math.radians(yaw_deg), (0, 0, 1)))
    leaf.apply_translation(centre)
    return leaf


def _merge(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)  # meshes in, one mesh out (its stubs say Geometry)
    return mesh


def meshes(tree: TreeShape) -> dict[str, tuple[trimesh.Trimesh, tuple[int, int, int]]]:
    """name -> (one merged mesh, colour)."""
    out: dict[str, tuple[trimesh.Trimesh, tuple[int, int, int]]] = {}
    if tree.wood:
        out["wood"] = (_merge([_capsule(s) for s in tree.wood]), WOOD)
    if tree.stalks:
        out["stalks"] = (_merge([_capsule(s, 4) for s in tree.stalks]), STALK)
    if tree.leaves:
        out["leaves"] = (_merge([_leaf(*lf) for lf in tree.leaves]), LEAF)
    return out


def add_tree(scene: Any, tree: TreeShape | None) -> list[Any]:
    """The tree's meshes in a viser scene; their handles (removed when the robot changes)."""
    if tree is None:
        return []
    return [
        scene.add_mesh_simple(
            f"/tree/{name}",
            np.asarray(mesh.vertices, dtype=np.float32),
            np.asarray(mesh.faces, dtype=np.uint32),
            color=colour,
            cast_shadow=False,
            receive_shadow=False,
        )
        for name, (mesh, colour) in meshes(tree).items()
    ]


def triangle_count(tree: TreeShape) -> int:
    return sum(len(m.faces) for m, _ in meshes(tree).values())
