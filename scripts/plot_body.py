#!/usr/bin/env python3
"""Draws gaits from `rollout` CSVs: the head's path over the episode, and the body's shape over one cycle.

    scripts/plot_body.py --out docs/images/ground_gait.png LABEL=trajectory.csv [LABEL=trajectory.csv ...]

The cycle is the first joint's period (the median spacing of its upward mean crossings after --from seconds);
the body is drawn at --shapes instants over one cycle, light to dark, from the capsule axes rollout writes
(linkL_ax..linkL_by). Needs Debian's python3-matplotlib (run with /usr/bin/python3)."""
import argparse
import statistics
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rollout_csv import read_columns, read_runs  # noqa: E402


def read(path):
    cols = read_columns(path, "plot_body")
    if "link1_ax" not in cols:
        sys.exit(f"plot_body: {path} has no body columns (linkL_ax..): write it with this package's rollout")
    return cols


def cycle(cols, start):
    """(period in s, index of the first upward crossing after `start`) of q_1 about its mean."""
    t, q = cols["t"], cols["q_1"]
    begin = next((i for i, ti in enumerate(t) if ti >= start), 0)
    mean = statistics.fmean(q[begin:])
    ups = [i for i in range(begin + 1, len(q)) if q[i - 1] < mean <= q[i]]
    if len(ups) < 3:
        sys.exit("plot_body: fewer than 3 cycles of q_1 after %.1f s: no periodic gait to draw" % start)
    period = statistics.median(t[b] - t[a] for a, b in zip(ups, ups[1:]))
    return period, ups[0]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--from", dest="start", type=float, default=10.0, help="s: the cycle drawn starts after this")
    p.add_argument("--shapes", type=int, default=8, help="body shapes drawn over the cycle")
    p.add_argument("--title", default="", help="figure title")
    p.add_argument("runs", nargs="+", help="LABEL=CSV")
    args = p.parse_args()

    runs = read_runs(args.runs, "plot_body", read)

    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 3.2 * len(runs)), squeeze=False)
    for row, (label, cols) in enumerate(runs):
        links = sum(1 for k in cols if k.endswith("_ax"))
        path_ax, body_ax = axes[row]
        path_ax.plot(cols["x"], cols["y"], lw=1.0)
        path_ax.plot(cols["x"][0], cols["y"][0], "o", color="green", label="start")
        path_ax.plot(cols["x"][-1], cols["y"][-1], "s", color="red", label="end")
        path_ax.set_aspect("equal", adjustable="datalim")
        path_ax.set_xlabel("x (m)")
        path_ax.set_ylabel("y (m)")
        duration = cols["t"][-1]
        speed = (cols["x"][-1] - cols["x"][0]) / duration if duration > 0 else 0.0
        path_ax.set_title(f"{label}: head path, {duration:.0f} s, {speed:.3f} m/s forward")
        path_ax.legend(loc="best", fontsize=8)
        path_ax.grid(alpha=0.3)

        period, first = cycle(cols, args.start)
        t = cols["t"]
        t0 = t[first]
        cmap = plt.get_cmap("viridis")
        for s in range(args.shapes):
            when = t0 + period * s / args.shapes
            i = min(range(first, len(t)), key=lambda k: abs(t[k] - when))
            color = cmap(0.15 + 0.75 * s / max(1, args.shapes - 1))
            for link in range(1, links + 1):
                xs = [cols[f"link{link}_ax"][i], cols[f"link{link}_bx"][i]]
                ys = [cols[f"link{link}_ay"][i], cols[f"link{link}_by"][i]]
                body_ax.plot(xs, ys, color=color, lw=2.5 if link == 1 else 1.8, solid_capstyle="round")
        body_ax.set_aspect("equal", adjustable="datalim")
        body_ax.set_xlabel("x (m)")
        body_ax.set_ylabel("y (m)")
        body_ax.set_title(f"body over one cycle ({period:.2f} s) from {t0:.1f} s, light to dark")
        body_ax.grid(alpha=0.3)
    if args.title:
        fig.suptitle(args.title)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"plot_body: wrote {args.out}")


if __name__ == "__main__":
    main()
