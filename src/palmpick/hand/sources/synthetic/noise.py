"""What a still hand looks like to a Leap: postural sway, physiological tremor and sensor noise.

The shared recordings show it (../shared/data/leap, palm at rest, linear trend removed): per-axis std
1-5 mm, but frame-to-frame steps of only 0.1-0.5 mm, and an autocorrelation of 0.85-0.95 at 50 ms: a slow
wander, not white noise. So the model is, per axis,
- sway: an Ornstein-Uhlenbeck process with time constant tau (AR(1) per frame), std `sway_mm`, passed
  through a first-order low-pass of `smooth_s` (a hand has mass: its wander is smooth from frame to
  frame, which a bare OU process is not);
- tremor: physiological tremor, a 8-12 Hz oscillation of `tremor_mm` amplitude (slowly varying phase);
- sensor: white noise of std `sensor_mm`.

Profiles:
- "recorded": over a 2 s dwell (trend removed) the palm's std is ~1.5/3.0/1.4 mm in x/y/z, frame steps
  0.2-0.3 mm, autocorrelation 0.87 at 50 ms: inside what the recordings show (jaanga leapmotion-01
  1.9/1.7/0.7 mm, finger-tap-54fps 1.1/3.8/1.3, Waiting-110fps 1.5/5.7/2.5; steps 0.1-0.5 mm; 0.84-0.95).
- "paper": sized to Table 3: the average fluctuation range of a still palm is 2.0 mm (X) x 1.9 mm (Y) x
  1.4 mm (Z). The paper does not say over how long; palmpick reads it as the range over a 1 s dwell, and the
  sway std here makes the expected 1 s range match (tests/test_hand_synthetic.py measures it).
- "none": the noise-free truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NoiseProfile:
    sway_mm: tuple[float, float, float]
    sway_tau_s: float
    tremor_mm: float
    tremor_hz: float
    sensor_mm: float
    smooth_s: float = 0.06
    velocity_mm_s: float = 5.0  # white noise on the reported palm velocity
    tilt_rad: float = 0.01  # jitter of the reported palm direction and normal


PROFILES: dict[str, NoiseProfile] = {
    "recorded": NoiseProfile((3.35, 6.5, 3.1), 0.8, 0.1, 9.5, 0.08),
    # Calibrated by simulation (300 seeds): these give a mean 1 s range of ~2.0/1.9/1.4 mm (Table 3).
    "paper": NoiseProfile((0.90, 0.80, 0.535), 0.4, 0.1, 9.5, 0.1),
    "none": NoiseProfile((0.0, 0.0, 0.0), 0.4, 0.0, 9.5, 0.0, velocity_mm_s=0.0, tilt_rad=0.0),
}


class HandNoise:
    """Draws the noise of successive frames; one per synthetic hand, from the operator's seeded rng."""

    def __init__(self, profile: NoiseProfile, rng: np.random.Generator, rate_hz: float) -> None:
        self.p = profile
        self.rng = rng
        self.dt = 1.0 / rate_hz
        self.a = float(np.exp(-self.dt / profile.sway_tau_s))  # AR(1) coefficient of the OU process
        sway = np.asarray(profile.sway_mm, dtype=float)
        self._sway_std = sway
        self.sway = rng.normal(0.0, 1.0, 3) * sway  # start in the stationary distribution
        self.smooth = self.sway.copy()
        self.b = float(1.0 - np.exp(-self.dt / profile.smooth_s))
        self.phase = rng.uniform(0, 2 * np.pi, 3)
        self.tremor_hz = profile.tremor_hz * rng.uniform(0.9, 1.1)

    def step(self) -> np.ndarray:
        """The offset (mm) of the measured palm from the true one at the next frame."""
        innov = np.sqrt(1.0 - self.a**2) * self._sway_std
        self.sway = self.a * self.sway + self.rng.normal(0.0, 1.0, 3) * innov
        self.smooth = self.smooth + self.b * (self.sway - self.smooth)
        self.phase = self.phase + 2 * np.pi * self.tremor_hz * self.dt + self.rng.normal(0.0, 0.05, 3)
        tremor = self.p.tremor_mm * np.sin(self.phase)
        return self.smooth + tremor + self.rng.normal(0.0, self.p.sensor_mm, 3)
