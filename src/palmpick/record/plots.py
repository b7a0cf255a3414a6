"""The plots a reader of a session wants: the palm path raw vs filtered (as the paper's Fig. 8), the
joint angles over time (commanded and measured), and the targeting time of each pick (Table 4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from palmpick.record.mcap_reader import Session
from palmpick.record.table4 import PAPER_AVERAGES, Table4

GAP_S = 0.5  # a topic silent this long (the loop publishes no palm during a pick): the line breaks


def _series(session: Session, topic: str, key: str, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(t_us, values) of one topic's vector field; NaN rows where it went silent, so no line is drawn
    across a gap. Events stamped 0 (operator requests, bound to no frame) are left out."""
    t: list[float] = []
    v: list[list[float]] = []
    for ev in session.topic(topic):
        value = ev.payload.get(key)
        if ev.timestamp_us <= 0:
            continue
        if isinstance(value, list | tuple) and len(value) == width and all(x is not None for x in value):
            if t and ev.timestamp_us - t[-1] > GAP_S * 1e6:
                t.append(t[-1] + 1.0)
                v.append([float("nan")] * width)
            t.append(float(ev.timestamp_us))
            v.append([float(x) for x in value])
    return np.asarray(t, dtype=float), np.asarray(v, dtype=float).reshape(-1, width)


def _merged(*series: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    t = np.concatenate([a for a, _ in series])
    v = np.concatenate([b for _, b in series])
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _t0(session: Session) -> int:
    return min((e.timestamp_us for e in session.events if e.timestamp_us > 0), default=0)


def plot_session(session: Session, table: Table4, out_dir: str | Path) -> list[Path]:
    """Write palm.png, joints.png and targeting.png into out_dir; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = _t0(session)
    written: list[Path] = []

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    tr, raw = _series(session, "hand/raw", "palm", 3)
    tf, filt = _series(session, "hand/filtered", "palm", 3)
    for i, (ax, name) in enumerate(zip(axes, "xyz", strict=True)):
        if len(raw):
            ax.plot((tr - t0) / 1e6, raw[:, i], ".", ms=2, color="0.6", label="raw")
        if len(filt):
            ax.plot((tf - t0) / 1e6, filt[:, i], "-", lw=1.2, color="C0", label="filtered")
        ax.set_ylabel(f"palm {name} (mm)")
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time (s, device clock)")
    axes[0].set_title("Palm path: raw vs filtered (cf. Fig. 8)")
    fig.tight_layout()
    written.append(out / "palm.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4.5))
    tc, cmd = _series(session, "joints/command", "joints_deg", 4)
    # measured: the robot's state reports and the joints each acknowledgement carries, in time order
    ts, st = _merged(
        _series(session, "joints/state", "joints_deg", 4), _series(session, "joints/ack", "joints_deg", 4)
    )
    for j in range(4):
        if len(cmd):
            ax.plot((tc - t0) / 1e6, cmd[:, j], "--", lw=0.9, color=f"C{j}", label=f"theta{j + 1} command")
        if len(st):
            ax.plot((ts - t0) / 1e6, st[:, j], "-", lw=1.3, color=f"C{j}", label=f"theta{j + 1} state")
    for r in table.rows:
        ax.axvline((r.trigger_us - t0) / 1e6, color="k", lw=0.6, alpha=0.4)
    ax.set_xlabel("time (s, device clock); vertical lines: pick triggers")
    ax.set_ylabel("D-H angle (deg)")
    ax.set_title("Joint angles")
    ax.legend(ncol=4, fontsize=7, loc="upper right")
    fig.tight_layout()
    written.append(out / "joints.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    rows = [r for r in table.rows if r.targeting_s is not None]
    ax.bar(
        [r.no for r in rows],
        [r.targeting_s or 0.0 for r in rows],  # all set: the rows without one are left out above
        color=["C2" if r.picked else "C3" for r in rows],
    )
    ax.axhline(PAPER_AVERAGES["targeting_s"], color="k", ls="--", lw=1, label="paper average 8.3 s")
    if (mean_s := table.averages.get("targeting_s")) is not None:
        ax.axhline(mean_s, color="C0", lw=1, label="this session's average")
    ax.set_xlabel("pick no.")
    ax.set_ylabel("targeting time (s)")
    ax.set_title("Targeting time per pick (Table 4); red: not picked")
    ax.legend()
    fig.tight_layout()
    written.append(out / "targeting.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    return written
