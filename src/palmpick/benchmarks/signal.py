"""Issue 4's evaluation: the filter figures beside the paper's LWLR and a plain One Euro, and the trigger's
detection rate, false picks per minute and latency, on generated data and on the real Leap recordings.

Filters are measured on reach_path() data (palmpick.signal.paths: minimum-jerk reaches and rests with the
paper's noise level) against the noise-free path; the trigger on tap_operator sessions (labelled double taps
and distractors), on every real recording in ../shared/data/leap (none holds a double tap: any pick is
false), and on real double taps spliced from finger-tap-54fps's two real taps.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from palmpick.benchmarks.tap_operator import session
from palmpick.config import RobotConfig
from palmpick.signal.chain import FilterChain, FilterConfig, LWLRConfig, OneEuroConfig
from palmpick.signal.metrics import figures
from palmpick.signal.paths import reach_path
from palmpick.signal.trigger import PickTrigger

DEFAULT_LEAP_DATA = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "leap"


def leap_data() -> Path:
    return Path(os.environ.get("PALMPICK_LEAP_DATA", DEFAULT_LEAP_DATA)).resolve()


def filter_variants(cfg: FilterConfig) -> dict[str, FilterConfig]:
    return {
        "palmpick (spikes + One Euro + dead zone)": cfg,
        "paper: dead zone + centred LWLR (11)": cfg.with_stages("deadzone", "lwlr"),
        "paper LWLR alone (centred, 11)": cfg.with_stages("lwlr"),
        "causal LWLR (11)": FilterConfig(
            stages=("lwlr",), lwlr=LWLRConfig(window=11, tau_s=0.03, centred=False)
        ),
        "plain One Euro (Casiez defaults 1 Hz, beta 0)": FilterConfig(
            stages=("one_euro",), one_euro=OneEuroConfig(1.0, 0.0, 1.0)
        ),
        "One Euro as tuned, alone": cfg.with_stages("one_euro"),
    }


def filter_figures(cfg: FilterConfig, seeds: int = 5, fps: float = 110.0) -> dict[str, dict[str, float]]:
    paths = [reach_path(seed, fps=fps) for seed in range(seeds)]
    out = {}
    for name, vcfg in filter_variants(cfg).items():
        figs = [figures(p, FilterChain(vcfg).run(p.t_us, p.measured)) for p in paths]
        out[name] = {
            k: round(float(np.mean([getattr(f, k) for f in figs])), 2)
            for k in ("rest_mm_per_s", "lag_ms", "settle_error_mm", "reach_rms_mm")
        }
    return out


def operator_path(seed: int, noise: str = "paper", rate_hz: float = 110.0):
    """A LabelledPath from the hand engineer's SyntheticOperator: 10 reaches (with corrective sub-movements)
    and dwells, its measured palm against its noise-free truth."""
    from palmpick.hand.sources.synthetic.operator import SyntheticOperator
    from palmpick.signal.paths import LabelledPath

    op = SyntheticOperator(seed=seed, noise=noise, rate_hz=rate_hz)
    rng = np.random.default_rng(1000 + seed)
    frames = list(op.dwell(1.5))
    for _ in range(10):
        target = (rng.uniform(-90, 90), rng.uniform(130, 270), rng.uniform(-55, 55))
        frames += list(op.reach(target))
        frames += list(op.dwell(rng.uniform(1.0, 2.0)))
    t = np.array([x.timestamp_us for x in op.truth], dtype=np.int64)
    truth = np.array([x.palm_mm for x in op.truth], dtype=float)
    reaching = np.array([x.phase == "reach" for x in op.truth])
    measured = np.array([f.hands[0].palm_position for f in frames], dtype=float)
    age = np.full(len(t), np.inf)
    last = None
    for i in range(len(t)):
        if reaching[i]:
            age[i], last = 0.0, t[i]
        elif last is not None:
            age[i] = (t[i] - last) * 1e-6
    return LabelledPath(t_us=t, truth=truth, measured=measured, reaching=reaching, rest_age_s=age)


def operator_filter_figures(cfg: FilterConfig, seeds: int = 3) -> dict[str, Any]:
    try:
        import palmpick.hand.sources.synthetic.operator  # noqa: F401
    except ImportError as exc:
        return {"error": f"no synthetic operator: {exc}"}
    out: dict[str, Any] = {}
    for noise in ("paper", "recorded"):
        paths = [operator_path(seed, noise) for seed in range(seeds)]
        out[noise] = {}
        for name, vcfg in filter_variants(cfg).items():
            figs = [figures(p, FilterChain(vcfg).run(p.t_us, p.measured)) for p in paths]
            out[noise][name] = {
                k: round(float(np.mean([getattr(f, k) for f in figs])), 2)
                for k in ("rest_mm_per_s", "lag_ms", "settle_error_mm", "reach_rms_mm")
            }
    return out


def operator_trigger(config: RobotConfig, sessions: int = 20) -> dict[str, Any]:
    """Double taps by the SyntheticOperator (tap(2, interval 0.15-0.38 s), index or middle) after reaches."""
    try:
        from palmpick.hand.sources.synthetic.operator import SyntheticOperator
    except ImportError as exc:
        return {"error": f"no synthetic operator: {exc}"}
    labelled = detected = false = 0
    latencies: list[float] = []
    minutes = 0.0
    for seed in range(sessions):
        for noise in ("paper", "recorded"):
            op = SyntheticOperator(seed=seed, noise=noise, rate_hz=110.0 if seed % 2 == 0 else 54.0)
            rng = np.random.default_rng(seed)
            frames = list(op.dwell(1.0))
            lows = []
            for _ in range(8):
                frames += list(op.reach((rng.uniform(-90, 90), rng.uniform(130, 270), rng.uniform(-55, 55))))
                frames += list(op.dwell(rng.uniform(0.3, 0.8)))
                n0 = len(op.taps)
                frames += list(op.tap(2, rng.uniform(0.15, 0.38), str(rng.choice(["index", "middle"]))))
                lows.append(op.taps[n0 + 1].lowest_us)
                frames += list(op.dwell(1.3))
            minutes += (frames[-1].timestamp_us - frames[0].timestamp_us) / 60e6
            _, picks = _run_trigger(frames, config.trigger)
            matched: set[int] = set()
            for low in lows:
                labelled += 1
                hit = [p for p in picks if low - 50_000 <= p.timestamp_us <= low + 300_000]
                if hit:
                    detected += 1
                    matched.add(id(hit[0]))
                    latencies.append((hit[0].timestamp_us - low) / 1e3)
            false += sum(1 for p in picks if id(p) not in matched)
    return _trigger_summary(labelled, detected, false, minutes, latencies)


def real_hover(cfg: FilterConfig) -> dict[str, Any]:
    """Path length per second on the real recordings' still stretches (no truth there: the hand's own drift
    is in every figure): jaanga leapmotion-01 2-4 s (a hovering hand), finger-tap-54fps and pinch-57fps."""
    from palmpick.hand.sources.replay import read_recording
    from palmpick.signal.metrics import rest_path_per_s
    from palmpick.signal.series import filter_series, palm_series

    root = leap_data()
    spans = {
        "jaanga-gestification/leapmotion-01.json": (2.0, 4.0),
        "leapjs-playback/decoded/pinch-57fps.json": (0.0, 10.0),
        "leapjs-plugins/decoded/finger-tap-54fps.json": (0.0, 10.0),
    }
    out: dict[str, Any] = {}
    for rel, (a, b) in spans.items():
        path = root / rel
        if not path.is_file():
            return {"error": f"missing {path}"}
        t, palm = palm_series(read_recording(path))
        rel_s = (t - t[0]) * 1e-6
        mask = (rel_s >= a) & (rel_s <= b) & np.all(np.isfinite(palm), axis=1)
        row = {"raw": round(rest_path_per_s(t, palm, mask), 2)}
        for name, vcfg in filter_variants(cfg).items():
            row[name] = round(rest_path_per_s(t, filter_series(t, palm, vcfg), mask), 2)
        out[Path(rel).stem] = row
    return out


def _trigger_summary(labelled, detected, false, minutes, latencies) -> dict[str, Any]:
    return {
        "double_taps": labelled,
        "detected": detected,
        "detection_rate": round(detected / labelled, 4) if labelled else None,
        "false_picks": false,
        "minutes": round(minutes, 2),
        "false_picks_per_min": round(false / minutes, 3) if minutes else None,
        "latency_ms_median": round(float(np.median(latencies)), 1) if latencies else None,
        "latency_ms_p95": round(float(np.percentile(latencies, 95)), 1) if latencies else None,
    }


def _run_trigger(frames, cfg) -> tuple[list, list]:
    trig = PickTrigger(cfg)
    taps, picks = [], []
    for f in frames:
        t, p = trig.update(f)
        taps += t
        if p is not None:
            picks.append(p)
    return taps, picks


def synthetic_trigger(config: RobotConfig, sessions: int = 20, trials: int = 10) -> dict[str, Any]:
    labelled = detected = false = 0
    latencies: list[float] = []
    minutes = 0.0
    for seed in range(sessions):
        s = session(seed, trials)
        minutes += s.duration_s / 60
        _, picks = _run_trigger(s.frames, config.trigger)
        matched: set[int] = set()
        for _first, second in s.double_taps:
            labelled += 1
            hit = [p for p in picks if second - 50_000 <= p.timestamp_us <= second + 300_000]
            if hit:
                detected += 1
                matched.add(id(hit[0]))
                latencies.append((hit[0].timestamp_us - second) / 1e3)
        false += sum(1 for p in picks if id(p) not in matched)
    return _trigger_summary(labelled, detected, false, minutes, latencies)


def real_trigger(config: RobotConfig) -> dict[str, Any]:
    from palmpick.hand.sources.replay import read_recording
    from palmpick.signal.splice import splice_double_tap

    root = leap_data()
    if not root.is_dir():
        return {"error": f"no recordings at {root} (set PALMPICK_LEAP_DATA)"}
    files = sorted([*root.glob("*/decoded/*.json"), *root.glob("jaanga-gestification/*.json")])
    per_file = {}
    minutes = 0.0
    false = leap_keytaps = 0
    for path in files:
        frames = list(read_recording(path))
        dur = (frames[-1].timestamp_us - frames[0].timestamp_us) / 60e6
        minutes += dur
        taps, picks = _run_trigger(frames, config.trigger)
        keytaps = {g.get("id") for f in frames for g in f.gestures if g.get("type") == "keyTap"}
        leap_keytaps += len(keytaps)
        false += len(picks)
        per_file[path.stem] = {"taps": len(taps), "picks": len(picks), "leap_keytaps": len(keytaps)}
    tap_file = root / "leapjs-plugins/decoded/finger-tap-54fps.json"
    frames = list(read_recording(tap_file))
    spliced = {}
    for gap in (0.2, 0.3, 0.4):
        sp, _, low2 = splice_double_tap(frames, gap)
        _, picks = _run_trigger(sp, config.trigger)
        spliced[f"{gap:.1f}s"] = {
            "picks": len(picks),
            "latency_ms": round((picks[0].timestamp_us - low2) / 1e3, 1) if picks else None,
        }
    return {
        "recordings": len(files),
        "minutes": round(minutes, 3),
        "false_picks": false,
        "false_picks_per_min": round(false / minutes, 3),
        "leap_false_keytaps": leap_keytaps,
        "finger_tap_54fps_taps": per_file.get("finger-tap-54fps", {}).get("taps"),
        "spliced_double_tap": spliced,
        "per_file": per_file,
    }


def host_cost(config: RobotConfig) -> dict[str, Any]:
    """Per-frame host time of the replay pipeline's stages (filter, mapping, IK, taps) on generated frames."""
    from palmpick.pipeline import Pipeline

    s = session(3, trials=6, fps=110.0)
    pipe = Pipeline(config=config)
    for f in s.frames[:50]:
        pipe.step(f)  # compile and warm up
    times, cpu = [], []
    for f in s.frames[50:]:
        t, c = time.perf_counter_ns(), time.thread_time_ns()
        pipe.step(f)
        cpu.append((time.thread_time_ns() - c) / 1e3)
        times.append((time.perf_counter_ns() - t) / 1e3)
    return {
        "frames": len(times),
        "p50_us": round(float(np.median(times)), 1),
        "p90_us": round(float(np.percentile(times, 90)), 1),
        "p99_us": round(float(np.percentile(times, 99)), 1),
        # this thread's CPU time: the wall-clock tail above is the shared machine preempting the process
        "cpu_p50_us": round(float(np.median(cpu)), 1),
        "cpu_p99_us": round(float(np.percentile(cpu, 99)), 1),
        "cpu_max_us": round(float(np.max(cpu)), 1),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def run(config: RobotConfig, quick: bool = False) -> dict[str, Any]:
    return {
        "filter_110fps": filter_figures(config.filter, seeds=2 if quick else 5, fps=110.0),
        "filter_57fps": filter_figures(config.filter, seeds=2 if quick else 5, fps=57.5),
        "filter_operator": operator_filter_figures(config.filter, seeds=1 if quick else 3),
        "filter_real_still": real_hover(config.filter),
        "trigger_synthetic": synthetic_trigger(config, sessions=4 if quick else 20),
        "trigger_operator": operator_trigger(config, sessions=3 if quick else 20),
        "trigger_real": real_trigger(config),
        "host_per_frame": host_cost(config),
    }


def from_cli(config: RobotConfig, args) -> dict[str, Any]:
    return run(config, quick=getattr(args, "quick", False))
