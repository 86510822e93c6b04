#!/usr/bin/env python3
"""The head's speed around a mid-episode change of the water, from `rollout --fluid-change T:V:D` CSVs.

    scripts/fluid_change.py --change-time T trajectory.csv [more.csv ...] [--png speed.png] [--window S]

Speed: the head's displacement over a sliding window of one stroke, divided by the window: progress, with the
wiggle of each stroke cancelled. The stroke is the period of the head yaw's oscillation from 10 s after the
change on (upward crossings of its mean); --window S fixes it instead. The steady speed before is the mean over the 10 s before T; the new steady speed
is the mean over the last 10 s of the episode. The recovery time is the first time after T from which the
windowed speed stays at or above 90% of the new steady speed (the windowed speed lags the true one by half a
window, which the time includes). Prints one line per file and, with --png, draws speed over time for all.
"""
import argparse
import csv
import math
import sys


def read(path):
    t, x, y, yaw = [], [], [], []
    with open(path) as f:
        for row in csv.DictReader(f):
            t.append(float(row["t"]))
            x.append(float(row["x"]))
            y.append(float(row["y"]))
            yaw.append(float(row["yaw"]))
    return t, x, y, yaw


def windowed_speed(t, x, y, window):
    """(times, speeds): |head(t) - head(t - window)| / window, for t >= window."""
    dt = t[1] - t[0]
    k = max(1, int(round(window / dt)))
    return ([t[i] for i in range(k, len(t))],
            [math.hypot(x[i] - x[i - k], y[i] - y[i - k]) / (t[i] - t[i - k]) for i in range(k, len(t))])


def stroke(t, yaw, lo, hi=float("inf")):
    sel = [(tt, v) for tt, v in zip(t, yaw) if lo <= tt < hi]
    m = sum(v for _, v in sel) / len(sel)
    cross = [sel[i][0] for i in range(1, len(sel)) if sel[i - 1][1] < m <= sel[i][1]]
    if len(cross) < 2:
        raise SystemExit("no stroke: the head's yaw does not oscillate after the change")
    return (cross[-1] - cross[0]) / (len(cross) - 1)


def mean_between(ts, vs, lo, hi):
    sel = [v for tt, v in zip(ts, vs) if lo <= tt < hi]
    return sum(sel) / len(sel) if sel else float("nan")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("csv", nargs="+")
    p.add_argument("--change-time", type=float, required=True, help="sim s of the change (rollout's T)")
    p.add_argument("--window", type=float, help="s; default: the stroke after the change")
    p.add_argument("--png")
    p.add_argument("--labels", help="comma-separated legend labels, one per file")
    a = p.parse_args()
    curves = []
    worst = 0.0
    for path in a.csv:
        t, x, y, yaw = read(path)
        window = a.window or stroke(t, yaw, a.change_time + 10.0)
        ts, vs = windowed_speed(t, x, y, window)
        # Before: the stroke before the change (at least 10 s of it, else the one after).
        first = a.window or (stroke(t, yaw, 2.0, a.change_time) if a.change_time >= 12.0 else window)
        tb, vb = windowed_speed(t, x, y, first)
        before = mean_between(tb, vb, a.change_time - 10.0 + first, a.change_time)
        end = ts[-1]
        after = mean_between(ts, vs, end - 10.0, end + 1.0)
        recovery = float("nan")
        for i, tt in enumerate(ts):
            if tt < a.change_time:
                continue
            if all(v >= 0.9 * after for v in vs[i:]):
                recovery = tt - a.change_time
                break
        worst = max(worst, recovery) if not math.isnan(recovery) else float("inf")
        print(f"{path}: stroke {window:.2f} s, speed before {before:.4f} m/s, new steady {after:.4f} m/s, "
              f"back to >= 90% after {recovery:.2f} s")
        # Drawn with each side's own stroke: the one before up to T, the one after from T on.
        curves.append((path, [tt for tt in tb if tt < a.change_time] + [tt for tt in ts if tt >= a.change_time],
                       [v for tt, v in zip(tb, vb) if tt < a.change_time] +
                       [v for tt, v in zip(ts, vs) if tt >= a.change_time]))
    if a.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        labels = a.labels.split(",") if a.labels else [c[0] for c in curves]
        fig, ax = plt.subplots(figsize=(8, 4))
        for (path, ts, vs), label in zip(curves, labels):
            ax.plot(ts, vs, label=label)
        ax.axvline(a.change_time, color="k", linestyle="--", linewidth=1)
        ax.set_xlabel("sim time (s)")
        ax.set_ylabel("head speed over one stroke (m/s)")
        ax.set_title("The water changes at the dashed line")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(a.png, dpi=110)
        print(f"figure: {a.png}")
    return 0 if worst <= 5.0 else 1


if __name__ == "__main__":
    sys.exit(main())
