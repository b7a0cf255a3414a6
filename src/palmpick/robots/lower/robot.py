"""LowerRobot: the Robot protocol (robots/base.py) over the line protocol to the lower computer.

The host keeps the calibration (servo_deg = sign * (theta - offset), arm/model.py) and sends servo angles;
the board checks every command against the limits it got at connect, so a bad target is refused twice over
and never moves anything. The pick sequence runs on the board from the config's [pick] section.
"""

from __future__ import annotations

import logging
import math
import threading
import time

from palmpick.config import RobotConfig
from palmpick.errors import PalmpickError
from palmpick.link.codec import (
    FLAG_BUS,
    FLAG_FAULT,
    FLAG_HOLD,
    FLAG_KNIFE,
    FLAG_PARAMS,
    FLAG_STOPPED,
    LinkError,
    Refused,
    Reply,
)
from palmpick.link.params import board_params, dh_deg, param_lines, params_hash, servo_cdeg
from palmpick.link.transport import LinkLost, SerialLink
from palmpick.robots.base import Ack, Capabilities, RobotState, RobotStopped, ServoState, checked_command

log = logging.getLogger(__name__)

PROTOCOL_VERSION = "1"


class ConfigMismatch(PalmpickError):
    """The board does not run the parameters the host sent (another firmware's table, or a refusal)."""


class ResetNotConfirmed(PalmpickError):
    """The reset line's reply was lost and the board's status still shows its stop latched."""


class LowerRobot:
    def __init__(
        self,
        port: str,
        config: RobotConfig,
        *,
        timeout_s: float | None = None,
        retries: int = 3,
        reconnect_s: float = 3.0,
        watchdog_ms: int = 500,
        link_baud: int = 1_000_000,
    ) -> None:
        self.config = config
        self.port = port
        # A reply needs the bus round trips at its baud: scale the timeout with it (57,600 bps is ~20x slower).
        if timeout_s is None:
            timeout_s = max(0.05, 0.03 * 1_000_000 / config.bus.baud)
        # the host link's baud (the paper's "baud rate" field): USB CDC on the OpenCM ignores it, a UART
        # adapter between host and board does not
        self.link = SerialLink(port, link_baud, timeout_s=timeout_s, retries=retries, reconnect_s=reconnect_s)
        self.params = board_params(config, watchdog_ms)
        self.expected_hash = params_hash(self.params)
        self.capabilities = Capabilities(
            can_pick=True, reports_fruit_held=False, name=f"lower computer on {port}", serial_lines=True
        )
        self.firmware: dict[str, str] = {}
        self.harvest_reports: list[Reply] = []
        self._lock = threading.RLock()
        self._last: Reply | None = None
        self._picks = 0

    # -- connection -------------------------------------------------------------------------------------
    def connect(self) -> RobotState:
        with self._lock:
            if not self.link.is_open:
                self.link.open()
            self.link.read_events(0.05)  # a boot line, stale bytes
            v = self.link.request("v")
            self.firmware = dict(v.extras)
            if v.extras.get("proto") != PROTOCOL_VERSION:
                raise ConfigMismatch(
                    f"board speaks protocol {v.extras.get('proto')!r}, palmpick {PROTOCOL_VERSION}"
                )
            self._send_params()
            state = self._state_locked()
            if state.stopped:
                # the board boots stopped (docs/protocol.md, "The stop latches"): it stays so until the
                # operator resets it; connecting never sends 'u'
                log.warning("lower computer on %s reports its stop latched: reset needed", self.port)
            return state

    def _send_params(self) -> None:
        reply = None
        for seq, line in param_lines(self.params, self.link.next_seq()):
            try:
                reply = self.link.request_line(seq, line)
            except Refused as exc:
                if exc.detail == "pins":  # its image was built from another [board] (docs/flashing.md)
                    raise ConfigMismatch(
                        f"board refused pins={self.params['pins']}: its firmware image was built for another "
                        f"[board] wiring than {self.config.source or 'this config'}'s; build and flash the "
                        "image from this config (docs/flashing.md)"
                    ) from exc
                raise ConfigMismatch(f"board refused parameter {exc.detail!r}: {exc.code}") from exc
            self.link.skip_to(seq)  # keep the sequence moving past the lines just used
        assert reply is not None
        got = reply.extras.get("hash", "")
        if got != f"{self.expected_hash:08x}" or reply.extras.get("ok") != "1":
            raise ConfigMismatch(
                f"board answered parameter hash {got!r} (ok={reply.extras.get('ok')}), expected "
                f"{self.expected_hash:08x}: its firmware's parameter table differs from this palmpick's"
            )
        self.link.reconnected = False
        log.info(
            "lower computer on %s runs config %s (params %08x)",
            self.port,
            self.config.hash[:7],
            self.expected_hash,
        )

    def _request(self, letter: str, args: tuple[int, ...] = (), *, once: bool = False) -> Reply:
        """A request that re-sends the parameters when the board lost them (a reboot behind a reconnect)."""
        try:
            try:
                reply = self.link.request(letter, args, resend_after_reconnect=not once)
            except Refused as exc:
                if exc.code == "param" and exc.detail == "none":
                    log.warning("lower computer lost its parameters (rebooted?): sending them again")
                    self._send_params()
                    reply = self.link.request(letter, args, resend_after_reconnect=not once)
                else:
                    raise
        except Refused as exc:
            if exc.code == "stopped":
                raise RobotStopped(
                    f"lower computer on {self.port} refused {letter!r}: its stop is latched (reset needed)"
                ) from exc
            raise
        if self.link.reconnected and not (reply.flags & FLAG_PARAMS):
            self._send_params()
        self._collect(reply)
        return reply

    def _collect(self, reply: Reply | None = None) -> None:
        for ev in self.link.events:
            if ev.kind == "D":
                self.harvest_reports.append(ev)
                if ev.code == "done":
                    self._picks = int(ev.detail or 0)
        self.link.events.clear()
        if reply is not None and reply.kind == "A":
            self._last = reply

    # -- Robot protocol ---------------------------------------------------------------------------------
    def command_joints(self, joints_deg, speed_deg_s: float) -> Ack:
        """Targets outside the arm's limits or a non-positive speed raise ValueError and send nothing; a
        speed above the board's vmax (the faster of [safety] moving_speed and [pick] carry_speed, capped by
        the servos) is sent as vmax, which the board would otherwise refuse."""
        q = checked_command(self.config.arm, joints_deg, speed_deg_s)
        speed = min(round(speed_deg_s * 100), self.params["vmax"])
        targets = servo_cdeg(self.config, q)
        with self._lock:
            t0 = time.perf_counter()
            reply = self._request("c", (*targets, max(1, speed)))
            dt = time.perf_counter() - t0
        return Ack(
            seq=reply.seq,
            joints_deg=self._joints(reply),
            error_bits=tuple(e if e is not None else -1 for e in reply.errors),
            response_s=dt,
        )

    def state(self) -> RobotState:
        with self._lock:
            return self._state_locked()

    def _state_locked(self) -> RobotState:
        reply = self._request("s")
        return self._to_state(reply)

    def start_pick(self, return_deg=None) -> None:
        args: tuple[int, ...] = ()
        if return_deg is not None:
            q = [float(x) for x in return_deg]
            if not self.config.arm.within_limits(q):
                raise ValueError(f"return pose {q} is outside the arm's limits")
            args = tuple(servo_cdeg(self.config, q))
        with self._lock:
            # 'd' must not run twice: resent only while the board's at-most-once cache is known to hold.
            try:
                self._request("d", args, once=True)
            except LinkLost:
                log.error("link lost while starting a pick: state() tells whether it runs")
                raise

    def stop(self) -> None:
        with self._lock:
            # Stop is always safe to repeat: retried harder than anything else.
            last: Exception | None = None
            for _ in range(3):
                try:
                    self._request("x")
                    return
                except PalmpickError as exc:
                    last = exc
            raise last if last else RuntimeError("stop failed")

    def reset_stop(self) -> None:
        """Send the reset line 'u' once: the board clears its latched stop and moves nothing.

        Never retransmitted and never resent after a reconnect: a 'u' repeated onto a board that rebooted
        in between would release the stop it booted with, which no operator reset. When the reply is lost
        the board's status tells whether it took the reset; ResetNotConfirmed when it did not.
        """
        with self._lock:
            try:
                reply = self.link.request(
                    "u",
                    resend_after_reconnect=False,
                    retries=0,
                    timeout_s=max(0.5, 10 * self.link.timeout_s),  # one try: give it time
                )
            except LinkError as exc:
                log.warning("lower computer: the reset's reply was lost (%s): reading its status", exc)
                reply = self._request("s")
                if reply.flags & FLAG_STOPPED:
                    raise ResetNotConfirmed(
                        f"lower computer on {self.port} did not confirm the reset: still stopped; "
                        "press Reset again"
                    ) from exc
            self._collect(reply)
            log.info("lower computer on %s: stop reset by the operator", self.port)

    def close(self) -> None:
        with self._lock:
            self.link.close()

    # -- modes (paper 2.8.2) ----------------------------------------------------------------------------
    def zero(self) -> RobotState:
        with self._lock:
            return self._to_state(self._request("z"))

    def ready(self, pose_deg=None) -> RobotState:
        args = () if pose_deg is None else tuple(servo_cdeg(self.config, pose_deg))
        with self._lock:
            return self._to_state(self._request("r", args))

    def drop(self) -> RobotState:
        with self._lock:
            return self._to_state(self._request("b", once=True))

    def wait_pick(self, timeout_s: float = 30.0, poll_s: float = 0.05) -> Reply:
        """Polls status (which also feeds the board's watchdog) until the harvest reports its end."""
        deadline = time.monotonic() + timeout_s
        n = len(self.harvest_reports)
        while time.monotonic() < deadline:
            self.state()
            if len(self.harvest_reports) > n:
                return self.harvest_reports[-1]
            time.sleep(poll_s)
        raise TimeoutError(f"no harvest report within {timeout_s} s")

    # -- conversions ------------------------------------------------------------------------------------
    def _joints(self, reply: Reply) -> tuple[float, float, float, float]:
        last = self._last.positions_cdeg if self._last is not None else (None,) * 4
        vals = []
        for i, p in enumerate(reply.positions_cdeg):
            if p is None:
                p = last[i]
            vals.append(math.nan if p is None else p)
        q = dh_deg(self.config, vals)
        return (q[0], q[1], q[2], q[3])

    def _to_state(self, reply: Reply) -> RobotState:
        joints = self._joints(reply)
        servos = tuple(
            ServoState(
                id=j.id,
                position_deg=joints[i],
                moving=bool(int(reply.extras.get("mv", "0")) >> i & 1),
                error_bits=-1 if (e := reply.errors[i]) is None else e,
                temperature_c=float(reply.extras["t"]) if "t" in reply.extras else None,
            )
            for i, j in enumerate(self.config.arm.joints)
        )
        errors = []
        if reply.flags & FLAG_HOLD:
            errors.append("watchdog_hold")
        if reply.flags & FLAG_FAULT:
            errors.append("servo_fault")
        if reply.flags & FLAG_BUS:
            errors.append("servo_missing")
        if "n" in reply.extras:
            self._picks = int(reply.extras["n"])
        return RobotState(
            time_s=time.monotonic(),
            joints_deg=joints,
            servos=servos,
            pick_phase=reply.phase or "idle",
            picks_done=self._picks,
            fruit_held=None,
            knife_on=bool(reply.flags & FLAG_KNIFE),
            errors=tuple(errors),
            stopped=bool(reply.flags & FLAG_STOPPED),
        )


def open_lower(port: str, config: RobotConfig, **kwargs) -> LowerRobot:
    """Opens the lower computer on a serial port; DeviceNotFound (naming the port) when it is not there."""
    robot = LowerRobot(port, config, **kwargs)
    robot.link.open()
    return robot
