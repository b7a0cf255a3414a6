"""Session recording cost: palmpick's MCAP recorder per event and per byte, against the peer a user
would otherwise write (one JSON line per event, flushed the same way), and the data lost to SIGKILL.

    .venv/bin/python bench/bench_record.py [--events N] [--kills K]

Prints one JSON object. Inputs: a control-loop-like mix (a raw v6 frame, filtered palm, target, command,
state per frame), as `palmpick serve` records it at 60 Hz.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from palmpick.hmi.drag_hand import DraggedHand
from palmpick.record.leap_json import frame_to_leap_json
from palmpick.record.mcap_reader import read_session
from palmpick.record.mcap_writer import SessionRecorder


def _events(n_frames: int):
    hand = DraggedHand(clock=lambda: 0.0)
    for i in range(n_frames):
        ts = 1_000_000 + i * 16_667
        yield "hand/frame", ts, frame_to_leap_json(hand.frame_at(i / 60))
        yield "hand/filtered", ts, {"palm": [0.1 * i, 200.0, 0.0]}
        yield (
            "target",
            ts,
            {"target_m": [0.0, 0.34, 0.09], "clamped": [False] * 3, "reachable": True, "reason": None},
        )
        yield (
            "joints/command",
            ts,
            {"joints_deg": [90.0, 63.2, -115.4, 52.2], "speed_deg_s": 60.0, "held": False},
        )
        yield "joints/state", ts, {"joints_deg": [90.0, 63.0, -115.5, 52.1], "pick_phase": "idle"}


def _jsonl(path: Path, events) -> None:
    last = time.monotonic()
    with open(path, "w") as fh:
        for topic, ts, payload in events:
            fh.write(json.dumps({"topic": topic, "t": ts, "p": payload}, separators=(",", ":")) + "\n")
            if time.monotonic() - last >= 0.5:
                fh.flush()
                last = time.monotonic()


_CHILD = textwrap.dedent(
    """
    import sys, time
    from palmpick.record.mcap_writer import SessionRecorder
    rec = SessionRecorder(sys.argv[1])
    i = 0
    print("go", flush=True)
    while True:
        rec("joints/command", 1000 * i, {"i": i, "wall": time.time()})
        i += 1
        time.sleep(0.002)
    """
)


def _kill_loss(tmp: Path, kills: int) -> list[float]:
    losses = []
    for k in range(kills):
        path = tmp / f"kill{k}.mcap"
        child = subprocess.Popen([sys.executable, "-c", _CHILD, str(path)], stdout=subprocess.PIPE, text=True)
        child.stdout.readline()
        time.sleep(1.0 + 0.37 * k)
        t = time.time()
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
        events = read_session(path).events
        losses.append(round(t - events[-1].payload["wall"], 3) if events else float("inf"))
    return losses


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--kills", type=int, default=5)
    args = ap.parse_args()
    events = list(_events(args.frames))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        t0 = time.perf_counter()
        with SessionRecorder(tmp / "s.mcap") as rec:
            for e in events:
                rec(*e)
        t_mcap = time.perf_counter() - t0
        t0 = time.perf_counter()
        _jsonl(tmp / "s.jsonl", events)
        t_jsonl = time.perf_counter() - t0
        out = {
            "events": len(events),
            "frames": args.frames,
            "palmpick_mcap": {
                "us_per_event": round(1e6 * t_mcap / len(events), 2),
                "bytes_per_event": round((tmp / "s.mcap").stat().st_size / len(events), 1),
                "sigkill_loss_s": _kill_loss(tmp, args.kills),
            },
            "peers": {
                "jsonl": {
                    "us_per_event": round(1e6 * t_jsonl / len(events), 2),
                    "bytes_per_event": round((tmp / "s.jsonl").stat().st_size / len(events), 1),
                }
            },
        }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
