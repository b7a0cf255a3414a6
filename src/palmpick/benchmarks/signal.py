"""`palmpick bench signal`: the filter figures beside the paper's LWLR and a plain One Euro, and the
trigger's detection rate, false picks and latency, per scenario, on generated data and on the real Leap
recordings.

Filters are measured on reach_path() data (palmpick.signal.paths: minimum-jerk reaches and rests with the
paper's noise level) against the noise-free path, at the Leap's frame rates, clean and with the tracker's
artifacts (single-frame jumps of the palm, timestamp jitter and dropped frames); and on the
SyntheticOperator's two noise profiles, against its planned path plus its postural sway (operator_path). The trigger is scored on tap_operator sessions whose human numbers come
from benchmarks/operator_ranges.py (never from the detector's config), at 60, 90, 115 and 200 fps, clean and
with each artifact of benchmarks/tracker_artifacts.py; on every real recording in ../shared/data/leap (none
holds a double tap: any pick is false); and on the real double tap spliced from finger-tap-54fps's two real
taps, clean and with each artifact injected. Every scenario is scored against the same goals (GOALS).

Every peer row says how it is configured; the tuned rows' numbers come from bench/tune_signal.py, which
tunes on TUNE_SEEDS and is scored here on the evaluation's own seeds (never the same paths).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from palmpick.benchmarks.operator_ranges import RANGES
from palmpick.benchmarks.tap_operator import session
from palmpick.benchmarks.tracker_artifacts import ARTIFACTS
from palmpick.config import RobotConfig
from palmpick.signal.chain import FilterChain, FilterConfig, LWLRConfig, OneEuroConfig
from palmpick.signal.metrics import figures
from palmpick.signal.paths import LabelledPath, reach_path
from palmpick.signal.trigger import PickTrigger

# the goals every trigger scenario and the filter figures are held to
GOALS = {
    "detection_rate_min": 0.99,
    "false_picks_real": 0,
    "false_per_100_distractors_max": 1.0,
    "latency_ms_median_max": 60.0,
    "filter_rest_mm_per_s_max": 2.0,
    "filter_lag_ms_max": 10.0,
    "filter_settle_p95_mm_max": 1.0,
}
FIGURE_KEYS = ("rest_mm_per_s", "lag_ms", "settle_error_mm", "settle_p95_mm", "reach_rms_mm")
EVAL_SEEDS = tuple(range(5))  # the evaluation's paths; bench/tune_signal.py tunes on TUNE_SEEDS
TUNE_SEEDS = tuple(range(100, 105))
# a pick belongs to a double tap when it comes at most 50 ms before its second lowest point (a pick on a
# deep tap's way up may come a frame early of the labelled low) and at most 300 ms after
MATCH_BEFORE_US, MATCH_AFTER_US = 50_000, 300_000
# bench/tune_signal.py's choice for the paper's centred LWLR (48 candidates over window x tau, TUNE_SEEDS,
# the worst of 60/90/115/200 fps with the artifacts), the same budget One Euro had
TUNED_LWLR = LWLRConfig(window=15, tau_s=0.12, centred=True)

DEFAULT_LEAP_DATA = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "leap"


def leap_data() -> Path:
    return Path(os.environ.get("PALMPICK_LEAP_DATA", DEFAULT_LEAP_DATA)).resolve()


def filter_variants(cfg: FilterConfig) -> dict[str, FilterConfig]:
    """Every row, named with how it is configured. One Euro (min cutoff, beta: paper.toml's values, which
    bench/tune_signal.py chose) and the paper's LWLR (window, tau: TUNED_LWLR) were tuned with the same budget
    on TUNE_SEEDS; the untuned rows keep their authors' defaults or palmpick's config as it stands."""
    oe, lw = cfg.one_euro, TUNED_LWLR
    oe_s = f"min cutoff {oe.min_cutoff_hz:g} Hz, beta {oe.beta:g}, tuned"
    lw_s = f"window {lw.window}, tau {lw.tau_s * 1e3:g} ms, tuned"
    cl = cfg.lwlr
    return {
        f"palmpick: spikes + One Euro ({oe_s}) + dead zone": cfg,
        f"paper: dead zone + centred LWLR ({lw_s})": replace(cfg.with_stages("deadzone", "lwlr"), lwlr=lw),
        f"paper LWLR alone (centred, {lw_s})": replace(cfg.with_stages("lwlr"), lwlr=lw),
        f"paper: dead zone + centred LWLR, untuned (paper.toml: window {cl.window}, tau {cl.tau_s * 1e3:g} ms)": (
            cfg.with_stages("deadzone", "lwlr")
        ),
        f"causal LWLR ({lw_s} for the centred one)": FilterConfig(
            stages=("lwlr",), lwlr=LWLRConfig(window=lw.window, tau_s=lw.tau_s, centred=False)
        ),
        "One Euro untuned (Casiez defaults: 1 Hz, beta 0)": FilterConfig(
            stages=("one_euro",), one_euro=OneEuroConfig(1.0, 0.0, 1.0)
        ),
        f"One Euro alone ({oe_s})": cfg.with_stages("one_euro"),
    }


def _mean_figures(paths: list[LabelledPath], vcfg: FilterConfig) -> dict[str, float]:
    figs = [figures(p, FilterChain(vcfg).run(p.t_us, p.measured)) for p in paths]
    return {k: round(float(np.mean([getattr(f, k) for f in figs])), 2) for k in FIGURE_KEYS}


def with_artifacts(path: LabelledPath, seed: int) -> LabelledPath:
    """The tracker's artifacts on a palm path: single-frame jumps of 10-30 mm (0.3 per s), each timestamp off
    by up to +-15 % of an interval, and 10 % of the frames dropped (the truth stays where the palm was)."""
    rng = np.random.default_rng(10_000 + seed)
    n = len(path.t_us)
    keep = np.ones(n, dtype=bool)
    keep[1:] = rng.uniform(size=n - 1) >= 0.1
    measured = path.measured.copy()
    dur = (path.t_us[-1] - path.t_us[0]) * 1e-6
    idx = rng.choice(n, size=min(n, rng.poisson(0.3 * dur)), replace=False)
    dirs = rng.normal(size=(len(idx), 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    measured[idx] += dirs * rng.uniform(*RANGES.jump_mm, size=(len(idx), 1))
    dt = float(np.median(np.diff(path.t_us)))
    t_us = path.t_us + np.round(0.15 * dt * rng.uniform(-1, 1, n)).astype(np.int64)
    return LabelledPath(
        t_us=t_us[keep],
        truth=path.truth[keep],
        measured=measured[keep],
        reaching=path.reaching[keep],
        rest_age_s=path.rest_age_s[keep],
    )


def filter_figures(
    cfg: FilterConfig, seeds: tuple[int, ...] = EVAL_SEEDS, fps: float = 110.0, artifacts: bool = False
) -> dict[str, dict[str, float]]:
    paths = [reach_path(seed, fps=fps) for seed in seeds]
    if artifacts:
        paths = [with_artifacts(p, seed) for p, seed in zip(paths, seeds, strict=True)]
    return {name: _mean_figures(paths, vcfg) for name, vcfg in filter_variants(cfg).items()}


def filter_goals(figs: dict[str, float]) -> dict[str, bool]:
    return {
        "rest": figs["rest_mm_per_s"] <= GOALS["filter_rest_mm_per_s_max"],
        "lag": figs["lag_ms"] <= GOALS["filter_lag_ms_max"],
        "settle_p95": figs["settle_p95_mm"] <= GOALS["filter_settle_p95_mm_max"],
    }


def operator_path(seed: int, noise: str = "paper", rate_hz: float = 110.0) -> LabelledPath:
    """A LabelledPath from the hand engineer's SyntheticOperator: 10 reaches (with corrective sub-movements)
    and dwells, its measured palm against the palm the arm should follow.

    That truth is the operator's planned path plus its postural sway (hand/sources/synthetic/noise.py: a slow
    Ornstein-Uhlenbeck wander, 0.4-0.8 s time constant, smoothed by the hand's mass): the sway is the hand
    really moving, a few mm over a second, and an arm steered by the hand follows it as it follows a reach.
    The physiological tremor (8-12 Hz, 0.1 mm) and the sensor's noise are not the hand going anywhere; they
    are what the filter must remove. The sway is read from the operator's noise state after each frame."""
    from palmpick.hand.sources.synthetic.operator import SyntheticOperator

    op = SyntheticOperator(seed=seed, noise=noise, rate_hz=rate_hz)
    rng = np.random.default_rng(1000 + seed)
    frames, sway = [], []

    def take(gen) -> None:
        for f in gen:
            frames.append(f)
            sway.append(np.array(op.noise.smooth, dtype=float))

    take(op.dwell(1.5))
    for _ in range(10):
        take(op.reach((rng.uniform(-90, 90), rng.uniform(130, 270), rng.uniform(-55, 55))))
        take(op.dwell(rng.uniform(1.0, 2.0)))
    t = np.array([x.timestamp_us for x in op.truth], dtype=np.int64)
    truth = np.array([x.palm_mm for x in op.truth], dtype=float) + np.asarray(sway)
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
            out[noise][name] = _mean_figures(paths, vcfg)
    return out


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


class Tally:
    """One scenario's trigger figures: labelled double taps against picks, the one matching rule for all."""

    def __init__(self) -> None:
        self.double_taps = self.detected = self.false_picks = self.distractors = 0
        self.latencies_ms: list[float] = []
        self.minutes = 0.0
        self.rejected = 0

    def add(self, frames, picks, second_lows_us, distractors: int = 0, rejected: int = 0) -> None:
        """Each labelled double tap is detected by the first pick not yet matched in its window; every pick
        left over is false."""
        matched: set[int] = set()
        for low in second_lows_us:
            self.double_taps += 1
            hit = next(
                (
                    p
                    for p in picks
                    if id(p) not in matched
                    and low - MATCH_BEFORE_US <= p.timestamp_us <= low + MATCH_AFTER_US
                ),
                None,
            )
            if hit is not None:
                self.detected += 1
                matched.add(id(hit))
                self.latencies_ms.append((hit.timestamp_us - low) / 1e3)
        self.false_picks += sum(1 for p in picks if id(p) not in matched)
        self.distractors += distractors
        self.rejected += rejected
        if frames:
            self.minutes += (frames[-1].timestamp_us - frames[0].timestamp_us) / 60e6

    def summary(self, real: bool = False) -> dict[str, Any]:
        lat = self.latencies_ms
        rate = self.detected / self.double_taps if self.double_taps else None
        per100 = 100.0 * self.false_picks / self.distractors if self.distractors else None
        med = round(float(np.median(lat)), 1) if lat else None
        if real:
            false_ok = self.false_picks == GOALS["false_picks_real"]
        else:
            false_ok = per100 is None or per100 <= GOALS["false_per_100_distractors_max"]
        goals = {
            "detection": rate is None or rate >= GOALS["detection_rate_min"],
            "false_picks": false_ok,
            "latency": med is None or med <= GOALS["latency_ms_median_max"],
        }
        return {
            "double_taps": self.double_taps,
            "detected": self.detected,
            "detection_rate": round(rate, 4) if rate is not None else None,
            "false_picks": self.false_picks,
            "distractors": self.distractors,
            "false_per_100_distractors": round(per100, 2) if per100 is not None else None,
            "minutes": round(self.minutes, 2),
            "false_picks_per_min": round(self.false_picks / self.minutes, 3) if self.minutes else None,
            "latency_ms_median": med,
            "latency_ms_p95": round(float(np.percentile(lat, 95)), 1) if lat else None,
            "rejected_per_min": round(self.rejected / self.minutes, 1) if self.minutes else None,
            "goals_met": goals,
        }


def _run_trigger(frames, cfg) -> tuple[list, list, int]:
    """(taps, picks, outlier rejections: hand frames and clipped fingertip samples)."""
    trig = PickTrigger(cfg)
    taps, picks = [], []
    for f in frames:
        t, p = trig.update(f)
        taps += t
        if p is not None:
            picks.append(p)
    return taps, picks, trig.taps.rejected_frames + trig.taps.clipped_tips


def operator_trigger(config: RobotConfig, sessions: int = 20) -> dict[str, Any]:
    """Double taps by the hand engineer's SyntheticOperator (tap(2, interval 0.15-0.38 s), index or middle)
    after reaches, at 110 and 54 fps, with its 'paper' and 'recorded' noise."""
    try:
        from palmpick.hand.sources.synthetic.operator import SyntheticOperator
    except ImportError as exc:
        return {"error": f"no synthetic operator: {exc}"}
    tally = Tally()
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
            _, picks, rej = _run_trigger(frames, config.trigger)
            tally.add(frames, picks, lows, rejected=rej)
    return tally.summary()


def synthetic_trigger(
    config: RobotConfig,
    sessions: int = 20,
    trials: int = 10,
    fps: float | None = None,
    artifact: str | None = None,
) -> dict[str, Any]:
    """tap_operator sessions (operator_ranges' human numbers) at `fps` (None: 54 or 110 by seed), with one
    tracker artifact injected (tracker_artifacts.ARTIFACTS) or none."""
    tally = Tally()
    for seed in range(sessions):
        s = session(seed, trials, fps=fps)
        frames = s.frames
        if artifact is not None:
            frames = ARTIFACTS[artifact](frames, s.double_taps, np.random.default_rng(50_000 + seed))
        _, picks, rej = _run_trigger(frames, config.trigger)
        tally.add(frames, picks, [second for _first, second in s.double_taps], len(s.distractors), rej)
    return tally.summary()


def trigger_scenarios(config: RobotConfig, sessions: int = 10) -> dict[str, Any]:
    """Every frame rate clean, then every artifact at every frame rate: one scenario each."""
    out: dict[str, Any] = {}
    for fps in RANGES.frame_rates:
        out[f"clean@{fps:g}fps"] = synthetic_trigger(config, sessions, fps=fps)
    for name in ARTIFACTS:
        for fps in RANGES.frame_rates:
            out[f"{name}@{fps:g}fps"] = synthetic_trigger(config, sessions, fps=fps, artifact=name)
    return out


def real_double_tap(config: RobotConfig, placements: int = 10) -> dict[str, Any]:
    """finger-tap-54fps's two real taps spliced RANGES.splice_gaps_s apart (0.2, 0.3, 0.367 s: up to Table 4's
    longest double tap): clean, then with each artifact injected at `placements` seeded places (the
    recording's own 54 fps: no frame-rate scenario here)."""
    from palmpick.hand.sources.replay import read_recording
    from palmpick.signal.splice import splice_double_tap

    path = leap_data() / "leapjs-plugins/decoded/finger-tap-54fps.json"
    if not path.is_file():
        return {"error": f"missing {path}"}
    frames = list(read_recording(path))
    spliced = [splice_double_tap(frames, gap) for gap in RANGES.splice_gaps_s]
    out: dict[str, Any] = {}
    clean = Tally()
    for sp, _low1, low2 in spliced:
        _, picks, rej = _run_trigger(sp, config.trigger)
        clean.add(sp, picks, [low2], rejected=rej)
    out["clean"] = clean.summary(real=True)
    for name, art in ARTIFACTS.items():
        tally = Tally()
        for k in range(placements):
            for sp, low1, low2 in spliced:
                fr = art(sp, [(low1, low2)], np.random.default_rng(70_000 + k))
                _, picks, rej = _run_trigger(fr, config.trigger)
                tally.add(fr, picks, [low2], rejected=rej)
        out[name] = tally.summary(real=True)
    return out


def real_trigger(config: RobotConfig) -> dict[str, Any]:
    """Every real recording as recorded (no double tap in any: every pick is false)."""
    from palmpick.hand.sources.replay import read_recording
    from palmpick.signal.splice import splice_double_tap

    root = leap_data()
    if not root.is_dir():
        return {"error": f"no recordings at {root} (set PALMPICK_LEAP_DATA)"}
    files = sorted([*root.glob("*/decoded/*.json"), *root.glob("jaanga-gestification/*.json")])
    per_file = {}
    tally = Tally()
    leap_keytaps = 0
    for path in files:
        frames = list(read_recording(path))
        taps, picks, rej = _run_trigger(frames, config.trigger)
        tally.add(frames, picks, [], rejected=rej)
        keytaps = {g.get("id") for f in frames for g in f.gestures if g.get("type") == "keyTap"}
        leap_keytaps += len(keytaps)
        per_file[path.stem] = {
            "taps": len(taps),
            "picks": len(picks),
            "rejected": rej,
            "leap_keytaps": len(keytaps),
        }
    frames = list(read_recording(root / "leapjs-plugins/decoded/finger-tap-54fps.json"))
    spliced = {}
    for gap in RANGES.splice_gaps_s:
        sp, _, low2 = splice_double_tap(frames, gap)
        _, picks, _ = _run_trigger(sp, config.trigger)
        spliced[f"{gap:g}s"] = {
            "picks": len(picks),
            "latency_ms": round((picks[0].timestamp_us - low2) / 1e3, 1) if picks else None,
        }
    summary = tally.summary(real=True)
    return {
        "recordings": len(files),
        "minutes": summary["minutes"],
        "false_picks": summary["false_picks"],
        "false_picks_per_min": summary["false_picks_per_min"],
        "rejected_per_min": summary["rejected_per_min"],
        "goals_met": {"false_picks": summary["goals_met"]["false_picks"]},
        "leap_false_keytaps": leap_keytaps,
        "finger_tap_54fps_taps": per_file.get("finger-tap-54fps", {}).get("taps"),
        "spliced_double_tap": spliced,
        "per_file": per_file,
    }


def overall(scenarios: dict[str, Any], real_dt: dict[str, Any], real: dict[str, Any]) -> dict[str, Any]:
    """The goals over all scenarios together, and which scenarios miss which goal."""
    named = [*scenarios.items(), *(("real_double_tap:" + k, v) for k, v in real_dt.items())]
    rows = [(k, r) for k, r in named if isinstance(r, dict) and "double_taps" in r]
    n = sum(r["double_taps"] for _, r in rows)
    det = sum(r["detected"] for _, r in rows)
    dis = sum(r["distractors"] for _, r in rows)
    false_syn = sum(r["false_picks"] for k, r in rows if not k.startswith("real_double_tap:"))
    false_real_dt = sum(r["false_picks"] for k, r in rows if k.startswith("real_double_tap:"))
    lat = [x for _, r in rows for x in [r["latency_ms_median"]] if x is not None]
    return {
        "double_taps": n,
        "detection_rate": round(det / n, 4) if n else None,
        "false_per_100_distractors": round(100.0 * false_syn / dis, 2) if dis else None,
        "false_picks_real_recordings": real.get("false_picks"),
        "extra_picks_real_double_tap": false_real_dt,
        "worst_scenario_latency_ms_median": max(lat) if lat else None,
        "scenarios": len(rows),
        "scenarios_missing_a_goal": {
            k: [g for g, ok in r["goals_met"].items() if not ok]
            for k, r in rows
            if not all(r["goals_met"].values())
        },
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
    seeds = EVAL_SEEDS[:2] if quick else EVAL_SEEDS
    filt = {}
    for fps in RANGES.frame_rates:
        for art in (False, True):
            filt[f"{'artifacts' if art else 'clean'}@{fps:g}fps"] = filter_figures(
                config.filter, seeds, fps=fps, artifacts=art
            )
    palmpick_row = next(iter(filter_variants(config.filter)))
    op = operator_filter_figures(config.filter, seeds=1 if quick else 3)
    scenarios = trigger_scenarios(config, sessions=2 if quick else 5)
    real_dt = real_double_tap(config, placements=3 if quick else 5)
    real = real_trigger(config)
    return {
        "goals": GOALS,
        "filter": filt,
        "filter_goals_met": {k: filter_goals(v[palmpick_row]) for k, v in filt.items()},
        "filter_operator": op,
        "filter_operator_goals_met": {
            k: filter_goals(v[palmpick_row]) for k, v in op.items() if isinstance(v, dict)
        },
        "filter_real_still": real_hover(config.filter),
        "trigger_scenarios": scenarios,
        "trigger_real_double_tap": real_dt,
        "trigger_real": real,
        "trigger_operator": operator_trigger(config, sessions=3 if quick else 20),
        "trigger_overall": overall(scenarios, real_dt, real),
        "host_per_frame": host_cost(config),
    }


def from_cli(config: RobotConfig, args) -> dict[str, Any]:
    return run(config, quick=getattr(args, "quick", False))
