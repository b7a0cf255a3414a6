"""A remote robot's state messages are checked where they arrive (the operator station, a trust boundary):
a payload that is not what its topic carries never reaches the operator's bus, its page or its latest
state; a good one arrives as the typed event the local loop publishes (control/payloads.py).

Real Zenoh on loopback, the robot station on the MuJoCo arm; the robot's own publisher sends the messages.
"""

from __future__ import annotations

from palmpick.control.payloads import Target
from tests._remote_helpers import sim_station, wait_for
from tests.conftest import need_extra

need_extra("zenoh")
need_extra("mujoco")

FIRST = {"target_m": [0.0, 0.3, 0.1], "clamped": [False] * 3, "reachable": True, "reason": None}
GOOD = {"target_m": [0.01, 0.32, 0.11], "clamped": [False, False, True], "reachable": True, "reason": None}
BAD = [
    FIRST | {"target_m": [0.0, 0.3]},  # two coordinates
    FIRST | {"target_m": [0.0, "0.3", 0.1]},  # a string for a number
    FIRST | {"reachable": "yes"},  # a string for a boolean
    FIRST | {"clamped": [0, 0, 0]},  # numbers for booleans
]


def test_a_malformed_state_payload_never_reaches_the_operators_bus(config):
    with sim_station(config) as (st, _robot, operator, _port):
        op = operator()
        seen: list[tuple[str, object]] = []
        op.bus.subscribe(lambda topic, _t, p: seen.append((topic, p)) if topic == "target" else None)
        # Zenoh routes a put only to subscribers the robot's session already knows of; the operator's
        # declaration travels on its own, so wait for the publisher to match it (an event, not a retry)
        assert wait_for(lambda: st._pub["target"].matching_status.matching, 10.0)
        st._put("target", FIRST, 1)  # a good one first: the path works
        assert wait_for(lambda: len(seen) == 1, 10.0), seen
        for bad in BAD:
            st._put("target", bad, 2)
        st._put("target", GOOD, 3)  # after the bad ones, on the same publisher: it arrives after them
        assert wait_for(lambda: len(seen) >= 2, 10.0), seen
        print(f"{len(BAD)} malformed target payloads sent, {len(seen) - 2} reached the bus")
        assert [type(p) for _, p in seen] == [Target, Target], seen
        assert seen[-1][1] == Target((0.01, 0.32, 0.11), (False, False, True), True, None)
        assert op.latest["target"] == GOOD
