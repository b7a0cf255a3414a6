"""Polling a condition instead of sleeping: the tests wait for what they mean, however loaded the host."""

from __future__ import annotations

import time


def until(pred, timeout: float = 20.0, period: float = 0.05):
    """pred()'s first truthy value within timeout seconds (polled every period s), else its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(period)
    return pred()
