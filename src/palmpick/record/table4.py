"""The paper's Table 4 for one recorded session: per pick, the manipulator's response time, the
double-tap duration and the targeting time, and their averages.

Definitions (docs/architecture.md, "What the commands print"; `demo --json` per_fruit, paper section 3):
- response_ms: command sent -> acknowledgement received (the paper's "response time of manipulator":
  host receive, process, send, lower computer's processing), averaged over the acks of that fruit's
  targeting window: a "c" line on serial/tx to its "A <seq>" reply on serial/rx (host clock, the
  recorder's log time), or the robot's own Ack.response_s on joints/ack (control/loop.py), or a
  response_ms / response_s in joints/command or joints/state.
- double_tap_ms: the first tap's onset -> the pick trigger ("response time of double-click command"), as
  the trigger event reports it (tap events carry no onset).
- targeting_s: ready reached (or the previous pick's end) -> the pick trigger ("time consumption of
  manipulator movement"), from the events' device timestamps.
targeting_s and response_ms are computed here from the recorded events, not copied from the loop's
summary, so a session's report is a check on the loop's own figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from palmpick.record.mcap_reader import Event, Session

# Table 4's printed averages (20 citrus fruit, first test group).
PAPER_AVERAGES = {"response_ms": 74.4, "double_tap_ms": 332.0, "targeting_s": 8.3}


@dataclass(frozen=True)
class PickRow:
    no: int
    trigger_us: int
    response_ms: float | None
    double_tap_ms: float | None
    targeting_s: float | None
    picked: bool | None  # None: the session ended before the pick reported its result
    acks: int
    empty: bool = False  # the sequence ran to its end but the gripper held no fruit (where the robot knows)
    refusal: str | None = None  # the safety layer refused the trigger (no pick sequence ran)


@dataclass(frozen=True)
class Table4:
    rows: tuple[PickRow, ...]
    averages: dict[str, float | None] = field(default_factory=dict)
    picks_done: int = 0
    picks_aborted: int = 0
    picks_refused: int = 0
    picks_empty: int = 0  # sequences done with an empty gripper: not picked (counted apart, not as done)
    session_s: float | None = None
    complete_file: bool = True
    # the tracker as the tap detector saw it ("hand/raw" events, PickTrigger.tracker_stats): its median frame
    # rate, and the hand frames and fingertip samples its outlier stage rejected (None: not recorded)
    tracker_hz: float | None = None
    rejected: int | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "picks": [
                {
                    "no": r.no,
                    "trigger_us": r.trigger_us,
                    "response_ms": r.response_ms,
                    "double_tap_ms": r.double_tap_ms,
                    "targeting_s": r.targeting_s,
                    "picked": r.picked,
                    "acks": r.acks,
                    "refusal": r.refusal,
                    "empty": r.empty,
                }
                for r in self.rows
            ],
            "averages": self.averages,
            "paper_averages": PAPER_AVERAGES,
            "picks_done": self.picks_done,
            "picks_aborted": self.picks_aborted,
            "picks_refused": self.picks_refused,
            "picks_empty": self.picks_empty,
            "session_s": self.session_s,
            "complete_file": self.complete_file,
            "tracker_hz": self.tracker_hz,
            "rejected": self.rejected,
        }


def _is_trigger(ev: Event) -> bool:
    p = ev.payload
    return "trigger" in p or p.get("phase") == "trigger"


def _starts_targeting(ev: Event) -> bool:
    """Ready reached: control/loop.py marks it with tracking = true once the arm is at the ready pose;
    a loop that does not say so starts targeting at the mode change itself."""
    p = ev.payload
    if p.get("mode") != "ready":
        return False
    return p["tracking"] is True if "tracking" in p else True


def _result(ev: Event) -> str | None:
    p = ev.payload
    r = p.get("result")
    if r is None and p.get("phase") in ("done", "aborted"):
        r = p["phase"]
    return r if isinstance(r, str) else None


def _response_ms(payload: dict[str, Any]) -> float | None:
    if isinstance(payload.get("response_ms"), int | float):
        return float(payload["response_ms"])
    if isinstance(payload.get("response_s"), int | float):
        return 1000.0 * float(payload["response_s"])
    return None


def _link_seq(line: str) -> str:
    """'c 3661 0 0 -50 0 6000*E9E8' -> '3661' (docs/protocol.md: letter, sequence, fields, '*' CRC)."""
    parts = line.split("*")[0].split()
    return parts[1] if len(parts) > 1 else ""


def _mean(values: list[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else None


def _double_tap_ms(ev: Event, tap_onsets: list[int]) -> float | None:
    trig = ev.payload.get("trigger")
    if isinstance(trig, dict) and isinstance(trig.get("gesture_ms"), int | float):
        # signal/trigger.py's figure: the first tap's onset (which tap events do not carry) -> decision
        return float(trig["gesture_ms"])
    first = ev.payload.get("first_tap_onset_us")
    if isinstance(first, int):
        return (ev.timestamp_us - first) / 1000.0
    if len(tap_onsets) >= 2:  # the double tap = the last two taps before the trigger
        return (ev.timestamp_us - tap_onsets[-2]) / 1000.0
    return None


def table4(session: Session) -> Table4:
    rows: list[PickRow] = []
    window_start: int | None = None
    tap_onsets: list[int] = []
    acks: list[float] = []
    pending: dict[str, Any] | None = None  # a triggered pick waiting for its result
    done = aborted = refused = n_empty = 0
    sent_at: dict[str, int] = {}
    for ev in session.events:
        if ev.topic == "mode":
            if _starts_targeting(ev) and pending is None:
                window_start, tap_onsets, acks = ev.timestamp_us, [], []
        elif ev.topic == "tap":
            tap_onsets.append(int(ev.payload.get("onset_us", ev.timestamp_us)))
        elif ev.topic in ("joints/ack", "joints/command", "joints/state"):
            r = _response_ms(ev.payload)
            if r is not None and pending is None:
                acks.append(r)
        elif ev.topic in ("serial/tx", "serial/rx"):
            # the lower computer's link: a "c" (motion) line sent -> its "A <seq>" reply, on the host's clock
            line = str(ev.payload.get("line", ""))
            seq = _link_seq(line)
            if ev.topic == "serial/tx" and line.startswith("c "):
                sent_at[seq] = ev.log_time_ns
            elif ev.topic == "serial/rx" and line.startswith("A ") and seq in sent_at:
                t_sent = sent_at.pop(seq)
                if pending is None:
                    acks.append((ev.log_time_ns - t_sent) / 1e6)
        elif ev.topic == "pick":
            result = _result(ev)
            if result is None and _is_trigger(ev):
                row: dict[str, Any] = {
                    "trigger_us": ev.timestamp_us,
                    "double_tap_ms": _double_tap_ms(ev, tap_onsets),
                    "targeting_s": (ev.timestamp_us - window_start) / 1e6
                    if window_start is not None
                    else None,
                    "response_ms": _mean(acks),
                    "acks": len(acks),
                }
                if ev.payload.get("accepted") is False:
                    # refused by the safety layer: no sequence runs and targeting goes on (as in the loop)
                    rows.append(
                        PickRow(no=len(rows) + 1, picked=False, refusal=ev.payload.get("reason"), **row)
                    )
                    refused += 1
                else:
                    pending = row
            elif result is not None and pending is not None:
                # a fruit is picked when the sequence finished holding it; a robot that cannot tell
                # (fruit_held None: the real arm has no sensor for it) is taken at its word
                empty = result == "done" and ev.payload.get("fruit_held") is False
                picked = result == "done" and not empty
                done += picked
                aborted += result != "done"
                n_empty += empty
                rows.append(PickRow(no=len(rows) + 1, picked=picked, empty=empty, **pending))
                pending = None
                # the next fruit's targeting starts at this pick's end (docs/architecture.md: targeting_s)
                window_start, tap_onsets, acks = ev.timestamp_us, [], []
    if pending is not None:
        rows.append(PickRow(no=len(rows) + 1, picked=None, **pending))
    averages = {
        key: _mean([getattr(r, key) for r in rows if getattr(r, key) is not None])
        for key in ("response_ms", "double_tap_ms", "targeting_s")
    }
    # control/loop.py stamps operator requests (mode changes, settings) 0: they belong to no frame
    stamps = [e.timestamp_us for e in session.events if e.timestamp_us > 0]
    span = (max(stamps) - min(stamps)) / 1e6 if stamps else None
    hz = sorted(
        float(e.payload["tracker_hz"])
        for e in session.events
        if e.topic == "hand/raw"
        and isinstance(e.payload.get("tracker_hz"), int | float)
        and e.payload["tracker_hz"] > 0
    )
    # the count is cumulative per detector; a new detector (the gesture changed) starts again: add the drops
    rejected: int | None = None
    last = 0
    for e in session.events:
        n = e.payload.get("rejected") if e.topic == "hand/raw" else None
        if isinstance(n, int):
            rejected = (rejected or 0) + (n - last if n >= last else n)
            last = n
    return Table4(
        tuple(rows),
        averages,
        done,
        aborted,
        refused,
        n_empty,
        span,
        session.complete,
        tracker_hz=hz[len(hz) // 2] if hz else None,
        rejected=rejected,
    )


def format_table(t: Table4) -> str:
    """Table 4 as text, with the paper's averages beside the session's."""

    def f(v: float | None, fmt: str) -> str:
        return format(v, fmt) if v is not None else "-"

    lines = [
        "Table 4 (this session): response time of the manipulator, double-tap command, targeting",
        f"{'No.':>4}  {'response (ms)':>13}  {'double tap (ms)':>15}  {'targeting (s)':>13}  picked",
    ]
    for r in t.rows:
        picked = "empty" if r.empty else {True: "yes", False: "no", None: "?"}[r.picked]
        lines.append(
            f"{r.no:>4}  {f(r.response_ms, '.1f'):>13}  {f(r.double_tap_ms, '.0f'):>15}  "
            f"{f(r.targeting_s, '.1f'):>13}  {picked}"
        )
    a = t.averages
    lines.append(
        f"{'avg':>4}  {f(a.get('response_ms'), '.1f'):>13}  {f(a.get('double_tap_ms'), '.0f'):>15}  "
        f"{f(a.get('targeting_s'), '.1f'):>13}"
    )
    p = PAPER_AVERAGES
    lines.append(
        f"{'paper':>5} {p['response_ms']:>13.1f}  {p['double_tap_ms']:>15.0f}  {p['targeting_s']:>13.1f}"
    )
    lines.append(
        f"picks: {len(t.rows)} triggered, {t.picks_done} done, {t.picks_aborted} aborted, "
        f"{t.picks_refused} refused, {t.picks_empty} done empty; "
        f"session {f(t.session_s, '.1f')} s{'' if t.complete_file else ' (file cut short: crash or kill)'}"
    )
    if t.tracker_hz is not None or t.rejected is not None:
        lines.append(
            f"tracker: {f(t.tracker_hz, '.0f')} fps (median); outlier frames and fingertip samples rejected by "
            f"the tap detector: {t.rejected if t.rejected is not None else '-'}"
        )
    return "\n".join(lines)
