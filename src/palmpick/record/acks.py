"""The robot's acknowledgements as events ("joints/ack"), for Table 4's response time.

control/loop.py sends every command through `robot.command_joints(...)`, which returns when the robot
acknowledged it (the paper's lower-computer feedback, Fig. 11) with the Ack's `response_s`; it publishes
the command but not that time. `tap_acks` wraps the two methods of the one loop and robot objects a session
runs (nothing else changes) so the recorder sees each ack, stamped with the device timestamp of the frame
being run (DESIGN.md event times).
"""

from __future__ import annotations

from typing import Any

ACK_TOPIC = "joints/ack"


class Stamp:
    """The device timestamp of the frame being run (DESIGN.md event times)."""

    us = 0


def tap_acks(loop: Any, robot: Any, stamp: Any = None) -> Any:
    """Stamp each frame the loop runs and publish each of `robot`'s acks; returns the stamp, so a robot
    attached later (the interface's Connect) is tapped with `tap_robot_acks(loop, new_robot, stamp)`."""
    stamp = stamp if stamp is not None else Stamp()
    on_frame = loop.on_frame

    def on_frame_stamped(frame):
        stamp.us = frame.timestamp_us
        return on_frame(frame)

    loop.on_frame = on_frame_stamped
    tap_robot_acks(loop, robot, stamp)
    return stamp


def tap_robot_acks(loop: Any, robot: Any, stamp: Any) -> None:
    command = robot.command_joints

    def command_published(joints_deg, speed_deg_s):
        ack = command(joints_deg, speed_deg_s)
        loop.bus.publish(
            ACK_TOPIC,
            stamp.us,
            {
                "seq": ack.seq,
                "response_ms": 1000.0 * ack.response_s,
                "joints_deg": [float(x) for x in ack.joints_deg],  # measured when acknowledged
                "error_bits": list(ack.error_bits),
            },
        )
        return ack

    robot.command_joints = command_published
