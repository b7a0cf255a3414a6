"""The official leapjs client (npm leapjs 0.6.4 under Node) connects to palmpick's fake Leap service.

leapjs is installed with npm into a cache outside the repo (~/.cache/palmpick/leapjs-0.6.4): `make setup`
does it (scripts/setup.sh), and the first run here does it where setup did not. Without node, npm or the
registry these tests are unavailable (tests/conftest.py's one rule: skipped with the reason, failed under
CI=true, where the setup installs them).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.conftest import unavailable
    from tests.hand_fixtures import data_file
except ImportError:
    from conftest import unavailable
    from hand_fixtures import data_file

from palmpick.hand.fake_leap import FakeLeapService, load_frames, running
from palmpick.hand.sources.replay import read_recording

CLIENT = Path(__file__).parent / "js" / "leapjs_client.js"
CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "palmpick" / "leapjs-0.6.4"


@pytest.fixture(scope="module")
def node_path() -> str:
    if shutil.which("node") is None:
        unavailable("node is not installed (make setup: nodejs): cannot run the official leapjs client")
    modules = CACHE / "node_modules"
    if not (modules / "leapjs" / "package.json").is_file():
        if shutil.which("npm") is None:
            unavailable("npm is not installed (make setup: npm): cannot install leapjs")
        CACHE.mkdir(parents=True, exist_ok=True)
        r = subprocess.run(
            ["npm", "install", "--prefix", str(CACHE), "--no-audit", "--no-fund", "leapjs@0.6.4"],
            capture_output=True,
            text=True,
            timeout=240,
        )
        if r.returncode != 0:
            unavailable(f"npm could not install leapjs@0.6.4 into {CACHE}: {r.stderr.strip()[-300:]}")
    return str(modules)


def _leapjs(node_path: str, port: int, n: int) -> list[dict]:
    r = subprocess.run(
        ["node", str(CLIENT), str(port), str(n)],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "NODE_PATH": node_path},
    )
    lines = [json.loads(x) for x in r.stdout.splitlines() if x.startswith("{")]
    assert r.returncode == 0, (r.stdout[-500:], r.stderr[-500:])
    return lines


def test_leapjs_reads_the_recording_from_the_v2_profile(node_path):
    path = data_file("leapjs-playback/decoded/flapping.json")
    with running(FakeLeapService(load_frames(path), profile="v2", port=0, speed=4)) as svc:
        out = _leapjs(node_path, svc.port, 60)
        sent = svc.clients[-1].received
    ready = out[0]
    assert ready == {"type": "ready", "version": 6, "serviceVersion": "2.3.1+31549"}
    assert {"type": "deviceStreaming"} in out
    frames = [o for o in out if o["type"] == "frame"]
    truth = list(read_recording(path))[:60]
    assert [f["id"] for f in frames] == [f.frame_id for f in truth]
    assert all(f["valid"] and f["fingers"] == 10 for f in frames)
    for f, t in zip(frames, truth, strict=True):
        assert {h["type"]: tuple(h["palm"]) for h in f["hands"]} == {h.side: h.palm_position for h in t.hands}
    assert sum(len(f["gestures"]) for f in frames) > 0  # leapjs asked for gestures; a v2 service sends them
    assert {"background": True} in sent and {"enableGestures": True} in sent


def test_leapjs_falls_back_to_v4_on_a_v1_service(node_path):
    with running(
        FakeLeapService(
            load_frames(data_file("leapjs-playback/decoded/wave.json")), profile="v1", port=0, speed=4
        )
    ) as svc:
        out = _leapjs(node_path, svc.port, 10)
        paths = [c.path for c in svc.clients]
    assert out[0]["version"] == 4 and paths[:3] == ["/v6.json", "/v5.json", "/v4.json"]
    frames = [o for o in out if o["type"] == "frame"]
    assert len(frames) == 10 and all(
        f["hands"][0].get("type") is None for f in frames
    )  # no v6 fields below v6


def test_leapjs_reads_the_ultraleap_bridge_profile(node_path):
    with running(
        FakeLeapService(
            load_frames(data_file("leapjs-playback/decoded/grab.json")), profile="ultraleap", port=0, speed=4
        )
    ) as svc:
        out = _leapjs(node_path, svc.port, 20)
    assert out[0]["version"] == 6 and out[0].get("serviceVersion") is None
    frames = [o for o in out if o["type"] == "frame"]
    assert len(frames) == 20 and all(f["gestures"] == [] and len(f["hands"]) == 1 for f in frames)
