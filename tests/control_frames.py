"""Frames for the control tests: a right palm at given Leap positions, fingers that can double-tap."""

from __future__ import annotations

import math

import numpy as np

from palmpick.hand.frame import Finger, Hand, HandFrame, InteractionBox
from palmpick.mapping import MappingConfig
from tests.signal_frames import REST_TIPS, dip_profile

BOX = InteractionBox(center=(0.0, 200.0, 0.0), size=(235.247, 235.247, 147.751))
FPS = 110.0


def palm_for_target(target_m, cfg: MappingConfig | None = None) -> tuple[float, float, float]:
    """Inverse of eq. (28) (normalised form) for the configured box: where the palm must be for target_m."""
    cfg = cfg or MappingConfig()
    x, y, z = target_m
    theta = math.degrees(math.atan2(y, x))
    r = math.hypot(x, y)
    c = np.asarray(cfg.box_center_mm)
    half = np.asarray(cfg.box_size_mm) / 2
    lo, hi = c - half, c + half
    u0 = 1.0 - (cfg.theta_end_deg - theta) / (cfg.theta_end_deg - cfg.theta_start_deg)
    u2 = (cfg.r_far_m - r) / (cfg.r_far_m - cfg.r_near_m)
    u1 = 1.0 - (cfg.z_top_m - z) / (cfg.z_top_m - cfg.z_bottom_m)
    u = np.array([u0, u1, u2])
    return tuple(float(v) for v in lo + u * (hi - lo))


_RNG = np.random.default_rng(5)


def frame(
    t_us: int,
    palm,
    dip_mm: float = 0.0,
    confidence: float = 1.0,
    box=BOX,
    fid: int = 0,
    noise_mm: float = 0.2,
    grab: float = 0.0,
) -> HandFrame:
    """A right palm-down hand; the index finger dips dip_mm toward the palm; Leap-like noise on the tips."""
    palm = np.asarray(palm, dtype=float)
    fingers = tuple(
        Finger(
            type=ft,
            id=10 + ft,
            tip_position=tuple(
                palm
                + np.asarray(rel)
                + np.array([0.0, -(dip_mm if ft == 1 else 0.0), 0.0])
                + _RNG.normal(0.0, noise_mm, 3)
            ),
            tip_velocity=None,
            direction=None,
            extended=True,
        )
        for ft, rel in REST_TIPS.items()
    )
    hand = Hand(
        id=1,
        side="right",
        confidence=confidence,
        palm_position=tuple(float(v) for v in palm),
        palm_velocity=(0.0, 0.0, 0.0),
        palm_normal=(0.0, -1.0, 0.0),
        direction=(0.0, 0.0, -1.0),
        grab_strength=grab,
        pinch_strength=0.0,
        fingers=fingers,
    )
    return HandFrame(timestamp_us=t_us, frame_id=fid, hands=(hand,), interaction_box=box)


def no_hand(t_us: int, fid: int = 0) -> HandFrame:
    return HandFrame(timestamp_us=t_us, frame_id=fid, hands=(), interaction_box=BOX)


def double_tap_dip(t: float, t_first_low: float, depth: float = 30.0, gap_s: float = 0.22) -> float:
    """Index-finger dip (mm) at time t for a double tap whose first lowest point is at t_first_low."""
    return dip_profile(t, t_first_low, depth, 0.1, 0.1) + dip_profile(t, t_first_low + gap_s, depth, 0.1, 0.1)
