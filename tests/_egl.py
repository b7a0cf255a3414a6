"""A test module's scenario in a process of its own: MuJoCo's EGL context must be chosen before mujoco is
first imported, which the test runner's own process has long done. The scenario returns what the tests
judge, as JSON."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tests.conftest import REPO


def json_in_egl_process(module: str, call: str, timeout_s: float = 300.0):
    """`call` (e.g. "run_mission('auto', 4, 7)") of tests/`module`.py, run with MUJOCO_GL=egl; its JSON."""
    name = call.split("(", 1)[0]
    code = (
        f"import sys, json; sys.path.insert(0, {str(REPO)!r}); "
        f"from tests.{module} import {name}; print(json.dumps({call}))"
    )
    env = dict(os.environ, MUJOCO_GL="egl")
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=timeout_s, cwd=REPO
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])
