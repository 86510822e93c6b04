#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job: `roslaunch snake_rl train.launch` trains PPO on
# the MuJoCo swimmer headless (sim node + policy node under a ROS master that roslaunch starts; the learner
# logs a progress line every 5 s), then prints the final deterministic evaluation, the run directory and the
# learning-curve PNG. Exits 0 only if the run finished (its result.yaml says `state: done`).
#   SNAKE_RL_STEPS   training steps (default 300000: about a minute and a half on 2 cores)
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
new_run() { comm -13 <(echo "$before") <(ls -1 "$runs" | sort) | tail -n 1; }

snake_rl_log "training: roslaunch snake_rl train.launch total_steps:=$steps seed:=$seed (headless)"
# The learner writes RUN/result.yaml when the run ends; then the launch is shut down as Ctrl-C would (roslaunch
# handles SIGINT and SIGTERM itself), so its sims stop cleanly and nothing reports a death.
roslaunch snake_rl train.launch total_steps:="$steps" seed:="$seed" run_dir:="$runs" "$@" &
launch_pid=$!
trap 'kill -INT "$launch_pid" 2>/dev/null || true; wait "$launch_pid" 2>/dev/null || true; exit 130' INT TERM
run=""
learner_seen=0
while kill -0 "$launch_pid" 2>/dev/null; do
  [ -n "$run" ] || run=$(new_run)
  if [ -n "$run" ] && [ -f "$runs/$run/result.yaml" ]; then
    break
  fi
  # A learner that dies without a result (a crash, a failed start) would leave roslaunch and its sims running.
  if pgrep -P "$launch_pid" -f snake_policy >/dev/null 2>&1; then
    learner_seen=1
  elif [ "$learner_seen" -eq 1 ]; then
    sleep 2  # it may have written result.yaml just before it exited
    [ -n "$run" ] || run=$(new_run)
    [ -n "$run" ] && [ -f "$runs/$run/result.yaml" ] && break
    snake_rl_log "the learner (snake_policy) exited without a result; ending the launch"
    break
  fi
  sleep 1
done
kill -INT "$launch_pid" 2>/dev/null || true
wait "$launch_pid" 2>/dev/null || true
trap - INT TERM

[ -n "$run" ] || run=$(new_run)
[ -n "$run" ] || { snake_rl_log "training failed: the learner made no run directory in $runs"; exit 1; }
dir="$runs/$run"
result="$dir/result.yaml"
if [ ! -f "$result" ]; then
  snake_rl_log "training failed: roslaunch ended before the run did (no $result); see the log above"
  exit 1
fi
if ! grep -q '^state: done$' "$result"; then
  snake_rl_log "training failed: $(grep '^error:' "$result" || cat "$result")"
  exit 1
fi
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
