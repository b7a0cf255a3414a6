"""What `--hand SPEC` may say, one parser for every command that takes it (demo, serve, operator).

    synthetic      the simulated operator of robots/sim (demo: it needs the simulated tree)
    dragged        a hand moved with the mouse in the interface (serve)
    leap[:URL]     the Leap service's WebSocket (docs/hand-input.md), ws://127.0.0.1:6437 by default
    replay:FILE    a recording (.json, .jsonl, .lz; docs/hand-input.md)

Each command accepts some of these kinds; `parse_hand_spec(text, kinds)` refuses the others with the list
of those it takes. It imports nothing heavy: argparse's help is built from the same table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from palmpick.errors import PalmpickError

LEAP_URL = "ws://127.0.0.1:6437"  # the Leap service's WebSocket (v2-v4), as the SDK documents it
HAND_KINDS = {
    "synthetic": ("synthetic", "the simulated operator"),
    "dragged": ("dragged", "a hand moved in the page"),
    "leap": ("leap[:URL]", f"the Leap service, {LEAP_URL} by default"),
    "replay": ("replay:FILE", "a recording"),
}


@dataclass(frozen=True)
class HandSpec:
    kind: str  # one of HAND_KINDS
    target: str = ""  # the recording's path, or the Leap service's URL ("" for the others)


def hand_forms(kinds: Sequence[str]) -> str:
    """`synthetic, leap[:URL], replay:FILE`: how the kinds are written, for help and errors."""
    return ", ".join(HAND_KINDS[k][0] for k in kinds)


def parse_hand_spec(text: str, kinds: Sequence[str] = tuple(HAND_KINDS)) -> HandSpec:
    s = str(text).strip()
    kind, sep, rest = s.partition(":")
    if kind == "leap":
        spec = HandSpec("leap", rest or LEAP_URL)
    elif kind == "replay" and rest:
        spec = HandSpec("replay", rest)
    elif not sep and kind in ("synthetic", "dragged"):
        spec = HandSpec(kind)
    else:
        raise PalmpickError(f"unknown --hand {text!r} (known: {hand_forms(kinds)})")
    if spec.kind not in kinds:
        raise PalmpickError(f"--hand {spec.kind} is not taken here (known: {hand_forms(kinds)})")
    return spec
