"""Tune the filters with one budget each, on paths the evaluation never scores: `python bench/tune_signal.py`.

One Euro (inside palmpick's chain: spikes + One Euro + dead zone) over min cutoff x beta x derivative
cutoff, and the paper's LWLR (inside its chain: dead zone + centred LWLR) over window x tau: the same 48
candidates each, each scored on reach_path() seeds TUNE_SEEDS (100-104; `palmpick bench signal` scores seeds
0-4) at each of the Leap's frame rates (60, 90, 115, 200 fps) with the tracker's artifacts
(benchmarks/signal.with_artifacts). A candidate's cost is its worst ratio to the goals (rest path 2 mm/s,
lag 10 ms, settle p95 1 mm; GOALS in benchmarks/signal.py) at its worst frame rate, since the goals hold at
every frame rate: <= 1 meets all three at all four. The winner of each is then scored on the evaluation's
seeds too, so the table shows train and test.

Casiez et al.'s own recipe (../shared/reference/leap-and-filters.md: beta 0, lower the min cutoff until the
still hand is steady, then raise beta until fast moves lag acceptably) walks the same grid one axis at a
time; the grid here covers it. `--json FILE` writes the result; the chosen values go in
src/palmpick/configs/paper.toml ([filter.one_euro]) and benchmarks/signal.TUNED_LWLR.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from itertools import product

from palmpick.benchmarks.operator_ranges import RANGES
from palmpick.benchmarks.signal import EVAL_SEEDS, GOALS, TUNE_SEEDS, _mean_figures, with_artifacts
from palmpick.config import load_config
from palmpick.signal.chain import FilterConfig, LWLRConfig
from palmpick.signal.paths import LabelledPath, reach_path

FPS = RANGES.frame_rates
ONE_EURO_GRID = {
    "min_cutoff_hz": (0.2, 0.35, 0.5, 1.0),
    "beta": (0.05, 0.07, 0.08, 0.1),
    "d_cutoff_hz": (0.7, 1.0, 1.5),
}
LWLR_GRID = {"window": (5, 7, 9, 11, 15, 21, 25, 31), "tau_s": (0.01, 0.02, 0.03, 0.05, 0.08, 0.12)}


def paths(seeds: tuple[int, ...]) -> dict[float, list[LabelledPath]]:
    return {fps: [with_artifacts(reach_path(s, fps=fps), s) for s in seeds] for fps in FPS}


def cost(f: dict[str, float]) -> float:
    return max(
        f["rest_mm_per_s"] / GOALS["filter_rest_mm_per_s_max"],
        f["lag_ms"] / GOALS["filter_lag_ms_max"],
        f["settle_p95_mm"] / GOALS["filter_settle_p95_mm_max"],
    )


def score(
    ps: dict[float, list[LabelledPath]], cfg: FilterConfig
) -> tuple[dict[str, dict[str, float]], float]:
    """The figures at every frame rate, and the cost at the worst of them."""
    figs = {f"{fps:g}fps": _mean_figures(p, cfg) for fps, p in ps.items()}
    return figs, max(cost(f) for f in figs.values())


def candidates(base: FilterConfig):
    for mc, beta, dc in product(*ONE_EURO_GRID.values()):
        yield (
            "one_euro",
            {"min_cutoff_hz": mc, "beta": beta, "d_cutoff_hz": dc},
            replace(base, one_euro=replace(base.one_euro, min_cutoff_hz=mc, beta=beta, d_cutoff_hz=dc)),
        )
    paper = base.with_stages("deadzone", "lwlr")
    for w, tau in product(*LWLR_GRID.values()):
        yield (
            "lwlr",
            {"window": w, "tau_s": tau},
            replace(paper, lwlr=LWLRConfig(window=w, tau_s=tau, centred=True)),
        )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", help="write the result here")
    args = ap.parse_args()
    base = load_config().filter
    train, test = paths(TUNE_SEEDS), paths(EVAL_SEEDS)
    rows: dict[str, list] = {"one_euro": [], "lwlr": []}
    for kind, params, cfg in candidates(base):
        f, c = score(train, cfg)
        rows[kind].append({"params": params, "train": f, "cost": round(c, 3)})
        print(kind, params, f, round(c, 3), file=sys.stderr, flush=True)
    out = {
        "budget": {k: len(v) for k, v in rows.items()},
        "fps": FPS,
        "train_seeds": TUNE_SEEDS,
        "test_seeds": EVAL_SEEDS,
    }
    for kind, rs in rows.items():
        best = min(rs, key=lambda r: r["cost"])
        if kind == "one_euro":
            cfg = replace(base, one_euro=replace(base.one_euro, **best["params"]))
        else:
            cfg = replace(
                base.with_stages("deadzone", "lwlr"), lwlr=LWLRConfig(centred=True, **best["params"])
            )
        best["test"], test_cost = score(test, cfg)
        best["test_cost"] = round(test_cost, 3)
        out[kind] = {"best": best, "all": rs}
    line = json.dumps(out)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(line + "\n")
    for kind in rows:
        b = out[kind]["best"]
        sys.stdout.write(
            f"{kind}: {b['params']} train cost {b['cost']} {b['train']}; test cost {b['test_cost']} {b['test']}\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
