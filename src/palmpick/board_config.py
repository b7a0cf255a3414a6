"""The robot config's `[board]` section: which OpenCM 9.04 pin drives the knife, the two PWM servos, the DXL DIR.

The paper (2.1, Fig. 2) names the parts - the NTR4503N MOSFET of the stalk knife, the two LDX-335MG servos
(wrist twist, gripper) and the OpenCM 485 EXP's Dynamixel bus - not the pins, so the pins are data with
today's wiring as defaults. The image build (firmware/image) turns this section into the sketch's
`palmpick_board.h`; both check it against the board's pin table (variants/OpenCM904/variant.cpp of ROBOTIS'
board package, copied below as `OPENCM904_PINS` and compared with the file by the build and the tests).

Only the standard library and palmpick's own stdlib-only fields and errors are imported: the image build runs
this module with a bare python3.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields
from typing import Any

from palmpick.errors import ConfigError
from palmpick.fields import reject_unknown

# variant.cpp g_Pin2PortMapArray: Arduino pin -> (GPIO port and pin, the timer channel a PWM output uses or
# None where the table says NO_PWM). Pins 0..29: PINS_COUNT is 30 in variant.h (the drivers' arrays).
OPENCM904_PINS: dict[int, tuple[str, str | None]] = {
    0: ("PA4", None), 1: ("PA5", None), 2: ("PA0", "TIM2_CH1"), 3: ("PA1", "TIM2_CH2"),
    4: ("PA2", "TIM2_CH3"), 5: ("PA3", "TIM2_CH4"), 6: ("PA6", "TIM3_CH1"), 7: ("PA7", "TIM3_CH2"),
    8: ("PB0", "TIM3_CH3"), 9: ("PB1", "TIM3_CH4"), 10: ("PA8", "TIM1_CH1"), 11: ("PA9", "TIM1_CH2"),
    12: ("PA10", "TIM1_CH3"), 13: ("PB8", "TIM4_CH3"), 14: ("PB9", "TIM4_CH4"), 15: ("PA15", None),
    16: ("PB3", None), 17: ("PB4", None), 18: ("PB12", None), 19: ("PB13", None), 20: ("PB14", None),
    21: ("PB15", None), 22: ("PC14", None), 23: ("PC15", None), 24: ("PB10", None), 25: ("PB11", None),
    26: ("PA13", None), 27: ("PA14", None), 28: ("PB5", None), 29: ("PB6", None),
}  # fmt: skip

# Pins the image uses for something else: Serial3 is the 485 EXP's Dynamixel bus (TX 24, RX 25).
RESERVED_PINS = {24: "Serial3 TX (the 485 EXP bus)", 25: "Serial3 RX (the 485 EXP bus)"}

# role -> does the Servo library drive it (a timer channel needed)
_PWM_ROLES = ("twist_pin", "gripper_pin")


@dataclass(frozen=True)
class BoardConfig:
    """OpenCM 9.04 pins (Arduino numbering of variants/OpenCM904)."""

    knife_pin: int = 6  # NTR4503N gate of the GA12-N20 stalk knife
    twist_pin: int = 7  # LDX-335MG wrist twist (Servo, 0.5-2.5 ms)
    gripper_pin: int = 8  # LDX-335MG gripper (Servo, 0.5-2.5 ms)
    dxl_dir_pin: int = 22  # the 485 EXP's direction pin for Serial3

    @classmethod
    def from_dict(
        cls, raw: dict[str, Any] | None, field_name: str = "board", source: str = ""
    ) -> BoardConfig:
        raw = {} if raw is None else raw
        where = f"{source} [{field_name}]" if source else f"[{field_name}]"
        if not isinstance(raw, dict):
            raise ConfigError(field_name, f"{where} must be a table, got {raw!r}")
        known = [f.name for f in fields(cls)]
        reject_unknown(raw, known, field_name)  # the check every section shares (fields.py)
        values: dict[str, int] = {}
        for name in known:
            v = raw.get(name, getattr(cls, name))
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"{field_name}.{name}", f"{where}: must be a pin number, got {v!r}")
            values[name] = v
        board = cls(**values)
        board.check(OPENCM904_PINS, field_name, where)
        return board

    @property
    def wiring(self) -> int:
        """The `pins` parameter (docs/protocol.md): knife, twist, gripper, DXL DIR pin, two decimal digits
        each (6070822 for the defaults). The image compiles it in and refuses a host that sends another."""
        return (
            self.knife_pin * 1_000_000 + self.twist_pin * 10_000 + self.gripper_pin * 100 + self.dxl_dir_pin
        )

    def roles(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def check(
        self, pins: dict[int, tuple[str, str | None]], field_name: str = "board", where: str = ""
    ) -> None:
        """Refuses a pin the board lacks, a PWM servo without a timer channel, two functions on one pin."""
        where = where or f"[{field_name}]"
        taken: dict[int, str] = {}
        for role, pin in self.roles().items():
            key = f"{field_name}.{role}"
            if pin not in pins:
                raise ConfigError(key, f"{where}: pin {pin} is not an OpenCM 9.04 pin (0..{max(pins)})")
            if pin in RESERVED_PINS:
                raise ConfigError(key, f"{where}: pin {pin} is {RESERVED_PINS[pin]}")
            if role in _PWM_ROLES and pins[pin][1] is None:
                with_timer = ", ".join(str(p) for p, (_, t) in sorted(pins.items()) if t and p not in taken)
                raise ConfigError(
                    key,
                    f"{where}: pin {pin} ({pins[pin][0]}) has no timer channel (variant.cpp: NO_PWM); the "
                    f"Servo library drives a timer channel: pins {with_timer}",
                )
            if pin in taken:
                raise ConfigError(key, f"{where}: pin {pin} is already {field_name}.{taken[pin]}")
            taken[pin] = role

    def header(self, source: str) -> str:
        """The sketch's palmpick_board.h (firmware/image/gen_board_header.py writes it)."""
        lines = [
            f"// Generated from {source} [board] by firmware/image/gen_board_header.py: do not edit.",
            "#pragma once",
            "",
            "namespace pp::board::pins {",
        ]
        for role, pin in self.roles().items():
            lines.append(f"constexpr int k{''.join(w.title() for w in role.split('_'))} = {pin};")
        lines.append(
            f"constexpr unsigned long kWiring = {self.wiring}UL;  // the `pins` parameter the board checks"
        )
        lines += ["}  // namespace pp::board::pins", ""]
        return "\n".join(lines)


_ROW = re.compile(
    r"\{\s*GPIO(?P<port>[A-Z])\s*,\s*GPIO_PIN_(?P<num>\d+)\s*,[^,]*,[^,]*,\s*(?P<tim>&hTIM\d+|NULL)\s*,"
    r"\s*(?P<ch>TIM_CHANNEL_\d|NO_PWM)\s*,[^}]*\}\s*,\s*//\s*(?P<pin>\d+)"
)


def parse_variant_pins(variant_cpp: str, variant_h: str = "") -> dict[int, tuple[str, str | None]]:
    """The pin table of variants/OpenCM904/variant.cpp (g_Pin2PortMapArray), as OPENCM904_PINS holds it;
    with variant.h, only the pins below its PINS_COUNT."""
    table: dict[int, tuple[str, str | None]] = {}
    for m in _ROW.finditer(variant_cpp):
        pin = int(m.group("pin"))
        timer = None
        if m.group("tim") != "NULL" and m.group("ch") != "NO_PWM":
            timer = f"{m.group('tim')[2:]}_CH{m.group('ch')[-1]}"
        table[pin] = (f"P{m.group('port')}{m.group('num')}", timer)
    count = re.search(r"#define\s+PINS_COUNT\s+(\d+)", variant_h)
    if count:
        table = {p: v for p, v in table.items() if p < int(count.group(1))}
    return table
