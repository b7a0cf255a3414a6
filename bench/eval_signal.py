"""`palmpick bench signal` as Markdown tables (docs/results.md's Signal section):
`python bench/eval_signal.py [--quick] [--json F]`. The filters' tuning is bench/tune_signal.py's.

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
        "| filter (as configured) | at rest (mm/s) | lag (ms) | settle error mean / p95 (mm) | RMS in reaches (mm) |",
        "|---|---|---|---|---|",
    ]
    for name, f in figs.items():
        rows.append(
            f"| {name} | {f['rest_mm_per_s']:.2f} | {f['lag_ms']:.1f} | {f['settle_error_mm']:.2f} / "
            f"{f.get('settle_p95_mm', float('nan')):.2f} | {f['reach_rms_mm']:.2f} |"
        )
    return "\n".join(rows)


def filter_rates_table(r: dict) -> str:
    """palmpick's chain and its two tuned peers at every frame rate, clean and with the artifacts."""
    rows = [
        "| condition | filter | at rest (mm/s) | lag (ms) | settle p95 (mm) | goals met (rest, lag, p95) |",
        "|---|---|---|---|---|---|",
    ]
    for cond, figs in r["filter"].items():
        names = list(figs)
        for name in (names[0], names[1], names[3], names[5]):
            f = figs[name]
            ok = (
                ""
                if name != names[0]
                else " / ".join("yes" if v else "no" for v in r["filter_goals_met"][cond].values())
            )
            rows.append(
                f"| {cond} | {name} | {f['rest_mm_per_s']:.2f} | {f['lag_ms']:.1f} | {f['settle_p95_mm']:.2f} | {ok} |"
            )
    return "\n".join(rows)


def _trow(label: str, t: dict) -> str:
    if "error" in t:
        return f"| {label} | n/a: {t['error']} | | | | | |"
    g = t["goals_met"]
    missed = [k for k, ok in g.items() if not ok]
    per100 = t["false_per_100_distractors"]
    false = f"{t['false_picks']}" + (
        f" / {t['distractors']} distractors ({per100})" if t["distractors"] else ""
    )
    return (
        f"| {label} | {t['double_taps']} | {t['detection_rate'] * 100:.1f} % | {false} | "
        f"{t['latency_ms_median']} / {t['latency_ms_p95']} | {t['rejected_per_min']} | "
        f"{'all' if not missed else 'misses ' + ', '.join(missed)} |"
    )


def trigger_table(r: dict) -> str:
    rows = [
        "| scenario | double taps | detected | false picks (per 100 distractors) | latency median / p95 (ms) "
        "| rejected / min | goals |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, t in r["trigger_scenarios"].items():
        rows.append(_trow(f"tap operator, {name}", t))
    gaps = "/".join(k.removesuffix("s") for k in r["trigger_real"].get("spliced_double_tap", {})) or "?"
    for name, t in r["trigger_real_double_tap"].items():
        if isinstance(t, dict) and "double_taps" in t:
            rows.append(_trow(f"real double tap (finger-tap-54fps spliced {gaps} s), {name}", t))
    op = r.get("trigger_operator", {})
    rows.append(_trow("SyntheticOperator (its own taps), 54/110 fps", op))
    real = r["trigger_real"]
    if "error" not in real:
        rows.append(
            f"| {real['recordings']} real recordings as recorded (no double tap in them) | 0 | - | "
            f"{real['false_picks']} in {real['minutes']} min (Leap's own recogniser: {real['leap_false_keytaps']} "
            f"false keyTaps) | - | {real['rejected_per_min']} | "
            f"{'all' if real['goals_met']['false_picks'] else 'misses false_picks'} |"
        )
    return "\n".join(rows)


def overall_line(r: dict) -> str:
    o = r["trigger_overall"]
    missing = o["scenarios_missing_a_goal"]
    return (
        f"Over all {o['scenarios']} trigger scenarios: {o['double_taps']} double taps, "
        f"{o['detection_rate'] * 100:.2f} % detected, {o['false_per_100_distractors']} false picks per 100 "
        f"distractors, {o['false_picks_real_recordings']} false picks on the real recordings, "
        f"{o['extra_picks_real_double_tap']} extra picks on the real double tap, worst scenario median latency "
        f"{o['worst_scenario_latency_ms_median']} ms. Scenarios missing a goal: "
        + ("none" if not missing else "; ".join(f"{k} ({', '.join(v)})" for k, v in missing.items()))
        + "."
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", help="a saved `palmpick bench signal --json` line")
    args = ap.parse_args()
    if args.json:
        with open(args.json) as fh:
            r = json.loads(fh.readlines()[-1])
    else:
        from palmpick.benchmarks.signal import run
        from palmpick.config import load_config

        r = run(load_config(), quick=args.quick)
    g = r["goals"]
    out = [
        f"Goals: >= {g['detection_rate_min'] * 100:g} % of double taps detected, {g['false_picks_real']} false "
        f"picks on the real recordings, <= {g['false_per_100_distractors_max']:g} per 100 distractors, median "
        f"latency after the second lowest point <= {g['latency_ms_median_max']:g} ms; filter at rest <= "
        f"{g['filter_rest_mm_per_s_max']:g} mm/s, lag <= {g['filter_lag_ms_max']:g} ms, settle p95 <= "
        f"{g['filter_settle_p95_mm_max']:g} mm.",
        "",
        overall_line(r),
        "",
        trigger_table(r),
        "",
        filter_rates_table(r),
        "",
    ]
    key = next((k for k in r["filter"] if k.startswith("artifacts@115")), next(iter(r["filter"])))
    out += [filter_table(r["filter"][key], f"reach_path(), paper noise, {key} (every row)"), ""]
    op = r.get("filter_operator", {})
    if "error" not in op:
        met = r.get("filter_operator_goals_met", {})
        for noise, figs in op.items():
            ok = met.get(noise)
            goals = (
                " (palmpick's chain meets rest / lag / p95: "
                + " / ".join("yes" if v else "no" for v in ok.values())
                + ")"
                if ok
                else ""
            )
            title = (
                f"SyntheticOperator, noise profile '{noise}', 110 fps; truth = planned path + postural sway, "
                f"at rest = the output's path beyond the truth's{goals}"
            )
            out += [filter_table(figs, title), ""]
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
