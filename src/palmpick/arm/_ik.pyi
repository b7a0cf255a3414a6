# The compiled IK kernel's interface (arm/_ik_c/ik.c): what mypy knows of the C extension.
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

class Solver:
    """One arm's IK kernel: Solver(params) with selection.kernel_params' 28 numbers."""

    def __init__(self, params: Sequence[float], /) -> None: ...
    def solve(
        self, x: float, y: float, z: float, prev: Sequence[float] | None = None, /
    ) -> tuple[float, float, float, float] | int:
        """A 4-tuple of joints (deg), or the reason code (selection.REASONS)."""
    def batch(
        self,
        targets: npt.NDArray[np.float64],
        prev: npt.NDArray[np.float64] | None,
        out: npt.NDArray[np.float64],
        codes: npt.NDArray[np.int8],
        /,
    ) -> int: ...
    def floor(
        self, targets: npt.NDArray[np.float64], out: npt.NDArray[np.float64], codes: npt.NDArray[np.int8], /
    ) -> int: ...

def simd() -> str: ...
def atan2(y: float, x: float, /) -> float: ...
