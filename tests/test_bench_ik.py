"""The IK benchmark's bookkeeping (palmpick.benchmarks.ik), on a handful of targets: every peer is called
as its users call it (roboticstoolbox through a chain built once, ikpy through one Chain), from the ready
pose, on every one of the same peer targets, warm-up plus the same N timed runs. No timing is asserted."""

from collections import Counter

import numpy as np
import pytest

from palmpick.arm.kinematics import fk

N_BATCH, N_PEER, N_SLOW, REPEAT = 40, 6, 3, 2


@pytest.fixture(scope="module")
def spied_run():
    """One small bench run with spies on the peers' real entry points (each spy calls the real thing)."""
    import ikpy.chain
    import roboticstoolbox as rtb
    from roboticstoolbox.ets.ETS import ETS

    from palmpick.benchmarks import ik as bench
    from palmpick.config import load_config

    calls: dict[str, list] = {"ets": [], "chain": [], "ik_LM": [], "ikine_LM": [], "ikpy": []}
    mp = pytest.MonkeyPatch()

    def spy(cls, name, key, record):
        real = getattr(cls, name)

        def wrapper(self, *a, **kw):
            calls[key].append(record(*a, **kw))
            return real(self, *a, **kw)

        mp.setattr(cls, name, wrapper)

    def rebuilt(*_a, **_kw):
        raise AssertionError("DHRobot.ik_LM / ikine_LM rebuild the chain at every call")

    spy(rtb.DHRobot, "ets", "ets", lambda *a, **kw: True)
    spy(ETS, "ik_LM", "ik_LM", lambda T, q0=None, mask=None, **kw: (np.array(T)[:3, 3], q0, mask))
    spy(ETS, "ikine_LM", "ikine_LM", lambda T, q0=None, mask=None, **kw: (np.array(T)[:3, 3], q0, mask))
    spy(ikpy.chain.Chain, "__init__", "chain", lambda *a, **kw: True)
    spy(
        ikpy.chain.Chain,
        "inverse_kinematics",
        "ikpy",
        lambda target_position=None, initial_position=None, **kw: (
            np.array(target_position),
            initial_position,
        ),
    )
    mp.setattr(rtb.DHRobot, "ik_LM", rebuilt)
    mp.setattr(rtb.DHRobot, "ikine_LM", rebuilt)
    config = load_config()
    ready = bench.ready_pose_deg(config)
    try:
        result = bench.run(
            config.arm,
            n_batch=N_BATCH,
            n_single=10,
            n_peer=N_PEER,
            n_slow=N_SLOW,
            repeat=REPEAT,
            start_deg=ready,
        )
    finally:
        mp.undo()
    targets = fk(config.arm, bench.random_reachable_postures(config.arm, N_BATCH))
    return result, calls, ready, targets, config.arm


def _positions(records):
    return Counter(tuple(np.round(r[0], 12)) for r in records)


def test_rtb_is_called_through_chains_built_once(spied_run):
    result, calls, *_ = spied_run
    # two chains (its default joint limits, and the arm's), for every row and every call
    assert len(calls["ets"]) == 2
    n_ik_lm_rows = sum(1 for k in result["peers"] if k.startswith("roboticstoolbox.ik_LM"))
    n_ikine_rows = sum(1 for k in result["peers"] if k.startswith("roboticstoolbox.ikine_LM"))
    assert n_ik_lm_rows == 4 and n_ikine_rows == 2
    assert len(calls["ik_LM"]) == n_ik_lm_rows * (REPEAT + 1) * N_PEER
    assert len(calls["ikine_LM"]) == n_ikine_rows * (REPEAT + 1) * N_SLOW
    assert len(calls["chain"]) == 1 and len(calls["ikpy"]) == 2 * (REPEAT + 1) * N_SLOW


def test_every_peer_runs_on_the_whole_peer_target_set(spied_run):
    result, calls, ready, targets, arm = spied_run
    peer = Counter(tuple(np.round(t, 12)) for t in targets[:N_PEER])
    slow = Counter(tuple(np.round(t, 12)) for t in targets[:N_SLOW])  # the same targets, fewer of them
    assert len(peer) == N_PEER
    # every target of the set, each once in the warm-up and once in each timed run of every row
    assert _positions(calls["ik_LM"]) == Counter({t: 4 * (REPEAT + 1) for t in peer})
    assert _positions(calls["ikine_LM"]) == Counter({t: 2 * (REPEAT + 1) for t in slow})
    assert _positions(calls["ikpy"]) == Counter({t: 2 * (REPEAT + 1) for t in slow})
    for name, row in result["peers"].items():
        assert row["targets"] == (N_PEER if "ik_LM" in name else N_SLOW), name
        assert row["spread_us"]["n"] == REPEAT
        assert row["spread_us"]["min"] <= row["spread_us"]["median"] <= row["spread_us"]["max"]
    assert result["palmpick"]["targets"] == N_BATCH and result["palmpick"]["batch_spread_us"]["n"] == REPEAT


def test_startup_is_timed_as_a_process_beside_its_floors(spied_run):
    """The startup row: the command a script runs, started anew REPEAT times after a warm-up, and the bare
    interpreter and the interpreter with numpy as its floors."""
    st = spied_run[0]["startup"]
    assert st["command"].endswith("ik 0 0.3 0.1 --json")
    assert st["imports_numpy"] is False  # one target is solved with plain floats (arm/selection.py)
    for key in ("ik_s", "python_s", "python_numpy_s"):
        assert st[key]["n"] == REPEAT and 0 < st[key]["min"] <= st[key]["median"] <= st[key]["max"]
        cpu = st[key]["cpu"]  # the child's own CPU time (user + system), beside the wall time
        assert cpu["n"] == REPEAT and 0 < cpu["min"] <= cpu["median"] <= cpu["max"]


def test_every_peer_starts_from_the_ready_pose(spied_run):
    result, calls, ready, targets, arm = spied_run
    # the ready pose is no singular posture (the straight-up zero pose is: its theta3 = 0)
    assert abs(ready[2]) > 10
    q0_rtb = np.radians(ready)
    for rec in calls["ik_LM"] + calls["ikine_LM"]:
        assert np.allclose(rec[1], q0_rtb)
    q0_ikpy = np.concatenate([[0.0], np.radians(ready + [r.theta_offset_deg for r in arm.dh]), [0.0]])
    for rec in calls["ikpy"]:
        assert np.allclose(rec[1], q0_ikpy)
    assert result["start_deg"] == pytest.approx(list(ready))


def test_full_pose_rows_ask_for_the_level_gripper(spied_run):
    result, calls, *_ = spied_run
    masks = Counter(None if r[2] is None else tuple(r[2]) for r in calls["ik_LM"])
    # three position-only rows (mask xyz) and one full pose row (no mask: all six)
    assert masks == Counter({(1, 1, 1, 0, 0, 0): 3 * (REPEAT + 1) * N_PEER, None: (REPEAT + 1) * N_PEER})
    full = [k for k, v in result["peers"].items() if v["full_pose"]]
    assert sorted(full) == [
        "ikpy full pose",
        "roboticstoolbox.ik_LM full pose",
        "roboticstoolbox.ikine_LM full pose",
    ]
    assert all("max_rot_err_deg" in result["peers"][k] for k in full)


def test_reference_peer_is_the_fastest_that_solves_all(spied_run):
    result, *_ = spied_run
    rows = result["peers"]
    ref = result["ratios"]["reference_peer"]
    assert rows[ref]["success"] == 1.0
    assert all(rows[k]["us"] >= rows[ref]["us"] for k in rows if rows[k]["success"] == 1.0)
    pp = result["palmpick"]
    assert result["ratios"]["batch_vs_reference"] == pytest.approx(rows[ref]["us"] / pp["batch_us"])
    # the JSON contract of `palmpick bench ik --json`
    for key in ("batch_us", "single_us", "max_err_mm", "floor_us", "batch_spread_us", "single_spread_us"):
        assert key in pp
    assert pp["max_err_mm"] < 1e-6 and pp["solved"] == 1.0
