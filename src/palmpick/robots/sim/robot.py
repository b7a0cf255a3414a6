"""SimRobot: the Robot protocol on a MuJoCo arm, tree, fruit and basket, advanced on a SimClock.

The physics advances only when the loop asks (advance_to), so a headless run goes as fast as the host
can step it. A fruit hangs on its stalk (a ball-joint constraint at the stalk's top) until the knife runs
while both jaws touch it; the grasp then holds it (a weld made at the pose where the jaws closed) until
the jaws open, and it falls under gravity into the basket or onto the ground.
"""

from __future__ import annotations

import logging
import math

import mujoco
import numpy as np

from palmpick.config import RobotConfig
from palmpick.control.clock import SimClock
from palmpick.control.pick import PickRunner
from palmpick.robots.base import Ack, Capabilities, RobotState, ServoState
from palmpick.robots.sim.mjcf import build_mjcf, sim_params
from palmpick.robots.sim.scene import Scene
from palmpick.robots.sim.servo import ServoBank

log = logging.getLogger(__name__)

CUT_S = 0.2  # knife on-time that severs a held fruit's stalk (GA12-N20 at 210:1 through a citrus stalk)


def bus_time_s(baud: int, return_delay_us: int, n_servos: int = 4) -> float:
    """Protocol 1.0 time of one command cycle: SYNC_WRITE goal+speed, then READ present position per servo.

    SYNC_WRITE: FF FF FE LEN 83 addr L [id + 4 bytes] x N CHK = 8 + 5N bytes; READ: 8 bytes out, status
    8 bytes back (2 data bytes) after the Return Delay Time; 10 bits per byte (8N1).
    """
    nbytes = 8 + 5 * n_servos + n_servos * (8 + 8)
    return nbytes * 10 / baud + n_servos * return_delay_us * 1e-6


_MINUS_PLUS_ONE = np.array([-1.0, 1.0])  # the lower and upper bound of an actuator's force range


def _index(ids) -> slice | np.ndarray:
    """A slice when the ids run consecutively (as the generated model lays the arm out): indexing with it
    is a view, where an index array gathers a copy on each of the ~500 physics steps a second."""
    a = np.asarray(ids, dtype=np.int64)
    if a.size and np.all(np.diff(a) == 1):
        return slice(int(a[0]), int(a[-1]) + 1)
    return a


class SimRobot:
    def __init__(
        self,
        cfg: RobotConfig,
        scene: Scene,
        clock: SimClock | None = None,
        initial_deg=None,
    ) -> None:
        self.cfg = cfg
        self.scene = scene
        self.clock = clock or SimClock()
        self.capabilities = Capabilities(
            can_pick=True, reports_fruit_held=True, name="sim (MuJoCo)", clock="simulated", camera=True
        )
        self.xml = build_mjcf(cfg, scene)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = float(m.opt.timestep)
        self._jq = _index([m.jnt_qposadr[m.joint(j.name).id] for j in cfg.arm.joints])
        self._jv = _index([m.jnt_dofadr[m.joint(j.name).id] for j in cfg.arm.joints])
        self._act = _index([m.actuator(j.name).id for j in cfg.arm.joints])
        self._act_twist = m.actuator("twist").id
        self._act_jaws = np.array([m.actuator("jaw_left").id, m.actuator("jaw_right").id])
        self._jaw_geoms = {m.geom("jaw_left_geom").id, m.geom("jaw_right_geom").id}
        self._fruit_geom = {m.geom(f"{f.name}_geom").id: i for i, f in enumerate(scene.fruits)}
        self._fruit_body = [m.body(f.name).id for f in scene.fruits]
        self._fruit_qadr = [m.jnt_qposadr[m.joint(f"{f.name}_free").id] for f in scene.fruits]
        self._eq_stalk = [m.equality(f"stalk_{f.name}").id for f in scene.fruits]
        self._eq_grasp = [m.equality(f"grasp_{f.name}").id for f in scene.fruits]
        self._gripper_body = m.body("gripper").id
        self._knife_geom = m.geom("knife").id
        g = sim_params()["gripper"]
        self._open_m = float(g["finger_open_m"])
        self._pwm_span = float(g["pwm_span_deg"])
        lim = cfg.arm.limits_deg
        self._lo, self._hi = lim[:, 0], lim[:, 1]
        self._top = cfg.arm.max_speed_deg_s
        # a position beyond a limit by less than one servo tick is not one the servo can tell from the limit
        self._tick = np.array([j.servo.deg_per_tick for j in cfg.arm.joints])
        self._lo_tick, self._hi_tick = self._lo - self._tick, self._hi + self._tick
        # likewise a speed above the top speed by less than one Present Speed unit (addr 38 in the e-manuals'
        # control tables: 0.114 rpm a unit on the MX-28, 0.111 on the AX-12A) is one the servo reads as its top speed
        self._top_unit = self._top + np.array([j.servo.speed_unit_rpm * 6.0 for j in cfg.arm.joints])
        self._rad_s_to_top = (180.0 / math.pi) / self._top
        self._monitor_bounds = tuple(
            a.tolist() for a in (self._lo_tick, self._hi_tick, self._top, self._top_unit)
        )
        self._stall = np.array(
            [sim_params()["servo"][j.servo.name]["stall_torque_nm"] for j in cfg.arm.joints]
        )
        self._stall_col = self._stall[:, None]
        q0 = cfg.arm.zero_pose_deg if initial_deg is None else np.asarray(initial_deg, dtype=float)
        self.data.qpos[self._jq] = np.radians(q0)
        self.servos = ServoBank(cfg.arm, q0, sim_params()["servo"])
        # each arm joint's diagonal in the mass matrix MjData.M (rows lower-triangular, the diagonal last)
        self._dof_diag = self.model.M_rowadr[self._jv] + self.model.M_rownnz[self._jv] - 1
        self.pick = PickRunner(cfg.pick)
        self._pwm_applied: tuple[int, int] | None = None
        self._apply_pwm()
        mujoco.mj_forward(self.model, self.data)
        self._t0 = self.clock.now_s()  # sim time at data.time == 0
        self.bus_s = bus_time_s(cfg.bus.baud, cfg.bus.return_delay_us, len(cfg.arm.joints))
        self._seq = 0
        self.held: int | None = None  # index of the fruit in the jaws
        self.cut: set[int] = set()
        self._knife_on_held_s = 0.0
        self.knife_on = False
        self._pick_goal: tuple[float, float, float, float] | None = None
        self._moving_speed = float(np.max(self._top))  # until the host sends one: the servos' top speed
        self._knife_shown = False
        self.stopped = False
        self.violations = {"position": 0, "speed": 0}
        self.max_speed_ratio = 0.0
        self.errors: list[str] = []
        self._connected = False

    # -- the Robot protocol --------------------------------------------------------------------------------
    def connect(self) -> RobotState:
        self._connected = True
        return self.state()

    def command_joints(self, joints_deg, speed_deg_s: float) -> Ack:
        """Goal positions and moving speed to the four servos; the ack comes after the bus cycle's time."""
        self._seq += 1
        if speed_deg_s is not None and math.isfinite(speed_deg_s) and speed_deg_s > 0:
            self._moving_speed = float(speed_deg_s)
            self.pick.speed_cap_deg_s = self._moving_speed
        if self.pick.running:
            bits = 1 << 6  # the pick owns the arm: the command is refused (instruction error)
        elif self.stopped:
            bits = 1 << 6
        else:
            bits = self.servos.set_goal(joints_deg, speed_deg_s)
        self.advance_to(self.clock.now_s() + self.bus_s)
        return Ack(self._seq, self.joints_deg(), (bits,) * 4 if bits else (), self.bus_s)

    def state(self) -> RobotState:
        q = self.joints_deg()
        qd = np.degrees(self.data.qvel[self._jv])
        frc = self.data.actuator_force[self._act]
        servos = tuple(
            ServoState(
                id=j.id,
                position_deg=float(q[i]),
                moving=bool(abs(qd[i]) > 1.0),
                load_pct=float(100.0 * frc[i] / sim_params()["servo"][j.servo.name]["stall_torque_nm"]),
            )
            for i, j in enumerate(self.cfg.arm.joints)
        )
        return RobotState(
            time_s=self.clock.now_s(),
            joints_deg=q,
            servos=servos,
            pick_phase=self.pick.phase,
            picks_done=self.pick.picks_done,
            fruit_held=self.held is not None,
            knife_on=self.knife_on,
            errors=tuple(self.errors),
            stopped=self.stopped,
        )

    def start_pick(self, return_deg=None) -> None:
        if self.stopped:
            raise RuntimeError("stopped: a pick needs the stop released first")
        q = self.joints_deg()
        ret = tuple(return_deg) if return_deg is not None else q
        self._pick_goal = None
        self.pick.start(self.clock.now_s(), tuple(self.servos.goal), ret)

    def stop(self) -> None:
        """Knife off first, then every joint holds where it is; latched until reset_stop()."""
        self.knife_on = False
        self.pick.stop(self.clock.now_s(), "emergency_stop")
        self.stopped = True
        self.servos.hold(self.joints_deg())

    def reset_stop(self) -> None:
        """Clears the latch and moves nothing (the servos keep the hold goal stop() gave them).

        The simulator's latch is host-side only and it starts unlatched: it lives in the same process as the
        control loop, so it cannot reboot behind the host's back (the reason the lower computer boots
        stopped, docs/protocol.md); the loop's own latch (ControlLoop.reset) still needs the operator.
        """
        self.stopped = False

    def close(self) -> None:
        self._connected = False

    # -- the simulation --------------------------------------------------------------------------------
    def joints_deg(self) -> tuple[float, float, float, float]:
        q = np.degrees(self.data.qpos[self._jq])
        return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))

    @property
    def sim_time_s(self) -> float:
        return self._t0 + float(self.data.time)

    def advance_to(self, t_s: float) -> None:
        """Step the physics until the clock reaches t_s (whole steps; the clock shows the physics' time)."""
        n = int(math.floor((t_s - self.sim_time_s) / self.dt + 1e-9))
        for _ in range(max(0, n)):
            self._step()
        self.clock.advance_to(max(self.clock.now_s(), self.sim_time_s))

    def _pwm_to_twist_rad(self, us: int) -> float:
        return math.radians((us - 1500) / 1000.0 * self._pwm_span / 2)

    def _pwm_to_jaw_m(self, us: int) -> float:
        s = self.cfg.pick
        frac = (us - s.gripper_closed_us) / (s.gripper_open_us - s.gripper_closed_us)
        return min(max(frac, 0.0), 1.0) * self._open_m

    def _apply_pwm(self) -> None:
        us = (self.pick.twist_us, self.pick.gripper_us)
        if us == self._pwm_applied:  # the PWM servos' set-points stay in ctrl until the pulses change
            return
        self.data.ctrl[self._act_twist] = self._pwm_to_twist_rad(us[0])
        self.data.ctrl[self._act_jaws] = self._pwm_to_jaw_m(us[1])
        self._pwm_applied = us

    def _step(self) -> None:
        d = self.data
        t = self.sim_time_s
        if self.pick.running:
            was = self.pick.phase
            out = self.pick.step(t, self.joints_deg())
            if out.joint_goal is not None and not self.stopped and out.joint_goal != self._pick_goal:
                # the pick moves at its carry speed, never above the moving speed the host last sent
                self.servos.set_goal(out.joint_goal, out.speed_deg_s)
                self._pick_goal = out.joint_goal
            self.knife_on = out.knife_on
            if was == "closing" and out.phase != "closing":
                self._grasp()
            # the jaws open in releasing: the weld goes with them (an aborted pick keeps its grip)
            if out.phase in ("releasing", "returning", "done") and self.held is not None:
                self._release()
        else:
            self.knife_on = False
        if self.knife_on and self.held is not None and self.held not in self.cut:
            self._knife_on_held_s += self.dt
            if self._knife_on_held_s >= CUT_S:
                d.eq_active[self._eq_stalk[self.held]] = 0
                self.cut.add(self.held)
                log.info("stalk of %s cut", self.scene.fruits[self.held].name)
        if self.knife_on != self._knife_shown:  # the knife shows red while it runs
            self.model.geom_rgba[self._knife_geom] = (
                (1, 0.2, 0.2, 1) if self.knife_on else (0.8, 0.8, 0.85, 1)
            )
            self._knife_shown = self.knife_on
        qvel = d.qvel[self._jv]
        sp = self.servos.advance(self.dt, np.degrees(d.qpos[self._jq]), np.degrees(qvel), d.M[self._dof_diag])
        d.ctrl[self._act] = np.radians(sp)
        # a DC motor's torque falls linearly with speed to zero at its no-load speed (the servo's top
        # speed): the torque available this step is stall * (+-1 - omega / omega_0), both bounds at once
        w = qvel * self._rad_s_to_top  # omega / omega_0
        self.model.actuator_forcerange[self._act] = self._stall_col * (_MINUS_PLUS_ONE - w[:, None])
        self._apply_pwm()
        mujoco.mj_step(self.model, d)
        self._monitor()

    def _monitor(self) -> None:
        """Count simulated positions beyond a limit (by more than a tick) and speeds above the top speed.

        On every physics step, four joints: plain floats cost a fraction of numpy's calls on 4-arrays."""
        rad = 180.0 / math.pi
        q = self.data.qpos[self._jq].tolist()
        w = self.data.qvel[self._jv].tolist()
        beyond = fast = False
        ratio = self.max_speed_ratio
        for qi, wi, lo, hi, top, top_unit in zip(q, w, *self._monitor_bounds, strict=True):
            deg = qi * rad
            beyond = beyond or deg < lo or deg > hi
            speed = abs(wi) * rad
            ratio = max(ratio, speed / top)
            fast = fast or speed > top_unit
        self.max_speed_ratio = ratio
        if beyond:
            self.violations["position"] += 1
        if fast:
            self.violations["speed"] += 1

    def _jaw_contacts(self) -> dict[int, set[int]]:
        """fruit index -> the jaw geoms touching it."""
        d = self.data
        touching: dict[int, set[int]] = {}
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            for a, b in ((g1, g2), (g2, g1)):
                if a in self._jaw_geoms and b in self._fruit_geom:
                    touching.setdefault(self._fruit_geom[b], set()).add(a)
        return touching

    def _grasp(self) -> None:
        both = [i for i, jaws in self._jaw_contacts().items() if len(jaws) == 2]
        if not both:
            log.info("jaws closed on no fruit")
            return
        i = both[0]
        m, d = self.model, self.data
        eq = self._eq_grasp[i]
        # weld at the current relative pose: body2 (fruit) in body1's (gripper's) frame
        gb, fb = self._gripper_body, self._fruit_body[i]
        rot_g = d.xmat[gb].reshape(3, 3)
        rel_pos = rot_g.T @ (d.xpos[fb] - d.xpos[gb])
        q_inv = np.zeros(4)
        mujoco.mju_negQuat(q_inv, d.xquat[gb])
        rel_q = np.zeros(4)
        mujoco.mju_mulQuat(rel_q, q_inv, d.xquat[fb])
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_pos
        m.eq_data[eq, 6:10] = rel_q
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1
        self.held = i
        self._knife_on_held_s = 0.0
        log.info("holding %s", self.scene.fruits[i].name)

    def _release(self) -> None:
        if self.held is None:
            return
        self.data.eq_active[self._eq_grasp[self.held]] = 0
        log.info("released %s", self.scene.fruits[self.held].name)
        self.held = None

    # -- what the scene looks like now --------------------------------------------------------------
    def fruit_positions(self) -> np.ndarray:
        return np.array([self.data.qpos[a : a + 3] for a in self._fruit_qadr]).reshape(-1, 3)

    def in_basket(self) -> list[bool]:
        return [self.scene.basket.contains(p) for p in self.fruit_positions()]

    def on_stalk(self) -> list[bool]:
        return [bool(self.data.eq_active[e]) for e in self._eq_stalk]
