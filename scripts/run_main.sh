#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job: `roslaunch snake_rl train.launch` trains PPO on
# the MuJoCo swimmer headless (sim node + policy node under a ROS master that roslaunch starts), then
# prints the final deterministic evaluation, the run directory and the learning-curve PNG.
#   SNAKE_RL_STEPS   training steps (default 300000: a few minutes on 2 cores)
#   SNAKE_RL_SEED    run seed (default 1)
# Extra arguments go to roslaunch (e.g. algorithm:=ddpg rviz:=true).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

snake_rl_setup
steps="${SNAKE_RL_STEPS:-300000}"
seed="${SNAKE_RL_SEED:-1}"
runs="$SNAKE_RL_ROOT/runs/main"
mkdir -p "$runs"
before=$(ls -1 "$runs" 2>/dev/null | sort)

snake_rl_log "training: roslaunch snake_rl train.launch total_steps:=$steps seed:=$seed (headless)"
roslaunch snake_rl train.launch total_steps:="$steps" seed:="$seed" exit_when_done:=true run_dir:="$runs" "$@"

run=$(comm -13 <(echo "$before") <(ls -1 "$runs" | sort) | tail -n 1)
[ -n "$run" ] || { snake_rl_log "no new run directory in $runs"; exit 1; }
dir="$runs/$run"
final=$(tail -n 1 "$dir/evaluations.csv")
IFS=, read -r at mean std episodes _ <<<"$final"
png="$dir/learning_curve.png"
/usr/bin/python3 "$SNAKE_RL_ROOT/scripts/plot_progress.py" "$dir" -o "$png" --label "$run" --hline 360 \
  --title "snake_rl: $run" >/dev/null || png="(plot failed)"
echo
echo "score:          mean return $mean +- $std over $episodes deterministic episodes after $at steps"
echo "run dir:        $dir"
echo "learning curve: $png"
echo "checkpoint:     $dir/checkpoints/final.ckpt"
echo "evaluate again: rosrun snake_rl evaluate --checkpoint $dir/checkpoints/final.ckpt --episodes 100"
