"""`palmpick serve` as a user runs it: the first line names the page, the page is served, the session
is recorded and closed cleanly when the command ends."""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from palmpick.record.mcap_reader import read_session


def test_serve_prints_the_url_serves_and_records(tmp_path: Path) -> None:
    session = tmp_path / "serve.mcap"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "palmpick.cli",
            "serve",
            "--port",
            "0",
            "--seconds",
            "6",
            "--record",
            str(session),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        first = json.loads(p.stdout.readline())
        assert first["robot"] == "sim" and first["hand"] == "dragged" and first["record"] == str(session)
        assert first["url"].startswith("http://127.0.0.1:")
        with urllib.request.urlopen(first["url"], timeout=10) as resp:
            assert resp.status == 200 and b"<html" in resp.read(2000).lower()
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert out == ""  # nothing but the first line on stdout (viser's banner goes to stderr)
    s = read_session(session)
    assert s.complete and s.metadata["hand"] == "dragged" and s.metadata["robot"] == "sim"
    frames = s.topic("hand/frame")
    assert len(frames) > 100  # the dragged hand streams at 60 Hz
    assert frames[0].payload["hands"][0]["palmPosition"] == [0.0, 200.0, 0.0]
    states = s.topic("joints/state")  # the measured arm, published by the runner at 20 Hz
    assert len(states) > 40
    # zero mode: the arm starts at the configured zero pose (the config's, not a number copied from a run)
    from palmpick.config import load_config

    zero = list(load_config().arm.zero_pose_deg)
    assert states[0].payload["joints_deg"] == pytest.approx(zero, abs=0.5)
    assert s.topic("mode")[0].payload["mode"] == "zero"
