"""`palmpick bench harvest --json`: its last line's shape and the invariants every mode keeps (no safety
violation, no wrong fruit, no false pick), on a small run (one fruit, the tests' seed). The bench's timed
figures are measured by the bench itself (docs/assist.md), never asserted here."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import REPO, need_extra

KEYS = {
    "cycle_s_median",
    "cycle_s_p90",
    "targeting_s_median",
    "targeting_s_p90",
    "success",
    "wrong_fruit",
    "false_picks",
    "fruit_per_min",
    "violations",
}


@pytest.fixture(scope="module")
def bench():
    need_extra("mujoco")
    env = dict(os.environ, MUJOCO_GL="egl")
    cmd = [sys.executable, "-m", "palmpick.cli", "bench", "harvest", "--json", "--seed", "7", "--fruits", "1"]
    out = subprocess.run(
        cmd + ["--assist", "off,snap,auto"], capture_output=True, text=True, env=env, timeout=300, cwd=REPO
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_last_line_has_every_mode_and_the_paper(bench):
    assert list(bench["modes"]) == ["off", "snap", "auto"]
    for name, m in bench["modes"].items():
        assert KEYS <= set(m), (name, KEYS - set(m))
        assert m["fruit"] == 1
    assert bench["paper"]["cycle_s_mean"] == 8.3 and bench["paper"]["repeat_groups_s"] == [7.1, 6.5]
    assert bench["seeds"] == [7]


def test_every_mode_keeps_the_invariants(bench):
    for name, m in bench["modes"].items():
        print(name, {k: m[k] for k in sorted(KEYS)})
        assert m["violations"] == 0 and m["wrong_fruit"] == 0 and m["false_picks"] == 0, name
        assert m["success"] == 1.0 and m["cycle_s_median"] > m["targeting_s_median"] > 0, name
    assert bench["modes"]["off"]["perception_frames"] == 0  # off is the paper's: no camera used
    assert bench["modes"]["auto"]["perception_frames"] > 0


def test_a_bad_mode_list_is_one_clear_error():
    out = subprocess.run(
        [sys.executable, "-m", "palmpick.cli", "bench", "harvest", "--json", "--assist", "off,magnet"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert out.returncode == 2 and "--assist takes a comma list" in out.stderr and not out.stdout
