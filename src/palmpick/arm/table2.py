"""The paper's Table 2 recomputed: palmpick's choice and the other branch beside the printed numbers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from palmpick.arm.kinematics import fk
from palmpick.arm.model import ArmModel
from palmpick.arm.selection import IKResult, solve
from palmpick.fields import vec3
from palmpick.paper import A_TO_B_ELBOW_DEG, TABLE2


@dataclass(frozen=True)
class Table2Row:
    point: str
    target_m: tuple[float, float, float]
    result: IKResult
    other: np.ndarray | None  # the branch with the same waist angle and theta3 > 0 (the paper's "random" one)
    printed_optimised: tuple[float, ...]
    printed_random: tuple[float, ...]
    printed_optimised_fk_err_mm: float  # how far FK of the printed row lands from the point
    printed_random_fk_err_mm: float

    @property
    def max_diff_deg(self) -> float:
        return float(np.max(np.abs(self.result.joints_deg - np.array(self.printed_optimised))))


def _fk_err_mm(arm: ArmModel, q, p) -> float:
    return float(np.linalg.norm(fk(arm, q) - np.array(p)) * 1000.0)


def compute(arm: ArmModel) -> list[Table2Row]:
    rows = []
    for name, ref in TABLE2.items():
        res = solve(arm, ref["p"])
        other = None
        for cand in res.candidates:
            if cand.branch == "atan2/theta3+":
                other = np.array(cand.joints_deg)
        rows.append(
            Table2Row(
                name,
                vec3(ref["p"]),
                res,
                other,
                ref["optimised"],
                ref["random"],
                _fk_err_mm(arm, ref["optimised"], ref["p"]),
                _fk_err_mm(arm, ref["random"], ref["p"]),
            )
        )
    return rows


def elbow_rotation_a_to_b(rows: list[Table2Row]) -> dict[str, float]:
    a, b = rows[0], rows[1]
    # Table 2's points A and B are reachable: both have an answer and the other elbow branch
    assert a.result.joints_deg is not None and b.result.joints_deg is not None and a.other is not None
    return {
        "optimised": float(abs(b.result.joints_deg[2] - a.result.joints_deg[2])),
        "random": float(abs(b.result.joints_deg[2] - a.other[2])),
        "paper_optimised": A_TO_B_ELBOW_DEG["optimised"],
        "paper_random": A_TO_B_ELBOW_DEG["random"],
    }
