#!/usr/bin/env python3
"""What the velocity task's all-steps RMSE is for a body that follows every command exactly and at once.

    scripts/velocity_metric_floor.py [--episodes N] [--seed S] [--tau 1.0] [--control-period 0.04]
        [--episode-seconds 40] [--speed 0 0.2] [--yaw-rate -0.15 0.15] [--zero-probability 0.1]
        [--resample 5 15] [--settle 5]

The task measures speed and yaw rate through its two-stage low-pass L (docs/TASKS.md, "velocity"), started at
rest, and compares that measure with the command. Here the body's true speed and yaw rate jump to each new
command at the instant it is given; the commands are drawn as the task draws them (defaults: the shipped
config/ppo_swimmer_velocity.yaml). What is left is the error of the measure alone: its lag after each change
and the start from rest. A policy can beat it, because it sees the measured values and can overshoot to make
the measure catch up; a policy that tracks the command exactly cannot. The settled figure (steps at least
--settle s after the last change) shows how little of the lag is left by then.
"""
import argparse
import math
import random


def simulate(args):
    rng = random.Random(args.seed)
    a = 1.0 - math.exp(-args.control_period / args.tau)
    steps = int(round(args.episode_seconds / args.control_period))

    def draw():
        if rng.random() < args.zero_probability:
            return 0.0, 0.0
        return rng.uniform(*args.speed), rng.uniform(*args.yaw_rate)

    sums = {"all": [0.0, 0.0, 0], "settled": [0.0, 0.0, 0]}
    for _ in range(args.episodes):
        v1 = v2 = w1 = w2 = 0.0
        v, w = draw()
        changed = 0.0
        next_change = rng.uniform(*args.resample)
        for k in range(steps):
            t = (k + 1) * args.control_period
            if t >= next_change:
                v, w = draw()
                changed = t
                next_change = t + rng.uniform(*args.resample)
            v1 += a * (v - v1)
            v2 += a * (v1 - v2)
            w1 += a * (w - w1)
            w2 += a * (w1 - w2)
            for key in ("all", "settled"):
                if key == "settled" and t - changed < args.settle:
                    continue
                sums[key][0] += (v2 - v) ** 2
                sums[key][1] += (w2 - w) ** 2
                sums[key][2] += 1
    return {k: (math.sqrt(s[0] / s[2]), math.sqrt(s[1] / s[2])) for k, s in sums.items() if s[2] > 0}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--tau", type=float, default=1.0, help="velocity_filter_tau (s)")
    p.add_argument("--control-period", type=float, default=0.04, help="s")
    p.add_argument("--episode-seconds", type=float, default=40.0)
    p.add_argument("--speed", type=float, nargs=2, default=[0.0, 0.2], metavar=("MIN", "MAX"))
    p.add_argument("--yaw-rate", type=float, nargs=2, default=[-0.15, 0.15], metavar=("MIN", "MAX"))
    p.add_argument("--zero-probability", type=float, default=0.1)
    p.add_argument("--resample", type=float, nargs=2, default=[5.0, 15.0], metavar=("MIN", "MAX"))
    p.add_argument("--settle", type=float, default=5.0, help="tracking_settle_time (s)")
    args = p.parse_args()
    if args.episodes < 1 or args.tau <= 0 or args.control_period <= 0 or args.episode_seconds <= 0:
        p.error("--episodes, --tau, --control-period and --episode-seconds must be positive")
    if args.resample[0] <= 0 or args.resample[1] < args.resample[0]:
        p.error("--resample MIN MAX needs 0 < MIN <= MAX")
    r = simulate(args)
    for key in ("all", "settled"):
        if key in r:
            print(f"exact tracker, {key} steps: tracking_rmse_speed {r[key][0]:.4f} m/s, "
                  f"tracking_rmse_yaw_rate {r[key][1]:.4f} rad/s")


if __name__ == "__main__":
    main()
