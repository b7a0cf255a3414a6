"""palmpick_board.h for the image build: the robot config's [board] pins, checked against the board's pin table.

Usage: python3 gen_board_header.py CONFIG.toml OUT.h [--variant VARIANT_DIR/variant.cpp]
The pins are checked against palmpick's copy of the pin table (what `palmpick` checks at config load) and,
with --variant (the image build), against the board package's own variant.cpp: the two tables must agree,
so a board package with another pin map stops the build instead of flashing a wrong wiring. The host build
of the sketch (firmware/CMakeLists.txt, against the shim) has no board package and uses palmpick's copy.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))

from palmpick.board_config import OPENCM904_PINS, BoardConfig, parse_variant_pins  # noqa: E402
from palmpick.errors import ConfigError  # noqa: E402


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--variant", type=Path, help="the board package's variants/OpenCM904/variant.cpp")
    a = ap.parse_args(argv[1:])
    config, out = a.config, a.out
    table = OPENCM904_PINS
    if a.variant is not None:
        table = parse_variant_pins(a.variant.read_text(), (a.variant.parent / "variant.h").read_text())
        if table != OPENCM904_PINS:
            diff = sorted(
                p for p in set(table) | set(OPENCM904_PINS) if table.get(p) != OPENCM904_PINS.get(p)
            )
            sys.stderr.write(
                f"{a.variant}: its pin table differs from palmpick.board_config's at pins {diff}\n"
            )
            return 1
    try:
        raw = tomllib.loads(config.read_text())
        board = BoardConfig.from_dict(raw.get("board"), "board", str(config))
        board.check(table, "board", f"{config} [board]")
    except (ConfigError, tomllib.TOMLDecodeError) as exc:
        sys.stderr.write(f"palmpick_board.h: {exc}\n")
        return 1
    text = board.header(config.name)
    out.write_text(text)  # always: the build reruns this only when the config or the pin table changed
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
