"""The robot's station: the back half of the control loop, fed by a remote operator over Zenoh.

Runs next to the arm: the robot backend, mapping, IK, safety, the pick sequence and recording are the
ControlLoop's (control/loop.py), unchanged. What this adds:
- the loop's filter is empty (the operator filtered) and its trigger is the operator's (remote_trigger.py);
- hand messages reach the loop only if the sender holds the lease, is engaged, and the message is fresh
  and in order (freshness.py); whatever arrives, the loop's SafetyGate still enforces every limit;
- a watchdog holds the arm within silence_timeout_ms + tick_ms of the operator falling silent (plus however
  late the OS ran the ticker: `tick_late_ms` in the hold), says why, and stays held until the operator
  re-engages (watchdog.py);
- the emergency stop from any authorised operator, with or without the lease, always goes through and is
  acknowledged; it latches (control/loop.py): no mode or engage request releases it, only a `reset`
  control message, the operator's explicit act (a button on the operator's page, `palmpick operator
  --send-reset`), from the lease holder or, when nobody holds the lease, from any authorised operator;
  a repeated reset message (same session and seq) is answered again, not run again;
- the loop's EventBus topics, the robot's state and its camera are published for the operators.

Threads: Zenoh delivers messages on its own threads; one lock serialises every call into the loop and the
robot. The ticker thread advances a simulated robot in real time and runs the watchdog and the lease.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from palmpick.config import RobotConfig
from palmpick.control.loop import CAUSE_REMOTE_ESTOP, ControlLoop
from palmpick.control.modes import Mode, StopLatched
from palmpick.control.payloads import Hold, Payload, to_json
from palmpick.fields import is_integer
from palmpick.hand.frame import HandFrame
from palmpick.remote import keys
from palmpick.remote.config import RemoteConfig
from palmpick.remote.freshness import StreamGate
from palmpick.remote.lease import LeaseTable
from palmpick.remote.messages import MessageError, Sender, decode, encode_image, frame_from_hand_body
from palmpick.remote.remote_trigger import RemoteTrigger, pick_from_event
from palmpick.remote.watchdog import HoldWatchdog
from palmpick.remote.zsession import ZenohOptions, open_session, robot_acl
from palmpick.robots.base import Robot
from palmpick.session import Session, build_session, simulated
from palmpick.signal.chain import FilterChain

log = logging.getLogger(__name__)


def station_stages(cfg: RobotConfig) -> tuple[FilterChain, RemoteTrigger]:
    """The frame path's stages on a robot station: an empty filter (the operator's station filtered) and
    the operator's trigger (it detected the gesture; its picks arrive as events)."""
    return FilterChain(cfg.filter.with_stages()), RemoteTrigger()


def station_session(
    cfg: RobotConfig, robot: Robot, *, record: str | None = None, metadata: dict[str, str] | None = None
) -> Session:
    """The session a robot station runs (session.py), its loop built with the station's stages."""
    chain, trigger = station_stages(cfg)
    return build_session(cfg, robot, record=record, metadata=metadata, filter=chain, trigger=trigger)


def station_loop(cfg: RobotConfig, robot: Robot) -> ControlLoop:
    """The loop of a robot station that records nothing (tests, benchmarks)."""
    return station_session(cfg, robot).loop


@dataclass
class StationStats:
    hand_received: int = 0
    hand_applied: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    estops: int = 0
    holds_on_silence: int = 0
    last_hold: dict[str, Any] | None = None
    latency_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))  # published -> applied
    transport_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))  # published -> received
    wait_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))  # received -> loop free
    # how late each tick ran after it was due: the OS's share of the hold bound, which no code here controls
    tick_late_ms: deque = field(default_factory=lambda: deque(maxlen=20_000))

    def drop(self, why: str) -> None:
        self.dropped[why] = self.dropped.get(why, 0) + 1


def _json_state(state) -> dict[str, Any]:
    d = dataclasses.asdict(state)
    d["servos"] = [dict(s) for s in d["servos"]]
    return d


class RobotStation:
    def __init__(
        self,
        robot_id: str,
        loop: ControlLoop,
        zenoh: ZenohOptions,
        cfg: RemoteConfig | None = None,
        camera: Callable[[], Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_event: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        keys.check_name(robot_id, "robot id")
        self.robot_id = robot_id
        self.loop = loop
        self.cfg = cfg or RemoteConfig()
        self.zopts = zenoh
        self.clock = clock
        self.camera = camera
        self.on_event = on_event or (lambda e: None)
        self.lock = threading.RLock()
        self.stats = StationStats()
        self.lease = LeaseTable(self.cfg.lease_ttl_s, frozenset(zenoh.operators) if zenoh.operators else None)
        self.hand_gate = StreamGate(self.cfg.max_age_ms, self.cfg.synced_clocks)
        self.event_gate = StreamGate(self.cfg.max_age_ms * 5, self.cfg.synced_clocks)
        self.watchdog = HoldWatchdog(self.cfg.silence_timeout_ms / 1000.0)
        self.sender = Sender(robot_id)
        self.engaged = False
        self.hold_reason: str | None = "no_operator"
        self._estops_seen: deque[tuple[str, int]] = deque(maxlen=256)
        self._resets_done: dict[tuple[str, int], dict[str, Any]] = {}  # (session, seq) -> the reply given
        self._last_applied_s = -1e9
        self._idle_t_us = 0
        self._tick_due_s: float | None = None  # when the ticker should run next
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.session = None
        # The operator filtered and detected the taps: the loop here must neither filter again nor detect;
        # it was built with the station's stages (station_loop)
        if not isinstance(loop.trigger, RemoteTrigger) or loop.filter.cfg.stages:
            raise ValueError(
                "a robot station drives a loop built with its own stages (an empty filter, the operator's "
                "trigger): build it with palmpick.remote.robot_station.station_loop"
            )
        self.trigger: RemoteTrigger = loop.trigger

    # -- life cycle ---------------------------------------------------------------------------------
    def start(self) -> None:
        import zenoh

        acl = robot_acl(self.robot_id, self.zopts.operators, self.zopts.watchers) if self.zopts.tls else None
        self.session = s = open_session(self.zopts, acl)
        rid = self.robot_id
        self._pub = {
            t: s.declare_publisher(
                keys.state(rid, t),
                congestion_control=zenoh.CongestionControl.BLOCK
                if t in ("mode", "safety", "pick", "lease")
                else zenoh.CongestionControl.DROP,
                priority=zenoh.Priority.INTERACTIVE_HIGH if t in ("safety", "mode") else zenoh.Priority.DATA,
                express=True,
            )
            for t in keys.STATE_TOPICS
        }
        self._cam_pub = s.declare_publisher(keys.camera(rid), congestion_control=zenoh.CongestionControl.DROP)
        self._subs = [
            s.declare_subscriber(keys.all_operators(rid, "hand"), self._on_hand),
            s.declare_subscriber(keys.all_operators(rid, "event"), self._on_event),
            s.declare_subscriber(keys.all_operators(rid, "estop"), self._on_estop_put),
            s.liveliness().declare_subscriber(keys.all_operators(rid, "alive"), self._on_liveliness),
        ]
        self._queryables = [
            s.declare_queryable(keys.all_operators(rid, "lease"), self._on_lease),
            s.declare_queryable(keys.all_operators(rid, "control"), self._on_control),
            s.declare_queryable(keys.all_operators(rid, "estop"), self._on_estop_query),
        ]
        with self.lock:
            self.loop.start()
        self._unsubscribe = self.loop.bus.subscribe(self._forward)
        self._token = s.liveliness().declare_token(keys.alive(rid))
        self._threads = [threading.Thread(target=self._tick_loop, name="station-tick", daemon=True)]
        if self.camera is not None and self.cfg.camera_hz > 0:
            self._threads.append(
                threading.Thread(target=self._camera_loop, name="station-camera", daemon=True)
            )
        for t in self._threads:
            t.start()
        self._status("started")

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        with self.lock:
            self.engaged = False
        if self.session is not None:
            self._unsubscribe()
            self._token.undeclare()
            self.session.close()
            self.session = None

    # -- what the robot says --------------------------------------------------------------------------
    def _put(self, topic: str, payload: dict[str, Any], t_us: int = 0) -> None:
        if self.session is None:
            return
        try:
            self._pub[topic].put(
                self.sender.encode("state", {"topic": topic, "t_dev_us": t_us, "payload": payload})
            )
        except MessageError as exc:
            log.warning("state/%s not sent: %s", topic, exc)

    def _forward(self, topic: str, t_us: int, payload: Payload) -> None:
        """The loop's EventBus -> state/<topic> (the topics operators watch), as JSON."""
        if topic in self._pub:
            self._put(topic, to_json(payload), t_us)

    def _status(self, what: str, **extra: float | str | None) -> None:
        body = {
            "event": what,
            "robot": self.robot_id,
            "holder": self.lease.holder,
            "engaged": self.engaged,
            "hold": self.hold_reason,
            "mode": self.loop.modes.mode,
        } | extra
        self._put("station", body)
        self.on_event({"type": "station"} | body)

    def _hold(self, reason: str, **extra: float | str | None) -> None:
        """Stop following the hand: the loop's collaborative switch off holds the arm where it is."""
        with self.lock:
            since = (self.clock() - self._last_applied_s) * 1000.0
            if not self.engaged:
                extra = extra | {"already_held": self.hold_reason}
            elif since < 1e6:  # this hold stopped a moving stream: how long the arm went without a frame
                extra = extra | {"since_last_frame_ms": round(since, 1)}
            self.engaged = False
            # the details first, then the reason, both under the lock: whoever sees the new hold_reason
            # sees its details too (they were set after the lock, and a reader could find none)
            self.stats.last_hold = {"hold": reason} | extra
            self.hold_reason = reason
            try:
                if self.loop.modes.mode == Mode.READY:
                    self.loop.set_collaborative(False)
            except ValueError as exc:
                log.warning("hold: %s", exc)
            self.loop.bus.publish("safety", self._idle_t_us, Hold(reason, extra))
        self._status("hold", reason=reason, **extra)

    # -- the operator's stream ----------------------------------------------------------------------------
    def _operator_of(self, key: str, src: str) -> str:
        op, _ = keys.parse_operator_key(self.robot_id, key)
        if src != op:
            raise MessageError(f"sender {src!r} writes under operator {op!r}")
        return op

    def _on_hand(self, sample) -> None:
        recv_ns = time.time_ns()
        self.stats.hand_received += 1
        try:
            env = decode(sample.payload.to_bytes(), "hand")
            op = self._operator_of(str(sample.key_expr), env.src)
            frame = frame_from_hand_body(env.body)
        except (MessageError, ValueError) as exc:
            self.stats.drop("malformed")
            log.debug("hand message dropped: %s", exc)
            return
        now = self.clock()
        with self.lock:
            locked_ns = time.time_ns()
            if not self.lease.holds(op, env.session, now):
                self.stats.drop("no_lease")
                return
            why = self.hand_gate.check(env, frame.timestamp_us, recv_ns)
            if why is not None:
                self.stats.drop(why)
                return
            if not self.engaged or not self.watchdog.feed(now):
                self.stats.drop("not_engaged")
                return
            try:
                self.loop.on_frame(frame)
            except Exception as exc:  # noqa: BLE001 - the backend failed (a pulled serial cable...): hold, say so
                log.exception("the loop failed on a remote frame")
                self.stats.drop("robot_error")
                self._hold("robot_error", error=str(exc))
                return
            self._last_applied_s = now
            self._idle_t_us = frame.timestamp_us
            self.stats.hand_applied += 1
        self.stats.latency_ms.append((time.time_ns() - env.t_ns) / 1e6)
        self.stats.transport_ms.append((recv_ns - env.t_ns) / 1e6)
        self.stats.wait_ms.append((locked_ns - recv_ns) / 1e6)

    def _on_event(self, sample) -> None:
        try:
            env = decode(sample.payload.to_bytes(), "event")
            op = self._operator_of(str(sample.key_expr), env.src)
            t = env.body.get("timestamp")
            if not is_integer(t):
                raise MessageError(f"event timestamp must be an integer, got {t!r}")
        except (MessageError, ValueError) as exc:
            self.stats.drop("malformed_event")
            log.debug("event dropped: %s", exc)
            return
        with self.lock:
            if not self.lease.holds(op, env.session, self.clock()) or not self.engaged:
                self.stats.drop("event_not_engaged")
                return
            if self.event_gate.check(env, t, time.time_ns()) is not None:
                self.stats.drop("event_stale_or_reordered")
                return
            kind = env.body.get("type")
            if kind == "pick":
                try:
                    self.trigger.push(pick_from_event(env.body))
                except MessageError as exc:
                    self.stats.drop("malformed_event")
                    log.debug("pick dropped: %s", exc)
                    return
            elif kind == "tap":
                self.loop.bus.publish("tap", t, {k: v for k, v in env.body.items() if k != "type"})

    # -- the lease ------------------------------------------------------------------------------------
    def _reply(self, query, body: dict[str, Any]) -> None:
        try:
            data = self.sender.encode("reply", body)
        except MessageError as exc:  # e.g. a NaN in a snapshot: answer, but say so
            data = self.sender.encode("reply", {"ok": False, "error": f"reply not encodable: {exc}"})
        query.reply(query.key_expr, data)

    def _on_lease(self, query) -> None:
        try:
            env = decode(query.payload.to_bytes() if query.payload is not None else b"", "lease")
            op = self._operator_of(str(query.key_expr), env.src)
            action = env.body.get("op")
            if action not in ("acquire", "renew", "release"):
                raise MessageError(f"lease op must be acquire, renew or release, got {action!r}")
        except (MessageError, ValueError) as exc:
            self._reply(query, {"granted": False, "reason": "bad_request", "error": str(exc)})
            return
        now = self.clock()
        with self.lock:
            before = self.lease.holder
            rep = getattr(self.lease, action)(op, env.session, now)
            if (
                action == "acquire"
                and rep.granted
                and (before != op or self.hand_gate.session != env.session)
            ):
                # a new holder (or the same operator restarted): fresh sequence, not engaged yet
                self.hand_gate.reset(env.session)
                self.event_gate.reset(env.session)
                self.engaged = False
                self.watchdog.disarm()
                self.hold_reason = "not_engaged"
                self._last_applied_s = -1e9  # "since the last frame" counts this operator's frames only
            elif action == "release" and rep.granted:
                self.hand_gate.reset(None)
                self.event_gate.reset(None)
        self._reply(query, rep.as_dict())
        if action == "release" and rep.granted:
            self._hold("operator_released", operator=op)
        if rep.granted and action != "renew" or (not rep.granted and action == "acquire"):
            self._put("lease", {"holder": self.lease.holder, "by": op, "op": action} | rep.as_dict())
            self.on_event({"type": "lease", "operator": op, "op": action} | rep.as_dict())

    def _on_liveliness(self, sample) -> None:
        import zenoh

        if sample.kind != zenoh.SampleKind.DELETE:
            return
        try:
            op, _ = keys.parse_operator_key(self.robot_id, str(sample.key_expr))
        except ValueError:
            return
        with self.lock:
            dropped = self.lease.drop(op)
            if dropped:
                self.hand_gate.reset(None)
                self.event_gate.reset(None)
        if dropped:
            # its session closed (process killed, cable pulled and the transport noticed): hold now
            self._hold("operator_gone", operator=op)
            self._put("lease", {"holder": None, "by": op, "op": "lost"})

    # -- control and the emergency stop ----------------------------------------------------------------
    def _on_control(self, query) -> None:
        try:
            env = decode(query.payload.to_bytes() if query.payload is not None else b"", "control")
            op = self._operator_of(str(query.key_expr), env.src)
        except (MessageError, ValueError) as exc:
            self._reply(query, {"ok": False, "error": str(exc)})
            return
        body = env.body
        action = body.get("action")
        if action == "reset":  # its own rule for the lease: see reset_stop
            self._reply(query, self.reset_stop(op, env.session, (env.session, env.seq)))
            return
        if action == "stats":  # watching needs no lease
            self._reply(query, {"ok": True} | self.stats_dict())
            return
        if action == "snapshot":  # watching needs no lease
            with self.lock:
                snap = {topic: to_json(p) for topic, p in self.loop.snapshot().items()}
            self._reply(query, {"ok": True, "snapshot": snap, "holder": self.lease.holder})
            return
        with self.lock:
            if not self.lease.holds(op, env.session, self.clock()):
                holder = self.lease.holder
                self._reply(
                    query, {"ok": False, "error": f"no lease (held by {holder})" if holder else "no lease"}
                )
                return
            try:
                if action == "set_mode":
                    self.loop.set_mode(body.get("mode"))  # type: ignore[arg-type]  # the loop checks it
                elif action in ("set_collaborative", "engage"):
                    on = bool(body.get("on", True))
                    if on and self.loop.stop_latched:  # engaging is a mode request: refused, not engaged
                        raise StopLatched("engage", self.loop.stop_cause)
                    if on:
                        self._engage_locked()
                    self.loop.set_collaborative(on)
                    if not on:
                        self.engaged = False
                        self.watchdog.disarm()
                        self.hold_reason = "collaborative_off"
                elif action == "reset_latency":
                    self.reset_latency()
                elif action == "set_setting":
                    self.loop.set_setting(body.get("key"), body.get("value"))  # type: ignore[arg-type]  # checked there
                else:
                    raise ValueError(f"unknown action {action!r}")
            except (ValueError, TypeError, RuntimeError) as exc:
                self._reply(query, {"ok": False, "error": str(exc)})
                return
            mode = self.loop.modes.mode
        self._reply(query, {"ok": True, "mode": mode, "engaged": self.engaged})
        self._status("control", action=action)

    def stats_dict(self) -> dict[str, Any]:
        import numpy as np

        s = self.stats

        def summary(d) -> dict[str, Any]:
            a = np.asarray(d, dtype=float)
            if not a.size:
                return {"n": 0, "p50": None, "p99": None, "max": None}
            r = lambda v: round(float(v), 3)  # noqa: E731
            return {
                "n": int(a.size),
                "p50": r(np.percentile(a, 50)),
                "p99": r(np.percentile(a, 99)),
                "max": r(a.max()),
            }

        return {
            "hand_received": s.hand_received,
            "hand_applied": s.hand_applied,
            "dropped": dict(s.dropped),
            "estops": s.estops,
            "holds_on_silence": s.holds_on_silence,
            "last_hold": s.last_hold,
            "latency_ms": summary(s.latency_ms),
            "transport_ms": summary(s.transport_ms),
            "lock_wait_ms": summary(s.wait_ms),
            "limit_violations": self.loop.stats.limit_violations,
        }

    def reset_latency(self) -> None:
        for d in (self.stats.latency_ms, self.stats.transport_ms, self.stats.wait_ms):
            d.clear()

    def _engage_locked(self) -> None:
        """Re-engage after a hold: the gate continues from where the arm is, so nothing jumps."""
        self.engaged = True
        self.hold_reason = None
        self.watchdog.disarm()  # armed by the first fresh frame (watchdog.feed)
        self.hand_gate.last_t_dev_us = None  # a new hand stretch may start from any device time
        self.loop.filter.reset()  # (its sample check refuses time going back, as a new operator's may)

    def reset_stop(self, by: str, session: str, key: tuple[str, int]) -> dict[str, Any]:
        """The `reset` control message: the operator's Reset of the latched stop (ControlLoop.reset). It
        moves nothing and engages nothing: the robot is idle and held, the lease holder then picks a mode.

        Allowed to the lease holder, or to any authorised operator while nobody holds the lease (an
        operator at the stopped robot's page who is not driving may still reset it; a driving operator's
        stop is not reset from elsewhere). At most once per message: a repeated one (same session and
        seq, a transport's retry) gets the first reply again and is not run again, so it can never
        release a later stop.
        """
        with self.lock:
            if key in self._resets_done:
                return self._resets_done[key] | {"repeated": True}
            holder = self.lease.holder
            if holder is not None and not self.lease.holds(by, session, self.clock()):
                return {
                    "ok": False,
                    "error": f"the lease is held by {holder}: only its holder resets the stop",
                }
            try:
                cleared = self.loop.reset(by=f"remote operator {by}")
            except Exception as exc:  # noqa: BLE001 - a robot that did not confirm: still stopped, say why
                log.warning("reset by %s failed: %s", by, exc)
                return {"ok": False, "error": str(exc), "mode": self.loop.modes.mode}
            self.engaged = False
            self.watchdog.disarm()
            self.hold_reason = "not_engaged"
            reply = {"ok": True, "mode": self.loop.modes.mode, "cleared": cleared, "by": by}
            self._resets_done[key] = reply
            while len(self._resets_done) > 256:
                self._resets_done.pop(next(iter(self._resets_done)))
        self._status("reset", by=by, cleared=cleared)
        return reply

    def emergency_stop(self, by: str, key: tuple[str, int] | None = None) -> dict[str, Any]:
        with self.lock:
            first = key is None or key not in self._estops_seen
            if key is not None and first:
                self._estops_seen.append(key)
            if first:
                self.loop.emergency_stop(cause=f"{CAUSE_REMOTE_ESTOP} by {by}")
                self.stats.estops += 1
                self.engaged = False
                self.watchdog.disarm()
                self.hold_reason = "emergency_stop"
            mode = self.loop.modes.mode
            joints = list(self.loop.robot.state().joints_deg)
        if first:
            self._status("estop", by=by)
        return {"stopped": mode == Mode.STOPPED, "mode": mode, "joints_deg": joints, "by": by}

    def _estop_from(self, key: str, payload) -> tuple[str, tuple[str, int] | None]:
        """Who asked; a stop that cannot be parsed still stops (safety first), it just cannot be deduplicated."""
        try:
            op, _ = keys.parse_operator_key(self.robot_id, key)
        except ValueError:
            op = "?"
        try:
            env = decode(payload.to_bytes() if payload is not None else b"", "estop")
            return op, (env.session, env.seq)
        except MessageError:
            return op, None

    def _on_estop_put(self, sample) -> None:
        op, k = self._estop_from(str(sample.key_expr), sample.payload)
        self.emergency_stop(op, k)

    def _on_estop_query(self, query) -> None:
        op, k = self._estop_from(str(query.key_expr), query.payload)
        self._reply(query, self.emergency_stop(op, k))

    # -- the ticker --------------------------------------------------------------------------------------
    def _tick_loop(self) -> None:
        tick = self.cfg.tick_ms / 1000.0
        state_every = 1.0 / self.cfg.state_hz
        next_state = 0.0
        robot = self.loop.robot
        sim = simulated(robot)  # the simulator runs in real time here; a real arm runs by itself
        advance = None if sim is None else sim.advance_to
        t0_wall, t0_sim = self.clock(), self.loop.clock.now_s()
        while not self._stop.is_set():
            try:
                next_state = self._tick(tick, state_every, next_state, robot, advance, t0_wall, t0_sim)
            except Exception:  # noqa: BLE001 - the watchdog must outlive any one failure
                log.exception("station tick failed; the next one runs")
                self._stop.wait(tick)

    def _tick(self, tick, state_every, next_state, robot, advance, t0_wall, t0_sim) -> float:
        now = self.clock()
        late = 0.0 if self._tick_due_s is None else max(0.0, now - self._tick_due_s)
        self.stats.tick_late_ms.append(late * 1000.0)
        with self.lock:
            if advance is not None:
                # the simulator runs in real time on the robot station; on an overloaded host it may
                # fall behind, but never holds the lock for more than two ticks of physics at once
                sim_now = self.loop.clock.now_s()
                advance(min(t0_sim + (now - t0_wall), sim_now + 2 * tick))
            silent = self.watchdog.check(now) if self.engaged else None
            lost = self.lease.tick(now)
            idle = (not self.engaged or not self.watchdog.armed) and now - self._last_applied_s > 2 * tick
            if idle:
                # nobody steers: the loop still runs (ramps to zero/ready, watches a pick) on frames
                # without a hand, so the gate holds wherever following the hand would be needed
                self._idle_t_us += int(tick * 1e6)
                try:
                    self.loop.on_frame(HandFrame(self._idle_t_us, -1, ()))
                except Exception as exc:  # noqa: BLE001 - the backend failed: say so, keep watching
                    if self.hold_reason != "robot_error":
                        log.exception("the loop failed on an idle frame")
                        self.hold_reason = "robot_error"
                        self.loop.bus.publish(
                            "safety", self._idle_t_us, Hold("robot_error", {"error": str(exc)})
                        )
        if silent is not None:
            self.stats.holds_on_silence += 1
            # silent_ms <= silence_timeout + tick + tick_late: the hold bound, and what the OS added to it
            self._hold(
                "operator_silent", silent_ms=round(silent * 1000.0, 1), tick_late_ms=round(late * 1000.0, 1)
            )
        if lost is not None:
            with self.lock:
                if self.lease.holder is None:  # (not if another operator took it meanwhile)
                    self.hand_gate.reset(None)
                    self.event_gate.reset(None)
            self._hold("lease_expired", operator=lost)
            self._put("lease", {"holder": None, "by": lost, "op": "expired"})
        if now >= next_state:
            next_state = now + state_every
            with self.lock:
                st = robot.state()
            self._put(
                "joints/state",
                _json_state(st)
                | {
                    "mode": self.loop.modes.mode,
                    "engaged": self.engaged,
                    "tracking": self.loop.tracking,
                    "hold": self.hold_reason,
                    "holder": self.lease.holder,
                },
            )
        self._tick_due_s = now + tick
        self._stop.wait(max(0.0, tick - (self.clock() - now)))
        return next_state

    def _camera_loop(self) -> None:
        period = 1.0 / self.cfg.camera_hz
        seq = 0
        failures = 0
        camera = self.camera
        assert camera is not None  # the thread runs only with a camera
        while not self._stop.wait(period):
            try:
                img = camera()
                failures = 0
            except Exception:  # noqa: BLE001 - a broken camera must not stop the arm
                failures += 1
                log.exception("camera failed (%d in a row)", failures)
                if failures >= 5:
                    log.error("camera given up after 5 failures; the arm goes on without it")
                    return
                continue
            if img is None:
                continue
            seq += 1
            self._cam_pub.put(encode_image(self.robot_id, seq, img))
