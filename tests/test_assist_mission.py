"""The auto assist in the whole mission: the human-like operator, the real loop, the MuJoCo arm, and the
fruit from perception on the simulator's RGB-D cameras (never the scene's truth, which scores only).

Every cut is of a fruit highlighted before it; each pick after a confirm is of the fruit confirmed; the
gate bounded every command. The mission runs in a subprocess: MuJoCo's EGL context must be chosen before
mujoco is first imported (as tests/test_perception_sim.py does)."""

from __future__ import annotations

import numpy as np
import pytest

from tests._egl import json_in_egl_process
from tests.conftest import need_extra

SEED, N_FRUIT = 7, 3  # the tests' seed; the bench measures on others


def run_mission(mode: str, fruits: int, seed: int) -> dict:
    """What the tests check of one mission, as JSON (the report, the highlights, the cuts, the scene)."""
    from palmpick.config import load_config
    from palmpick.mission.harvest import Mission

    m = Mission(load_config(), fruits, seed, operator="human", assist=mode)
    rep = m.run()
    return {
        "report": rep.as_json(),
        "highlighted": rep.highlighted,
        "cut_at": {str(k): v for k, v in rep.cut_at.items()},
        "history": [
            [t, phase, None if at is None else list(at)]
            for t, phase, _, at in (m.assist.history if m.assist else [])
        ],
        "picks": [[p.trigger_s, p.accepted, p.refusal] for p in m.loop.picks],
        "commands": m.loop.stats.commands,
        "max_step_ratio": m.loop.stats.max_step_ratio,
        "loop_violations": m.loop.stats.limit_violations,
        "rest_m": [list(f.position_m) for f in m.scene.fruits],
        "radius_m": [f.radius_m for f in m.scene.fruits],
    }


@pytest.fixture(scope="module")
def auto_run():
    need_extra("mujoco")
    return json_in_egl_process("test_assist_mission", f"run_mission('auto', {N_FRUIT}, {SEED})")


def _index_of(run, at, tol_m):
    """The scene's fruit a perceived centre is on (within tol of its hanging place), or None."""
    d = np.linalg.norm(np.array(run["rest_m"]) - np.asarray(at), axis=1)
    return int(np.argmin(d)) if d.min() <= tol_m else None


def test_auto_picks_every_fruit_within_the_gate(auto_run, record_property):
    rep = auto_run["report"]
    print({k: rep[k] for k in ("in_basket", "picks_empty", "wrong_fruit", "limit_violations")})
    print("cycles", [f["cycle_s"] for f in rep["per_fruit"]])
    assert rep["in_basket"] == N_FRUIT and rep["picks_empty"] == 0 and rep["wrong_fruit"] == 0
    assert rep["limit_violations"] == 0 and auto_run["loop_violations"] == 0
    assert auto_run["max_step_ratio"] <= 1.0 + 1e-9
    record_property("commands", auto_run["commands"])
    print(f"{auto_run['commands']} commands moved the arm, max step ratio {auto_run['max_step_ratio']:.3f}")
    assert auto_run["commands"] > 100 and rep["perception_frames"] > 0  # the fruit came from the cameras


def test_every_cut_fruit_was_highlighted_before_its_cut(auto_run):
    assert auto_run["cut_at"], "nothing was cut"
    for key, t_cut in auto_run["cut_at"].items():
        i = int(key)
        r = auto_run["radius_m"][i]
        before = [t for t, _, at in auto_run["highlighted"] if t < t_cut and _index_of(auto_run, at, r) == i]
        assert before, f"fruit {i} was cut at {t_cut:.2f} s, never highlighted before"


def test_each_pick_after_a_confirm_is_of_the_fruit_confirmed(auto_run):
    """The last confirm before each accepted pick (the assist's own approach picks; auto's tap on no
    highlight would be the operator's own) is of the fruit that pick cut."""
    hist = auto_run["history"]
    cuts = sorted(((t, int(k)) for k, t in auto_run["cut_at"].items()))
    approach_picks = 0
    for t_pick, accepted, _ in auto_run["picks"]:
        if not accepted:
            continue
        before = [h for h in hist if h[0] < t_pick]  # (the pick's own end is stamped at its start)
        if not before or before[-1][1] != "confirmed":
            continue  # not the assist's pick
        approach_picks += 1
        cut = next(i for t, i in cuts if t >= t_pick)
        # which fruit was confirmed: the one whose place is nearest, within half the spacing of the
        # scene's fruit (a knocked fruit is confirmed off its rest place, by up to its swing)
        rest = np.array(auto_run["rest_m"])
        gaps = np.linalg.norm(rest[:, None] - rest[None], axis=2) + np.eye(len(rest))
        off = np.linalg.norm(rest[cut] - np.asarray(before[-1][2]))
        print(f"confirmed {1000 * off:.1f} mm from the cut fruit's rest place")
        assert _index_of(auto_run, before[-1][2], 0.5 * gaps.min()) == cut
    print(f"{approach_picks} of {len(auto_run['picks'])} picks were the assist's approaches")
    assert approach_picks >= N_FRUIT - 1  # the operator waited for the highlight (once may miss it)
