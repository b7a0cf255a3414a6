"""Figures of the arm: Fig. 5 (postures for Table 2's points) and Fig. 10 (workspace and sector ring)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from palmpick.arm.kinematics import frame_origins  # noqa: E402
from palmpick.arm.model import ArmModel  # noqa: E402


def plot_table2(arm: ArmModel, rows, path: str) -> None:
    fig = plt.figure(figsize=(11, 5.2))
    for k, (title, pick) in enumerate(
        [
            ("(a) optimised solution (palmpick)", lambda r: r.result.joints_deg),
            ("(b) the other branch", lambda r: r.other),
        ]
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        for r in rows:
            q = pick(r)
            if q is None:
                continue
            pts = frame_origins(arm, q)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", ms=3, lw=2, label=r.point)
            ax.text(*r.target_m, r.point)
        ax.set_xlabel("x0 (m)")
        ax.set_ylabel("y0 (m)")
        ax.set_zlabel("z0 (m)")
        ax.set_xlim(-0.5, 0.5)
        ax.set_ylim(-0.1, 0.5)
        ax.set_zlim(-0.1, 0.5)
        ax.set_title(title)
        ax.legend(loc="upper left", fontsize=7)
    fig.suptitle("Fig. 5: postures reaching Table 2's points A-E")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_workspace(arm: ArmModel, ws, ring: dict, path: str) -> None:
    """ws: workspace.Workspace; ring: {"theta_deg": (lo, hi), "r_m": (lo, hi), "z_m": (lo, hi)}."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5.5))
    # (a) top view: every reachable level-gripper point with the waist in its working range
    ax1.scatter(
        ws.top_xy[:, 0], ws.top_xy[:, 1], s=0.3, c="tab:blue", alpha=0.25, label="reachable (level gripper)"
    )
    th = np.radians(np.linspace(ring["theta_deg"][0], ring["theta_deg"][1], 100))
    r0, r1 = ring["r_m"]
    ax1.fill(
        np.concatenate([r1 * np.cos(th), r0 * np.cos(th[::-1])]),
        np.concatenate([r1 * np.sin(th), r0 * np.sin(th[::-1])]),
        facecolor="none",
        edgecolor="red",
        lw=2,
        label="working sector ring",
    )
    ax1.set_aspect("equal")
    ax1.set_xlabel("x0 (m)")
    ax1.set_ylabel("y0 (m)")
    ax1.set_title("(a) top view, waist in [0, 180] deg")
    ax1.legend(loc="lower left", fontsize=8)
    # (b) cross-section x0 = 0: reach (y0) against height (z0)
    ax2.scatter(ws.section_rz[:, 0], ws.section_rz[:, 1], s=0.3, c="tab:blue", alpha=0.25)
    z0, z1 = ring["z_m"]
    ax2.add_patch(
        plt.Rectangle((r0, z0), r1 - r0, z1 - z0, fill=False, ec="red", lw=2, label="working region")
    )
    if len(ws.unreachable_rz):
        ax2.scatter(
            ws.unreachable_rz[:, 0],
            ws.unreachable_rz[:, 1],
            s=4,
            c="black",
            label=f"no solution in the region ({len(ws.unreachable_rz)} of {ws.region_samples})",
        )
    ax2.axhline(0, color="grey", lw=0.5)
    ax2.set_aspect("equal")
    ax2.set_xlabel("y0 (m), waist at 90 deg")
    ax2.set_ylabel("z0 (m)")
    ax2.set_title("(b) cross-section x0 = 0")
    ax2.legend(loc="lower left", fontsize=8)
    fig.suptitle("Fig. 10: working region of the end actuator")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
