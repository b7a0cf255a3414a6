"""Issue 4's evaluation as Markdown tables (the README's): `python bench/eval_signal.py [--quick] [--json F]`.

Runs palmpick.benchmarks.signal (what `palmpick bench signal --json` prints) and formats it; with --json it
reads a result saved earlier instead of running again.
"""

from __future__ import annotations

import argparse
import json
import sys


def filter_table(figs: dict, title: str) -> str:
    rows = [
        f"**{title}**",
        "",
        "| filter | at rest (mm/s) | lag (ms) | settle error (mm) | RMS in reaches (mm) |",
        "|---|---|---|---|---|",
    ]
    for name, f in figs.items():
        rows.append(
            f"| {name} | {f['rest_mm_per_s']:.2f} | {f['lag_ms']:.1f} | {f['settle_error_mm']:.2f} | "
            f"{f['reach_rms_mm']:.2f} |"
        )
    return "\n".join(rows)


def trigger_table(r: dict) -> str:
    rows = [
        "| data | double taps | detected | false picks | minutes | false picks/min | latency median / p95 (ms) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, key in (
        ("tap operator (bench)", "trigger_synthetic"),
        ("SyntheticOperator", "trigger_operator"),
    ):
        t = r.get(key, {})
        if "error" in t or not t:
            rows.append(f"| {label} | n/a: {t.get('error', 'not run')} | | | | | |")
            continue
        rows.append(
            f"| {label} | {t['double_taps']} | {t['detection_rate'] * 100:.1f} % | {t['false_picks']} | "
            f"{t['minutes']} | {t['false_picks_per_min']} | {t['latency_ms_median']} / {t['latency_ms_p95']} |"
        )
    real = r["trigger_real"]
    if "error" not in real:
        rows.append(
            f"| {real['recordings']} real recordings (no double tap in them) | 0 | - | {real['false_picks']} "
            f"| {real['minutes']} | {real['false_picks_per_min']} (Leap's own recogniser: "
            f"{real['leap_false_keytaps']} false keyTaps) | - |"
        )
        for gap, s in real["spliced_double_tap"].items():
            rows.append(
                f"| finger-tap-54fps, real taps spliced {gap} apart | 1 | {s['picks']} pick | "
                f"{max(0, s['picks'] - 1)} | - | - | {s['latency_ms']} |"
            )
        rows.append(
            f"| finger-tap-54fps as recorded (two taps ~1 s apart) | 0 | "
            f"{real['finger_tap_54fps_taps']} taps found | 0 | - | - | - |"
        )
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", help="a saved `palmpick bench signal --json` line")
    args = ap.parse_args()
    if args.json:
        with open(args.json) as fh:
            r = json.loads(fh.readline())
    else:
        from palmpick.benchmarks.signal import run
        from palmpick.config import load_config

        r = run(load_config(), quick=args.quick)
    out = [
        filter_table(r["filter_110fps"], "reach_path(), paper noise, 110 fps (5 seeds)"),
        "",
        filter_table(r["filter_57fps"], "reach_path(), paper noise, 57.5 fps (5 seeds)"),
        "",
    ]
    op = r.get("filter_operator", {})
    if "error" not in op:
        for noise, figs in op.items():
            out += [filter_table(figs, f"SyntheticOperator, noise profile '{noise}', 110 fps (3 seeds)"), ""]
    still = r.get("filter_real_still", {})
    if still and "error" not in still:
        names = list(next(iter(still.values())))
        out += [
            "**Real recordings, still stretches: path length per second (mm/s); no truth, the hand's own "
            "drift is in every figure**",
            "",
            "| recording | " + " | ".join(names) + " |",
            "|---" * (len(names) + 1) + "|",
        ]
        out += [f"| {k} | " + " | ".join(f"{v[n]:.2f}" for n in names) + " |" for k, v in still.items()]
        out.append("")
    out += [trigger_table(r), ""]
    h = r["host_per_frame"]
    out.append(
        f"Host processing per frame (filter + mapping + IK + taps, replay pipeline): p50 {h['p50_us']} us, "
        f"p90 {h.get('p90_us')} us, p99 {h['p99_us']} us wall clock over {h['frames']} frames; this thread's CPU "
        f"time p50 {h.get('cpu_p50_us')} us, p99 {h.get('cpu_p99_us')} us, max {h.get('cpu_max_us')} us "
        f"(load average {h.get('load_average_1min')} on the shared 2-core machine)."
    )
    sys.stdout.write("\n".join(out) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
