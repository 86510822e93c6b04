#!/usr/bin/env python3
"""Draws a command task's `rollout` CSV: for the velocity task the commanded and measured speed and yaw rate
over time, for the goal task the head's path and the targets in turn.

    rollout --checkpoint RUN/checkpoints/final.ckpt --out vel.csv
    scripts/plot_task.py --out docs/images/velocity_tracking.png vel.csv
    rollout --checkpoint GOALRUN/checkpoints/final.ckpt --out goal.csv
    scripts/plot_task.py --out docs/images/goal_path.png goal.csv

Needs Debian's python3-matplotlib (run with /usr/bin/python3)."""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rollout_csv import read_columns  # noqa: E402


def read(path):
    return read_columns(path, "plot_task")


def velocity(c, out, title):
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax1.plot(c["t"], c["cmd_speed"], "k--", label="commanded")
    ax1.plot(c["t"], c["speed"], "tab:blue", label="measured (low-passed)")
    ax1.set_ylabel("forward speed (m/s)")
    ax1.legend(loc="upper right")
    ax2.plot(c["t"], c["cmd_yaw_rate"], "k--", label="commanded")
    ax2.plot(c["t"], c["yaw_rate"], "tab:red", label="measured (low-passed)")
    ax2.set_ylabel("yaw rate (rad/s, + left)")
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="upper right")
    ax1.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def goal(c, out, title):
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(c["x"], c["y"], "tab:blue", lw=1.2, label="head frame origin")
    ax.plot(c["x"][0], c["y"][0], "ko", label="start")
    targets = []
    for gx, gy in zip(c["goal_x"], c["goal_y"]):
        if not targets or (gx, gy) != targets[-1]:
            targets.append((gx, gy))
    for i, (gx, gy) in enumerate(targets):
        ax.add_patch(plt.Circle((gx, gy), 0.5, color="tab:red", alpha=0.3))
        ax.annotate(str(i + 1), (gx, gy), ha="center", va="center", fontsize=9)
    ax.plot([], [], "o", color="tab:red", alpha=0.3, label="targets in turn (radius 0.5 m)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--title", default="", help="figure title")
    p.add_argument("csv", help="a rollout CSV of a velocity or goal checkpoint")
    a = p.parse_args()
    c = read(a.csv)
    if "cmd_speed" in c:
        velocity(c, a.out, a.title or "velocity task")
    elif "goal_x" in c:
        goal(c, a.out, a.title or "goal task")
    else:
        sys.exit("plot_task: the CSV has neither velocity (cmd_speed) nor goal (goal_x) columns")


if __name__ == "__main__":
    main()
