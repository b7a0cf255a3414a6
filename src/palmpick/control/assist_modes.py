"""The picking assist's modes and phases, the names the config, the settings and the "assist" payload share.

Apart from payloads.py so that reading the robot config's [assist] section (assist/config.py, which
`palmpick ik` does at start-up) does not build every payload class.
"""

from __future__ import annotations

from typing import Literal, TypeAlias

AssistMode: TypeAlias = Literal["off", "snap", "auto"]
ASSIST_MODES: tuple[AssistMode, ...] = ("off", "snap", "auto")
AssistPhase: TypeAlias = Literal["idle", "intent", "confirmed", "cancelled"]
ASSIST_PHASES: tuple[AssistPhase, ...] = ("idle", "intent", "confirmed", "cancelled")
