#!/usr/bin/env python3
"""Draws learning curves of snake_rl runs to a PNG.

  plot_progress.py RUN_DIR [RUN_DIR ...] -o curve.png [--label NAME] [--metric episodes|evaluations]
                   [--column COL] [--group NAME=DIR,DIR,...]... [--smooth N] [--title T]

--column picks another column of evaluations.csv (tracking_rmse_speed, success_rate, ...) than mean_return.

Each RUN_DIR holds episodes.csv (training episodes) and evaluations.csv (deterministic evaluations), as
written by `train`. Several runs of one group are drawn as their mean with a band (min to max over runs),
on a common step grid. Needs Debian's python3-matplotlib; run it with /usr/bin/python3.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_curve(run_dir, metric, smooth, column="mean_return"):
    path = os.path.join(run_dir, "episodes.csv" if metric == "episodes" else "evaluations.csv")
    steps, values = [], []
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                value = row["return"] if metric == "episodes" else row[column]
                if value == "":
                    continue  # a task measure the row does not have
                steps.append(float(row["step"]))
                values.append(float(value))
    except FileNotFoundError:
        sys.exit(f"plot_progress: no {os.path.basename(path)} in {run_dir}")
    except (KeyError, ValueError) as e:
        sys.exit(f"plot_progress: {path}: unexpected content ({e})")
    steps, values = np.asarray(steps), np.asarray(values)
    if smooth > 1 and len(values) >= smooth:
        kernel = np.ones(smooth) / smooth
        values = np.convolve(values, kernel, mode="valid")
        steps = steps[smooth - 1:]
    return steps, values


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", help="run directories of one group")
    p.add_argument("-o", "--output", required=True, help="PNG file to write")
    p.add_argument("--label", default=None, help="label of the positional runs")
    p.add_argument("--group", action="append", default=[], help="NAME=DIR,DIR,... (repeatable)")
    p.add_argument("--metric", choices=["episodes", "evaluations"], default="episodes")
    p.add_argument("--column", default="mean_return", help="evaluations.csv column (with --metric evaluations)")
    p.add_argument("--smooth", type=int, default=10, help="moving average over N episodes (episodes metric)")
    p.add_argument("--title", default=None)
    p.add_argument("--hline", type=float, action="append", default=[], help="reference level(s), e.g. 360")
    args = p.parse_args()

    groups = []
    if args.runs:
        groups.append((args.label or os.path.basename(os.path.normpath(args.runs[0])), args.runs))
    for g in args.group:
        if "=" not in g:
            sys.exit(f"plot_progress: --group '{g}': expected NAME=DIR,DIR,...")
        name, dirs = g.split("=", 1)
        groups.append((name, [d for d in dirs.split(",") if d]))
    if not groups:
        sys.exit("plot_progress: no runs given")

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    smooth = args.smooth if args.metric == "episodes" else 1
    for name, dirs in groups:
        curves = [read_curve(d, args.metric, smooth, args.column) for d in dirs]
        curves = [c for c in curves if len(c[0]) > 0]
        if not curves:
            continue
        end = min(c[0][-1] for c in curves)
        start = max(c[0][0] for c in curves)
        grid = np.linspace(start, end, 200) if end > start else np.array([start])
        ys = np.vstack([np.interp(grid, s, v) for s, v in curves])
        mean = ys.mean(axis=0)
        line, = ax.plot(grid, mean, label=f"{name} (n={len(curves)})")
        if len(curves) > 1:
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=line.get_color(), alpha=0.2)
    for h in args.hline:
        ax.axhline(h, color="grey", linestyle="--", linewidth=1)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return" if args.metric == "episodes" else
                  "evaluation return (deterministic)" if args.column == "mean_return" else args.column)
    if args.title:
        ax.set_title(args.title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(args.output)
    print(args.output)


if __name__ == "__main__":
    main()
