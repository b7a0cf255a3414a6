"""The picking assist's fruit in a live session (`palmpick serve`, the interactive `palmpick demo`).

`LiveFruit` runs the assist's perception (assist/fruit.py CameraFruit) in a thread of its own on the frames
of the robot's cameras, at [assist] scene_hz, and only while the loop asks for fruit (a mode other than
off): the runner never waits for a render or a detection (docs/assist.md "In the console").
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from palmpick.assist import CameraFruit, SeenFruit
    from palmpick.assist.fruit import Camera
    from palmpick.config import RobotConfig
    from palmpick.control.loop import ControlLoop

log = logging.getLogger(__name__)
# no look for this long (the renderer's own answer timeout, robots/sim/camera_process.py): what the last one
# saw is no longer offered
LOOK_STALE_S = 5.0


class LiveFruit:
    """The picking assist's FruitSource in a live session: CameraFruit's perception (the tracker's ids,
    the gripper camera's close-ups) runs in a thread of its own, and the loop's frame only reads what it
    found last. The thread starts on the loop's first question (the loop asks only while the assist's mode
    is not off) and sleeps, rendering and perceiving nothing, from `idle_s` after its last question.

    `use(scene, gripper, note)` gives it the cameras of the robot now connected (a new tracker: new ids),
    or none and why not (a real arm: `note` says so, in the log once and in the page); the cameras are
    callables as CameraFruit takes them (assist/fruit.py RGBD), here the renderer process's frames."""

    def __init__(self, cfg: RobotConfig, idle_s: float | None = None) -> None:
        self.cfg = cfg
        a = cfg.assist
        # a frame or two of the tree camera's pace without a question: the mode is off (or the hand gone)
        self.idle_s = idle_s if idle_s is not None else 2.0 / a.scene_hz
        self._cv = threading.Condition()
        self._cameras: tuple[Camera | None, Camera | None] = (None, None)
        self.note = "no robot connected"
        self._inner: CameraFruit | None = None
        self._generation = 0  # use() counts up: a look begun on the old robot's cameras is dropped
        self._seen: list[SeenFruit] = []
        self._look_t = -np.inf  # the loop's time of the last look
        self._asked_wall = -np.inf  # when the loop last asked (monotonic)
        self._asked_t = 0.0  # the loop's clock then
        self._near: tuple[np.ndarray, float] | None = None  # a close-up asked for: (near, monotonic)
        self._close: tuple[np.ndarray, float, bool] | None = None  # its answer: (position, monotonic, given)
        self._thread: threading.Thread | None = None
        self._sleeping = False
        # a close-up asked for (or made) within two of the gripper camera's periods is current
        self._close_window_s = 2.0 / cfg.assist.servo_hz
        self._closed = False
        self._warned = ""
        self.looks = 0  # tree-camera perception runs (the live session's cost: docs/assist.md)
        self.close_ups = 0
        self.cpu_s = 0.0  # this thread's CPU time in perception and waiting on the renderer

    @property
    def has_cameras(self) -> bool:
        return any(c is not None for c in self._cameras)

    def use(self, scene: Camera | None, gripper: Camera | None, note: str) -> None:
        with self._cv:
            self._cameras = (scene, gripper)
            self.note = note
            self._inner = None  # built in the thread on the next question: ids start again
            self._generation += 1
            self._seen, self._near, self._close = [], None, None
            self._look_t = -np.inf
            self._cv.notify_all()
        if scene is None and gripper is None:
            log.info("the picking assist on this robot: %s", note)

    @property
    def idle(self) -> bool:
        """Whether nothing runs: no thread yet, or it sleeps until the loop asks again."""
        return self._thread is None or self._sleeping

    def on_event(self, topic: str, _t_us: int, payload: object) -> None:
        """A bus listener: an assist mode set while this robot gives no fruit is said in the log at once
        (the page says it in its Assist line)."""
        mode = getattr(payload, "mode", "off")
        if topic == "assist" and mode != "off" and not self.has_cameras:
            with self._cv:
                said, self._warned = self._warned, self.note
            if said != self.note:
                log.warning("the picking assist (%s) has no fruit: %s", mode, self.note)

    def tracked(self) -> list[SeenFruit]:
        """What the last look found (the tracker's confirmed fruit), as the assist is offered it."""
        with self._cv:
            return list(self._seen)

    # -- FruitSource: called by the assist in the loop's frame -----------------------------------------
    def fruit(self, t_s: float) -> list[SeenFruit]:
        with self._cv:
            if not self.has_cameras:
                if self._warned != self.note:
                    self._warned = self.note
                    log.warning("the picking assist has no fruit: %s", self.note)
                return []
            self._warned = ""  # (a robot without cameras later is said again)
            self._asked_wall, self._asked_t = time.monotonic(), t_s
            if self._sleeping:
                self._cv.notify_all()  # (awake, the thread keeps its own pace: no wake-up every frame)
            if self._thread is None and not self._closed:
                self._thread = threading.Thread(target=self._run, name="palmpick-assist-fruit", daemon=True)
                self._thread.start()
                log.info(
                    "the picking assist sees the fruit: %s, at %g Hz", self.note, self.cfg.assist.scene_hz
                )
            # "unseen for seen_within_s" is the looks' verdict (CameraFruit filters at each look's time): a
            # look that comes late (the renderer runs niced, under the arm's control and the page) drops
            # nothing it saw; looks stopped altogether (a renderer that hangs) offer nothing
            if t_s - self._look_t > LOOK_STALE_S:
                return []
            return list(self._seen)

    def close_up(self, t_s: float, near_m: np.ndarray) -> np.ndarray | None:
        """The newest close-up the thread made for the fruit near `near_m` (each one given once), asking
        for the next; None until there is one."""
        with self._cv:
            if self._cameras[1] is None:
                return None
            now = time.monotonic()
            self._asked_wall, self._asked_t = now, t_s
            new = self._near is None or now - self._near[1] > self._close_window_s
            self._near = (np.asarray(near_m, dtype=float).copy(), now)
            if new or self._sleeping:
                self._cv.notify_all()  # the first close-up asked for: the thread's wait ends now
            got = self._close
            if got is None or got[2] or now - got[1] > self._close_window_s:
                return None
            self._close = (got[0], got[1], True)
            return got[0].copy()

    # -- the thread --------------------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._perceive()
        except Exception:  # noqa: BLE001 - the assist goes without fruit; the arm and the page go on
            log.exception("the picking assist's perception stopped: snap and auto mean no fruit from now on")
            with self._cv:
                self._cameras, self._seen = (None, None), []
                self.note = "no fruit source: the assist's perception stopped (see the log)"

    def _perceive(self) -> None:
        from palmpick.assist import CameraFruit

        a = self.cfg.assist
        next_look = next_close = 0.0
        while True:
            with self._cv:
                while not self._closed and (
                    not self.has_cameras or time.monotonic() - self._asked_wall > self.idle_s
                ):
                    self._sleeping = True
                    self._cv.wait()  # the mode is off, or no robot: nothing runs
                self._sleeping = False
                if self._closed:
                    return
                if self._inner is None:
                    scene, gripper = self._cameras
                    self._inner = CameraFruit(a, self.cfg.perception, scene, gripper)
                inner, gen, t = self._inner, self._generation, self._asked_t
                near = self._near
            now = time.monotonic()
            cpu0 = time.thread_time()
            if near is not None and now - near[1] <= self._close_window_s and now >= next_close:
                n = inner.servo_frames
                pos = inner.close_up(t, near[0])
                if inner.servo_frames > n:  # (CameraFruit paces itself on the loop's clock too)
                    next_close = now + 1.0 / a.servo_hz
                    with self._cv:
                        if gen == self._generation and pos is not None:
                            self._close = (pos, time.monotonic(), False)
                        self.close_ups += 1
            if now >= next_look:
                n = inner.frames
                seen = inner.fruit(t)
                if inner.frames > n:
                    next_look = now + 1.0 / a.scene_hz
                    with self._cv:
                        if gen == self._generation:
                            self._seen, self._look_t = seen, t
                        self.looks += 1
            self.cpu_s += time.thread_time() - cpu0
            with self._cv:
                if self._closed:
                    return
                if self._near is not None and time.monotonic() - self._near[1] > self._close_window_s:
                    self._near = None  # the approach is over (or cancelled): no close-ups until asked again
                wake = next_look if self._near is None else min(next_look, next_close)
                # (a look the loop's clock was not yet due for is tried again a little later)
                self._cv.wait(max(min(wake - time.monotonic(), 1.0 / a.scene_hz), 0.01))

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)


def live_assist(loop: ControlLoop, fruit: LiveFruit | None = None) -> LiveFruit:
    """The picking assist on a live session's loop, its fruit from a LiveFruit (the caller gives it the
    robot's cameras with `use`); returns that LiveFruit."""
    from palmpick.assist import attach

    fruit = fruit if fruit is not None else LiveFruit(loop.cfg)
    attach(loop, fruit)
    return fruit
