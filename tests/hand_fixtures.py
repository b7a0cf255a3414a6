"""Where the shared Leap recordings live (never copied into the repo) and what the README says of them."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

LEAP_DATA = Path(
    os.environ.get("PALMPICK_LEAP_DATA", Path(__file__).parents[1] / "../shared/data/leap")
).resolve()

# frames per file, from ../shared/data/leap/README.md
FRAME_COUNTS = {
    "wave": 111,
    "flapping": 328,
    "three-claps": 403,
    "Waiting-110fps": 326,
    "confidence-demo": 1080,
    "test-paddle-rightwards": 367,
    "grab": 374,
    "rollAndPitchWithEntry": 808,
    "confidence2": 368,
    "pinch-57fps": 133,
    "finger-tap-54fps": 89,
    "finger-tap-110fps": 140,
    "leapmotion-01": 362,
    "leapmotion-02": 235,
    "leapmotion-03": 490,
}


def recordings() -> list[Path]:
    """Every recording file in the shared folder (not the derived CSVs)."""
    if not LEAP_DATA.is_dir():
        return []
    return sorted(
        p for p in LEAP_DATA.rglob("*") if p.suffix in (".json", ".lz") and "derived" not in p.parts
    )


def stem(path: Path) -> str:
    return path.name.removesuffix(".lz").removesuffix(".json")


def need_data() -> None:
    if not LEAP_DATA.is_dir():
        pytest.skip(f"shared Leap recordings not found at {LEAP_DATA} (set PALMPICK_LEAP_DATA)")


def data_file(rel: str) -> Path:
    need_data()
    return LEAP_DATA / rel
