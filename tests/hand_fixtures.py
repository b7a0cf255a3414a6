"""The shared Leap recordings (never copied into the repo): where they are, which files they must hold,
and the one way a test reaches them.

`data_file(rel)` is that way. The folder is ../shared/data/leap (or $PALMPICK_LEAP_DATA); the files it
must hold are listed, with their SHA-256, in tests/leap_data.sha256 (the folder's own SHA256SUMS, so the
list does not depend on the folder being there). Absent folder: unavailable() (skip locally, fail under
CI=true). A folder that is there but lacks a listed file, or holds a file that is not the listed one: an
error naming it. `recordings()` lists the recordings from the manifest, so a parametrised test never
shrinks to "empty parameter set" when the folder is missing: each case says why it did not run.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import pytest

from tests.conftest import unavailable

LEAP_DATA = Path(
    os.environ.get("PALMPICK_LEAP_DATA", Path(__file__).parents[1] / "../shared/data/leap")
).resolve()
MANIFEST = Path(__file__).with_name("leap_data.sha256")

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

_read: set[str] = set()  # the manifest paths the tests of this run asked for


@functools.cache
def manifest() -> dict[str, str]:
    """relative path -> SHA-256, every file the shared folder holds."""
    out = {}
    for line in MANIFEST.read_text().splitlines():
        digest, rel = line.split(maxsplit=1)
        out[rel] = digest
    return out


def is_recording(rel: str) -> bool:
    """A recording (.json or .json.lz frames), not a derived CSV or the README."""
    return rel.endswith((".json", ".lz")) and "/derived/" not in rel


def recordings(pattern: str = "*") -> list[str]:
    """The recordings in the manifest whose relative path matches `pattern` (Path.match), sorted."""
    return sorted(r for r in manifest() if is_recording(r) and Path(r).match(pattern))


def stem(path: str | Path) -> str:
    return Path(path).name.removesuffix(".lz").removesuffix(".json")


@functools.cache
def _state() -> str | None:
    """None if the folder is absent; else '' (whole) or what is missing, checked once a run."""
    if not LEAP_DATA.is_dir():
        return None
    missing = [rel for rel in manifest() if not (LEAP_DATA / rel).is_file()]
    return ", ".join(missing)


@functools.cache
def _digest(rel: str) -> str:
    return hashlib.sha256((LEAP_DATA / rel).read_bytes()).hexdigest()


def leap_data_present() -> bool:
    """Whether the folder is there (for what a module builds at import; its tests then call need_data)."""
    return _state() is not None


def need_data() -> Path:
    """The shared folder, whole: else unavailable() (absent) or an error naming the missing files."""
    state = _state()
    if state is None:
        unavailable(f"shared Leap recordings not found at {LEAP_DATA} (set PALMPICK_LEAP_DATA)")
    if state:
        pytest.fail(f"the shared Leap folder {LEAP_DATA} is incomplete, missing: {state}", pytrace=False)
    return LEAP_DATA


def data_file(rel: str) -> Path:
    """The shared file `rel` (a path the manifest lists), checked against its SHA-256."""
    assert rel in manifest(), f"{rel} is not in {MANIFEST.name}: the tests read only listed files"
    need_data()
    if _digest(rel) != manifest()[rel]:
        pytest.fail(f"{LEAP_DATA / rel} is not the listed file (SHA-256 differs)", pytrace=False)
    _read.add(rel)
    return LEAP_DATA / rel


def summary_line() -> str:
    n = sum(1 for r in _read if is_recording(r))
    total = len(recordings())
    if _state() is None:
        return f"leap data: absent at {LEAP_DATA}; the tests that read it were skipped (CI=true fails them)"
    return f"leap data: {n} of {total} recordings read by this run (and {len(_read) - n} other files), {LEAP_DATA}"
