#!/usr/bin/env python3
"""Draws learned gaits from `rollout` CSVs: joint angles over the first seconds, and the head's path.

    scripts/plot_gait.py --out docs/images/gait.png LABEL=trajectory.csv [LABEL=trajectory.csv ...]

Needs Debian's python3-matplotlib (run with /usr/bin/python3)."""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rollout_csv import read_columns, read_runs  # noqa: E402


def read(path):
    return read_columns(path, "plot_gait")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--seconds", type=float, default=8.0, help="time window of the joint-angle panel")
    p.add_argument("runs", nargs="+", help="LABEL=CSV")
    a = p.parse_args()
    runs = read_runs(a.runs, "plot_gait", read)

    fig, axes = plt.subplots(len(runs) + 1, 1, figsize=(9, 2.6 * (len(runs) + 1)))
    for ax, (label, c) in zip(axes, runs):
        joints = sorted(k for k in c if k.startswith("q_"))
        t = c["t"]
        window = [i for i, x in enumerate(t) if x <= a.seconds]
        for j in joints:
            ax.plot([t[i] for i in window], [c[j][i] for i in window], label=f"joint {j[2:]}")
        ax.set_title(f"{label}: joint angles (return {sum(c['reward']):.0f})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("rad")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    ax = axes[-1]
    for label, c in runs:
        ax.plot(c["x"], c["y"], label=f"{label} (x {c['x'][-1]:.1f} m)")
    ax.set_title("head path over one episode (1000 steps, 40 s)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out, dpi=90)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
