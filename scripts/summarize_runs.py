#!/usr/bin/python3
"""Summarizes the runs of scripts/reproduce_thesis.sh: per run the group's metric, per variant the median and
the range over seeds (worst to best).

  summarize_runs.py OUT [--output OUT/summary.md]

Reads OUT/manifest.tsv (group, config set, label, run id, ...) and every OUT/<config set>/<run id>/seed_<S>/
with checkpoints/final.ckpt (complete runs; incomplete ones are listed as such), from its episodes.csv and
evaluations.csv (as written by `train`) and eval100.txt (a 100-episode `evaluate`, swimmer groups).

Metrics:
  cartpole  solved: the training episode that completes the first 100-episode window whose mean return is
            >= 195 (gym's CartPole-v0 criterion, exploration included); "-" if never. The median counts an
            unsolved seed as later than any solved one. final: the last deterministic evaluation.
  pendulum  eval>=-200: episodes trained at the first deterministic evaluation with mean >= -200 (so its
            resolution is the config's eval_every); train10>=-200: the episode completing the first
            10-episode window of training returns with mean >= -200; final: the last evaluation.
  swimmer, ppo_std, ablation, snakes, std_snake5, std_snake6
            final: the last deterministic evaluation (trainer.eval_episodes of the config); eval100: the
            100-episode deterministic evaluation of the final checkpoint; best: the best evaluation during
            training; train100: mean training return of the last 100 episodes.
  ppo_std, std_snake5, std_snake6 also
            steps90: training steps at the first deterministic evaluation reaching 90% of the run's final
            one (its resolution is the config's eval_every).
Standard library only.
"""
import argparse
import csv
import math
import os
import re
import statistics
import sys

GROUP_ORDER = ["cartpole", "pendulum", "swimmer", "ppo_std", "ablation", "snakes", "std_snake5", "std_snake6"]
CONFIG_ORDER = ["thesis", "ours"]


def read_csv(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def first_window(returns, episodes, window, threshold):
    """Episode completing the first `window`-episode window with mean >= threshold, or None."""
    s = 0.0
    for i, r in enumerate(returns):
        s += r
        if i >= window:
            s -= returns[i - window]
        if i + 1 >= window and s / window >= threshold:
            return episodes[i]
    return None


def run_metrics(group, d):
    eps = read_csv(os.path.join(d, "episodes.csv"))
    evs = read_csv(os.path.join(d, "evaluations.csv"))
    returns = [float(e["return"]) for e in eps]
    ep_ids = [int(e["episode"]) for e in eps]
    ep_steps = [int(e["step"]) for e in eps]
    ev_steps = [int(e["step"]) for e in evs]
    ev_means = [float(e["mean_return"]) for e in evs]
    m = {
        "episodes": len(eps),
        "steps": ep_steps[-1] if ep_steps else 0,
        "final": ev_means[-1] if ev_means else None,
        "final_n": int(evs[-1]["episodes"]) if evs else 0,
        "best": max(ev_means) if ev_means else None,
        "wall_s": float(eps[-1]["wall_s"]) if eps else None,
    }
    if group == "cartpole":
        m["solved"] = first_window(returns, ep_ids, 100, 195.0)
        m["best100"] = max((statistics.fmean(returns[i - 100:i]) for i in range(100, len(returns) + 1)),
                           default=None)
    elif group == "pendulum":
        m["eval200"] = None
        for st, mean in zip(ev_steps, ev_means):
            if mean >= -200.0:
                m["eval200"] = sum(1 for s in ep_steps if s <= st)
                break
        m["train10"] = first_window(returns, ep_ids, 10, -200.0)
    else:
        m["train100"] = statistics.fmean(returns[-100:]) if returns else None
        m["steps90"] = None
        if ev_means and ev_means[-1] > 0:
            m["steps90"] = next(st for st, mean in zip(ev_steps, ev_means) if mean >= 0.9 * ev_means[-1])
        m["eval100"] = None
        try:
            with open(os.path.join(d, "eval100.txt")) as f:
                mm = re.search(r"^mean_return:\s*(\S+)", f.read(), re.M)
                if mm:
                    m["eval100"] = float(mm.group(1))
        except FileNotFoundError:
            pass
    return m


# Per group: (key, column title, kind) with kind "episode" (None = never; median counts it as +inf) or "value".
METRICS = {
    "cartpole": [
        ("solved", "solved at episode (100-mean >= 195)", "episode"),
        ("best100", "best 100-episode training mean", "value"),
        ("final", "final eval", "value"),
    ],
    "pendulum": [
        ("eval200", "first eval >= -200 (episodes)", "episode"),
        ("train10", "train 10-mean >= -200 (episode)", "episode"),
        ("final", "final eval", "value"),
    ],
    "swimmer": [
        ("final", "final eval", "value"),
        ("eval100", "eval100 (final ckpt)", "value"),
        ("best", "best eval", "value"),
        ("train100", "train mean, last 100 ep", "value"),
    ],
}
METRICS["ablation"] = METRICS["swimmer"]
METRICS["snakes"] = METRICS["swimmer"]
METRICS["ppo_std"] = METRICS["swimmer"] + [("steps90", "steps to 90% of the final eval", "steps")]
METRICS["std_snake5"] = METRICS["ppo_std"]
METRICS["std_snake6"] = METRICS["ppo_std"]


def fmt(v, kind):
    if v is None:
        return "never" if kind == "episode" else "-"
    if kind in ("episode", "steps"):
        return str(int(v))
    return f"{v:.1f}"


def value_range(values, kind):
    """worst - best over the seeds: min - max of a value (higher is better), max - min of steps."""
    vals = [v for v in values if v is not None]
    if kind == "episode" or not vals:
        return "-"
    lo, hi = min(vals), max(vals)
    return f"{fmt(hi, kind)} - {fmt(lo, kind)}" if kind == "steps" else f"{fmt(lo, kind)} - {fmt(hi, kind)}"


def median(values, kind):
    if kind == "episode":
        vals = [math.inf if v is None else v for v in values]
        if not vals:
            return "-"
        med = statistics.median(vals)
        hit = sum(1 for v in values if v is not None)
        return ("never" if math.isinf(med) else f"{med:g}") + f" ({hit}/{len(values)})"
    vals = [v for v in values if v is not None]
    if not vals:
        return "-"
    return f"{statistics.median(vals):.0f}" if kind == "steps" else f"{statistics.median(vals):.1f}"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="run root of reproduce_thesis.sh (holds manifest.tsv)")
    p.add_argument("--output", default=None, help="Markdown file to write (default OUT/summary.md)")
    args = p.parse_args()
    manifest = read_csv_tsv(os.path.join(args.out, "manifest.tsv"))
    if not manifest:
        sys.exit(f"summarize_runs: no manifest.tsv in {args.out}")

    lines = ["# Thesis reproduction: summary", "",
             f"Run root: `{os.path.abspath(args.out)}`. Per run the metric, per variant the median over the "
             "complete seeds (episode metrics: (seeds that got there / seeds); a seed that never got there counts "
             "as later than any that did).", ""]
    for group in GROUP_ORDER:
        for cs in CONFIG_ORDER:
            rows = [r for r in manifest if r["group"] == group and r["configs"] == cs]
            per_variant = []
            for r in rows:
                base = os.path.join(args.out, cs, r["run_id"])
                seeds = {}
                incomplete = []
                if os.path.isdir(base):
                    for name in os.listdir(base):
                        mm = re.fullmatch(r"seed_(\d+)", name)
                        if not mm:
                            continue
                        d = os.path.join(base, name)
                        if os.path.isfile(os.path.join(d, "checkpoints", "final.ckpt")):
                            seeds[int(mm.group(1))] = run_metrics(group, d)
                        else:
                            incomplete.append(int(mm.group(1)))
                per_variant.append((r, seeds, sorted(incomplete)))
            if not any(s for _, s, _ in per_variant):
                continue
            all_seeds = sorted({k for _, s, _ in per_variant for k in s})
            lines += [f"## {group}, {cs} configs", ""]
            for key, title, kind in METRICS[group]:
                lines.append(f"**{title}**")
                lines.append("")
                lines.append("| variant | config | " + " | ".join(f"seed {k}" for k in all_seeds)
                             + " | median | worst - best |")
                lines.append("|---|---|" + "---|" * len(all_seeds) + "---|---|")
                for r, seeds, _ in per_variant:
                    if not seeds:
                        continue
                    cfg = f"`{r['config']}`" + (f" `--set {r['sets']}`" if r["sets"] else "")
                    cells = [fmt(seeds[k][key], kind) if k in seeds else "n/a" for k in all_seeds]
                    values = [seeds[k][key] for k in sorted(seeds)]
                    lines.append(f"| {r['label']} | {cfg} | " + " | ".join(cells) + " | " + median(values, kind)
                                 + " | " + value_range(values, kind) + " |")
                lines.append("")
            info = []
            for r, seeds, incomplete in per_variant:
                if seeds:
                    k0 = min(seeds)
                    walls = [s["wall_s"] for s in seeds.values() if s["wall_s"] is not None]
                    info.append(f"{r['label']}: {seeds[k0]['episodes']} episodes / {seeds[k0]['steps']} steps "
                                f"(seed {k0}), final eval over {seeds[k0]['final_n']} episodes, "
                                f"train wall {statistics.median(walls):.0f} s median" if walls else "")
                if incomplete:
                    info.append(f"{r['label']}: incomplete seeds {incomplete}")
                if not seeds and not incomplete:
                    info.append(f"{r['label']}: not run")
            lines.append("Runs: " + "; ".join(i for i in info if i) + ".")
            lines.append("")
    text = "\n".join(lines)
    print(text)
    with open(args.output or os.path.join(args.out, "summary.md"), "w") as f:
        f.write(text)


def read_csv_tsv(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f, delimiter="\t"))
    except FileNotFoundError:
        return []


if __name__ == "__main__":
    main()
