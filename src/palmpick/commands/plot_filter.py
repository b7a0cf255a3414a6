"""palmpick plot-filter FILE --out PNG: the paper's Fig. 8 for any recording, raw palm vs filtered."""

from __future__ import annotations

import argparse
from pathlib import Path

from palmpick.commands._common import add_config_option, image_file, input_file, input_path
from palmpick.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=input_path, help="a recording (any format palmpick replays)")
    p.add_argument("--out", required=True, metavar="PNG", type=image_file, help="image to write")
    p.add_argument(
        "--hand", choices=("right", "left"), default="right", help="steering hand when two are seen"
    )
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's dead zone + LWLR curve")
    add_config_option(p)


def run(args: argparse.Namespace) -> int:
    from palmpick.config import load_config
    from palmpick.hand.sources.replay import read_recording
    from palmpick.signal.series import filter_series, palm_series

    cfg = load_config(args.config)
    t_us, raw = palm_series(read_recording(input_file(args.file, "recording")), args.hand)
    if len(t_us) == 0:
        raise InputError(f"{args.file}: no frames with a {args.hand} hand to plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = filter_series(t_us, raw, cfg.filter)
    paper = None if args.no_paper else filter_series(t_us, raw, cfg.filter.with_stages("deadzone", "lwlr"))
    t = (t_us - t_us[0]) * 1e-6
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, "XYZ", strict=True)):
        ax.plot(t, raw[:, k], color="0.6", lw=0.8, marker=".", ms=2, label="raw palmPosition")
        if paper is not None:
            ax.plot(
                t, paper[:, k], color="tab:orange", lw=1.2, ls="--", label="paper: dead zone + centred LWLR"
            )
        ax.plot(t, ours[:, k], color="tab:blue", lw=1.4, label="palmpick: " + " + ".join(cfg.filter.stages))
        ax.set_ylabel(f"{name} (mm)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fig. 8 for {Path(args.file).name}: raw vs filtered palm (Leap mm)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"wrote {args.out} ({len(t_us)} frames)")
    return 0
