"""Shared by tests/test_remote_*.py: free loopback ports, a throwaway PKI, the recording to replay."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from tests._wait import until

LEAP = Path(os.environ.get("PALMPICK_LEAP_DATA", Path(__file__).resolve().parents[1] / "../shared/data/leap"))
# 367 frames at 100 Hz of one right hand moving to the operator's right (leapjs-playback, Apache-2.0)
PADDLE = LEAP / "leapjs-playback/decoded/test-paddle-rightwards.json"


# The robot station's hold bound is a scheduling bound: on this shared 2-core machine other work can starve
# it, so where we may (root), the station runs as a deployment should, ahead of other processes (SCHED_RR:
# at nice -10 a load of 8 on 2 cores still delayed the watchdog past 150 ms once in a few runs).
PRIORITY = ("--priority", "realtime") if os.geteuid() == 0 else ()


def recording() -> Path:
    if not PADDLE.is_file():
        pytest.skip(f"shared Leap recordings not found at {LEAP} (set PALMPICK_LEAP_DATA)")
    return PADDLE


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred, timeout_s: float = 10.0, period_s: float = 0.01):
    return until(pred, timeout_s, period_s)
