"""The OpenCM 9.04 image build (firmware/image) for the tests: its build folder, configured if it is not, and
its own compile commands, so a test compiles a scratch file exactly as the image build compiles the original."""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FIRMWARE = REPO / "firmware"
IMAGE_SRC = FIRMWARE / "image"
IMAGE_BUILD = FIRMWARE / "build-image"
VENDOR = REPO.parent / "shared" / "vendor"
BOARD_PACKAGE = VENDOR / "OpenCM9.04" / "arduino" / "opencm_arduino" / "opencm9.04"
VARIANT = BOARD_PACKAGE / "variants" / "OpenCM904"
SKETCH = FIRMWARE / "platform" / "opencm904" / "palmpick_opencm904"


def configured_image_build() -> Path:
    """firmware/build-image, configured (a few seconds) when `make firmware-image` has not run yet."""
    if shutil.which("arm-none-eabi-g++") is None:
        pytest.fail("arm-none-eabi-g++ is missing: scripts/setup.sh installs gcc-arm-none-eabi")
    if not (IMAGE_BUILD / "compile_commands.json").is_file():
        subprocess.run(
            [
                "cmake",
                "-S",
                str(IMAGE_SRC),
                "-B",
                str(IMAGE_BUILD),
                f"-DCMAKE_TOOLCHAIN_FILE={IMAGE_SRC / 'toolchain.cmake'}",
            ],
            check=True,
            capture_output=True,
        )
    return IMAGE_BUILD


def built_image() -> Path:
    """The linked ELF (make test builds it before pytest; built here, incrementally, when missing)."""
    build = configured_image_build()
    elf = build / "palmpick_opencm904.elf"
    if not elf.is_file():
        subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True)
    return elf


def compile_like(
    original: str, source: Path, include_first: list[Path] = ()
) -> subprocess.CompletedProcess[str]:
    """Compiles `source` (syntax only) with the image build's command for the file named `original`;
    `include_first` folders are searched before the build's own (a scratch sketch folder)."""
    entries = json.loads((configured_image_build() / "compile_commands.json").read_text())
    entry = next(e for e in entries if e["file"].endswith(original))
    args = shlex.split(entry["command"])
    out = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("-o", "-c"):
            skip = True
            continue
        out.append(a)
    cmd = [out[0], *[f"-I{p}" for p in include_first], *out[1:], "-fsyntax-only", str(source)]
    return subprocess.run(cmd, cwd=entry["directory"], capture_output=True, text=True)
