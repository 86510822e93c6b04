#!/usr/bin/env bash
# Reproduces the thesis's experiments over several seeds, with the thesis's hyperparameters
# (config/thesis/) and with ours (config/), then draws the learning curves and a summary table.
#
#   scripts/reproduce_thesis.sh [--groups cartpole,pendulum,swimmer,ppo_std] [--configs thesis|ours|both]
#                               [--seeds 1,2,3,4,5] [--out DIR] [--bin DIR] [--config-dir DIR]
#                               [--jobs N] [--eval100 | --no-eval100] [--plot-only]
#
# Groups (variant labels in brackets; "ours" = config/ with --set overrides where the thesis had a variant):
#   cartpole  DQN plain vs DQN with double DQN + dueling + prioritized replay        [dqn_plain, dqn_ext]
#             thesis: thesis/dqn_plain_cartpole.yaml, thesis/dqn_cartpole.yaml
#             ours:   dqn_cartpole.yaml with agent.{double_dqn,dueling,prioritized}=false, dqn_cartpole.yaml
#   pendulum  DQN (11 torque bins) vs DDPG (OU) vs DDPG with parameter noise        [dqn, ddpg, ddpg_param]
#             thesis: thesis/dqn_pendulum.yaml, thesis/ddpg_pendulum.yaml, thesis/ddpg_param_noise_pendulum.yaml
#             ours:   dqn_pendulum.yaml, ddpg_pendulum.yaml, ddpg_pendulum.yaml with agent.noise=param
#   swimmer   DDPG vs PPO                                                             [ddpg, ppo]
#             thesis: thesis/ddpg_swimmer.yaml, thesis/ppo_swimmer.yaml; ours: ddpg_swimmer.yaml, ppo_swimmer.yaml
#   ppo_std   PPO policy-std modes on the swimmer     [learned, fixed, uniform, normal; ours also adaptive, morph, morph_schedule]
#             thesis: thesis/ppo_{,fixed_,uniform_,normal_}swimmer.yaml
#             ours:   ppo_swimmer.yaml with agent.std_mode=fixed|uniform|normal|adaptive|morph (learned is its
#                     default), and morph_schedule (morph with agent.morph_drive=schedule, 0.3 to 0); adaptive
#                     and morph are the thesis's proposed future work
# Beyond the thesis (ours only, not in the default --groups):
#   ablation  ppo_swimmer.yaml and one change at a time: gamma 0.99, GAE lambda 0.95, no observation
#             normalization, no reward normalization, 32x32 networks, learning-rate annealing, one env
#             [default, gamma_0.99, lambda_0.95, no_obs_norm, no_reward_norm, net_32x32, anneal_lr, one_env]
#   snakes    PPO (ppo_swimmer.yaml) against the open-loop wave (wave_swimmer.yaml) on the 3-link swimmer
#             and the 5- and 6-link snakes of urdf/ [ppo_swimmer3, wave_swimmer3, ppo_snake5, wave_snake5, ...]
#   std_snake5, std_snake6  ppo_std's six modes (ours) on urdf/snake5.urdf and urdf/snake6.urdf
#             [learned, fixed, uniform, normal, adaptive, morph, morph_schedule]
# Identical runs are shared: the swimmer group's PPO is ppo_std's "learned", ablation's "default" and
# snakes' "ppo_swimmer3" (same directory).
# Each run trains for its config's own budget (trainer.total_steps / total_episodes).
#
# Layout: OUT/<thesis|ours>/<run id>/seed_<S>/ (train's config.yaml, episodes.csv, evaluations.csv,
# checkpoints/final.ckpt, plus train.log, command.txt and, for the swimmer and snake groups, eval100.txt: a
# 100-episode deterministic `evaluate` of the final checkpoint). OUT/manifest.tsv maps groups to runs.
# Resumable: a run whose checkpoints/final.ckpt exists is skipped; an incomplete one is redone (--force).
# Afterwards: docs/images/thesis_<group>_<thesis|ours>.png (scripts/plot_progress.py: mean over seeds and a
# min-max band; for ppo_std and std_* also ..._eval.png, the deterministic evaluations) and OUT/summary.md
# (scripts/summarize_runs.py), also printed.
#
# Options:
#   --groups LIST     comma-separated groups (default: the thesis's four, cartpole,pendulum,swimmer,ppo_std)
#   --configs SET     thesis, ours or both (default both)
#   --seeds LIST      comma-separated seeds (default 1,2,3,4,5)
#   --out DIR         run root (default runs/thesis, relative to the current directory)
#   --bin DIR         directory holding `train` and `evaluate` (default $SNAKE_RL_BIN, else the package's
#                     devel/lib/snake_rl)
#   --config-dir DIR  directory holding the YAMLs and thesis/ (default the package's config/)
#   --jobs N          runs in parallel (default 1); with N > 1 each run gets trainer.threads=1
#   --eval100         (default) after training, a 100-episode `evaluate` of each swimmer run's final.ckpt
#   --no-eval100      skip the 100-episode evaluation of the swimmer groups' final checkpoints
#   --plot-only       no training: only draw the curves and write the summary from what is on disk
#   --images DIR      where the PNGs go (default the package's docs/images)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY=/usr/bin/python3

GROUPS_ARG="cartpole,pendulum,swimmer,ppo_std"
CONFIGS="both"
SEEDS_ARG="1,2,3,4,5"
OUT="runs/thesis"
BIN="${SNAKE_RL_BIN:-$ROOT/devel/lib/snake_rl}"
CONFIG_DIR="$ROOT/config"
IMAGES="$ROOT/docs/images"
JOBS=1
EVAL100=1
PLOT_ONLY=0

usage() { sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; }
die() { echo "reproduce_thesis: $*" >&2; exit 2; }
log() { printf '[reproduce_thesis %s] %s\n' "$(date +%H:%M:%S)" "$*" >&2; }

while [ $# -gt 0 ]; do
  case "$1" in
    --groups) GROUPS_ARG="${2:?--groups needs a value}"; shift 2 ;;
    --configs) CONFIGS="${2:?--configs needs a value}"; shift 2 ;;
    --seeds) SEEDS_ARG="${2:?--seeds needs a value}"; shift 2 ;;
    --out) OUT="${2:?--out needs a value}"; shift 2 ;;
    --bin) BIN="${2:?--bin needs a value}"; shift 2 ;;
    --config-dir) CONFIG_DIR="${2:?--config-dir needs a value}"; shift 2 ;;
    --images) IMAGES="${2:?--images needs a value}"; shift 2 ;;
    --jobs) JOBS="${2:?--jobs needs a value}"; shift 2 ;;
    --eval100) EVAL100=1; shift ;;
    --no-eval100) EVAL100=0; shift ;;
    --plot-only) PLOT_ONLY=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

case "$CONFIGS" in
  thesis) CONFIG_SETS=(thesis) ;;
  ours) CONFIG_SETS=(ours) ;;
  both) CONFIG_SETS=(thesis ours) ;;
  *) die "--configs must be thesis, ours or both, not '$CONFIGS'" ;;
esac
IFS=',' read -r -a GROUPS_LIST <<<"$GROUPS_ARG"
IFS=',' read -r -a SEEDS <<<"$SEEDS_ARG"
for g in "${GROUPS_LIST[@]}"; do
  case "$g" in cartpole|pendulum|swimmer|ppo_std|ablation|snakes|std_snake5|std_snake6) ;; *) die "unknown group '$g'" ;; esac
done
for s in "${SEEDS[@]}"; do [[ "$s" =~ ^[0-9]+$ ]] || die "seed '$s' is not a non-negative integer"; done
[[ "$JOBS" =~ ^[1-9][0-9]*$ ]] || die "--jobs must be a positive integer"
[ -d "$CONFIG_DIR/thesis" ] || die "no thesis/ in config dir '$CONFIG_DIR'"
if [ "$PLOT_ONLY" -eq 0 ]; then
  [ -x "$BIN/train" ] || die "no train binary in '$BIN' (build it, or pass --bin / set SNAKE_RL_BIN)"
  [ -x "$BIN/evaluate" ] || die "no evaluate binary in '$BIN'"
fi
mkdir -p "$OUT" "$IMAGES"
OUT="$(cd "$OUT" && pwd)"

# The morph mode with its schedule drive: the uniform weight from 0.3 down to 0 over the run.
MORPH_SCHEDULE="agent.std_mode=morph agent.morph_drive=schedule agent.morph_weight_init=0.3 agent.morph_weight_final=0.0"
# The experiments: group|config set|label|run id|algorithm|env|config file (relative to CONFIG_DIR)|--set overrides.
# The run id names the directory: rows with the same config set and run id are the same runs.
VARIANTS=(
  "cartpole|thesis|dqn_plain|dqn_plain_cartpole|dqn|cartpole|thesis/dqn_plain_cartpole.yaml|"
  "cartpole|thesis|dqn_ext|dqn_cartpole|dqn|cartpole|thesis/dqn_cartpole.yaml|"
  "cartpole|ours|dqn_plain|dqn_plain_cartpole|dqn|cartpole|dqn_cartpole.yaml|agent.double_dqn=false agent.dueling=false agent.prioritized=false"
  "cartpole|ours|dqn_ext|dqn_cartpole|dqn|cartpole|dqn_cartpole.yaml|"
  "pendulum|thesis|dqn|dqn_pendulum|dqn|pendulum|thesis/dqn_pendulum.yaml|"
  "pendulum|thesis|ddpg|ddpg_pendulum|ddpg|pendulum|thesis/ddpg_pendulum.yaml|"
  "pendulum|thesis|ddpg_param|ddpg_param_noise_pendulum|ddpg|pendulum|thesis/ddpg_param_noise_pendulum.yaml|"
  "pendulum|ours|dqn|dqn_pendulum|dqn|pendulum|dqn_pendulum.yaml|"
  "pendulum|ours|ddpg|ddpg_pendulum|ddpg|pendulum|ddpg_pendulum.yaml|"
  "pendulum|ours|ddpg_param|ddpg_param_noise_pendulum|ddpg|pendulum|ddpg_pendulum.yaml|agent.noise=param"
  "swimmer|thesis|ddpg|ddpg_swimmer|ddpg|swimmer|thesis/ddpg_swimmer.yaml|"
  "swimmer|thesis|ppo|ppo_swimmer|ppo|swimmer|thesis/ppo_swimmer.yaml|"
  "swimmer|ours|ddpg|ddpg_swimmer|ddpg|swimmer|ddpg_swimmer.yaml|"
  "swimmer|ours|ppo|ppo_swimmer|ppo|swimmer|ppo_swimmer.yaml|"
  "ppo_std|thesis|learned|ppo_swimmer|ppo|swimmer|thesis/ppo_swimmer.yaml|"
  "ppo_std|thesis|fixed|ppo_fixed_swimmer|ppo|swimmer|thesis/ppo_fixed_swimmer.yaml|"
  "ppo_std|thesis|uniform|ppo_uniform_swimmer|ppo|swimmer|thesis/ppo_uniform_swimmer.yaml|"
  "ppo_std|thesis|normal|ppo_normal_swimmer|ppo|swimmer|thesis/ppo_normal_swimmer.yaml|"
  "ppo_std|ours|learned|ppo_swimmer|ppo|swimmer|ppo_swimmer.yaml|"
  "ppo_std|ours|fixed|ppo_fixed_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.std_mode=fixed"
  "ppo_std|ours|uniform|ppo_uniform_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.std_mode=uniform"
  "ppo_std|ours|normal|ppo_normal_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.std_mode=normal"
  "ppo_std|ours|adaptive|ppo_adaptive_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.std_mode=adaptive"
  "ppo_std|ours|morph|ppo_morph_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.std_mode=morph"
  "ppo_std|ours|morph_schedule|ppo_morph_schedule_swimmer|ppo|swimmer|ppo_swimmer.yaml|$MORPH_SCHEDULE"
  "ablation|ours|default|ppo_swimmer|ppo|swimmer|ppo_swimmer.yaml|"
  "ablation|ours|gamma_0.99|ppo_gamma099_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.gamma=0.99"
  "ablation|ours|lambda_0.95|ppo_lambda095_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.gae_lambda=0.95"
  "ablation|ours|no_obs_norm|ppo_no_obs_norm_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.normalize_observations=false"
  "ablation|ours|no_reward_norm|ppo_no_reward_norm_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.normalize_reward=false"
  "ablation|ours|net_32x32|ppo_net32_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.actor_hidden_sizes=[32,32] agent.critic_hidden_sizes=[32,32]"
  "ablation|ours|anneal_lr|ppo_anneal_swimmer|ppo|swimmer|ppo_swimmer.yaml|agent.anneal_lr=true"
  "ablation|ours|one_env|ppo_one_env_swimmer|ppo|swimmer|ppo_swimmer.yaml|trainer.num_envs=1"
  "snakes|ours|ppo_swimmer3|ppo_swimmer|ppo|swimmer|ppo_swimmer.yaml|"
  "snakes|ours|wave_swimmer3|wave_swimmer|wave|swimmer|wave_swimmer.yaml|"
  "snakes|ours|ppo_snake5|ppo_snake5|ppo|$ROOT/urdf/snake5.urdf|ppo_swimmer.yaml|"
  "snakes|ours|wave_snake5|wave_snake5|wave|$ROOT/urdf/snake5.urdf|wave_swimmer.yaml|"
  "snakes|ours|ppo_snake6|ppo_snake6|ppo|$ROOT/urdf/snake6.urdf|ppo_swimmer.yaml|"
  "snakes|ours|wave_snake6|wave_snake6|wave|$ROOT/urdf/snake6.urdf|wave_swimmer.yaml|"
)
for robot in snake5 snake6; do
  VARIANTS+=("std_$robot|ours|learned|ppo_$robot|ppo|$ROOT/urdf/$robot.urdf|ppo_swimmer.yaml|")
  for mode in fixed uniform normal adaptive morph; do
    VARIANTS+=("std_$robot|ours|$mode|ppo_${mode}_$robot|ppo|$ROOT/urdf/$robot.urdf|ppo_swimmer.yaml|agent.std_mode=$mode")
  done
  VARIANTS+=("std_$robot|ours|morph_schedule|ppo_morph_schedule_$robot|ppo|$ROOT/urdf/$robot.urdf|ppo_swimmer.yaml|$MORPH_SCHEDULE")
done

# The manifest (all groups, whatever was asked this time) lets summarize_runs.py find every run on disk.
{
  printf 'group\tconfigs\tlabel\trun_id\tconfig\tsets\n'
  for v in "${VARIANTS[@]}"; do
    IFS='|' read -r g c label id _alg _env cfg sets <<<"$v"
    printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$g" "$c" "$label" "$id" "$cfg" "$sets"
  done
} >"$OUT/manifest.tsv"

# trainer.total_steps / total_episodes of a config, as train's --steps / --episodes (the CLI needs one).
budget_args() {
  awk '
    /^[^ #]/ { in_trainer = ($0 ~ /^trainer:/) }
    in_trainer && $1 == "total_steps:" { steps = $2 }
    in_trainer && $1 == "total_episodes:" { episodes = $2 }
    END {
      if (steps + 0 > 0) printf "--steps %d ", steps
      if (episodes + 0 > 0) printf "--episodes %d ", episodes
    }' "$1"
}

is_complete() { [ -f "$1/checkpoints/final.ckpt" ]; }

# One run: train (unless complete), then, for the swimmer, the 100-episode evaluation.
run_one() {
  local dir="$1" alg="$2" env="$3" cfg="$4" sets="$5" seed="$6" eval100="$7"
  local args=(--algorithm "$alg" --env "$env" --config "$cfg" --seed "$seed" --out "$dir" --quiet)
  local budget
  budget="$(budget_args "$cfg")"
  [ -n "$budget" ] || { echo "no trainer budget in $cfg" >&2; return 1; }
  # shellcheck disable=SC2206
  args+=($budget)
  local s
  for s in $sets; do args+=(--set "$s"); done
  # Parallel runs take one core each: a config's own threads (PPO's two envs on two threads) would only
  # oversubscribe the cores. Results do not depend on the thread count.
  if [ "$JOBS" -gt 1 ]; then args+=(--set trainer.threads=1); fi
  if ! is_complete "$dir"; then
    # --force: the directory holds at least our command.txt and train.log (and an incomplete run's files).
    args+=(--force)
    mkdir -p "$dir"
    printf '%q ' "$BIN/train" "${args[@]}" >"$dir/command.txt"
    echo >>"$dir/command.txt"
    local t0=$SECONDS
    if ! "$BIN/train" "${args[@]}" >"$dir/train.log" 2>&1; then
      log "FAILED: $dir (see $dir/train.log)"
      return 1
    fi
    log "done: $dir ($((SECONDS - t0)) s)"
  fi
  if [ "$eval100" -eq 1 ] && [ ! -s "$dir/eval100.txt" ]; then
    if "$BIN/evaluate" --checkpoint "$dir/checkpoints/final.ckpt" --episodes 100 >"$dir/eval100.tmp.txt" 2>&1; then
      mv "$dir/eval100.tmp.txt" "$dir/eval100.txt"
      log "eval100: $dir: $(grep mean_return "$dir/eval100.txt")"
    else
      log "FAILED: 100-episode evaluation of $dir"
      return 1
    fi
  fi
}

T_START=$SECONDS
FAILED=0
if [ "$PLOT_ONLY" -eq 0 ]; then
  # Job list: group, config set, seed, variant (seed-major inside a group, so a cut-short group still has
  # every variant on its first seeds). Shared runs are listed once.
  declare -A SEEN=()
  JOBS_LIST=()
  for g in "${GROUPS_LIST[@]}"; do
    for c in "${CONFIG_SETS[@]}"; do
      for seed in "${SEEDS[@]}"; do
        for v in "${VARIANTS[@]}"; do
          IFS='|' read -r vg vc label id alg env cfg sets <<<"$v"
          [ "$vg" = "$g" ] || continue
          [ "$vc" = "$c" ] || continue
          dir="$OUT/$c/$id/seed_$seed"
          [ -z "${SEEN[$dir]:-}" ] || continue
          SEEN[$dir]=1
          [ -f "$CONFIG_DIR/$cfg" ] || die "missing config $CONFIG_DIR/$cfg"
          e100=0
          case "$g" in swimmer|ppo_std|ablation|snakes|std_*) [ "$EVAL100" -eq 0 ] || e100=1 ;; esac
          JOBS_LIST+=("$dir|$alg|$env|$CONFIG_DIR/$cfg|$sets|$seed|$e100")
        done
      done
    done
  done
  n_skip=0
  for j in "${JOBS_LIST[@]}"; do is_complete "${j%%|*}" && n_skip=$((n_skip + 1)); done
  log "${#JOBS_LIST[@]} runs (${n_skip} already complete), $JOBS at a time, bin $BIN, configs $CONFIG_DIR, out $OUT"
  running=0
  for j in "${JOBS_LIST[@]}"; do
    IFS='|' read -r dir alg env cfg sets seed e100 <<<"$j"
    if [ "$JOBS" -eq 1 ]; then
      run_one "$dir" "$alg" "$env" "$cfg" "$sets" "$seed" "$e100" || FAILED=$((FAILED + 1))
      continue
    fi
    while [ "$running" -ge "$JOBS" ]; do
      wait -n || FAILED=$((FAILED + 1))
      running=$((running - 1))
    done
    is_complete "$dir" || log "start: $dir"
    run_one "$dir" "$alg" "$env" "$cfg" "$sets" "$seed" "$e100" &
    running=$((running + 1))
  done
  while [ "$running" -gt 0 ]; do
    wait -n || FAILED=$((FAILED + 1))
    running=$((running - 1))
  done
  log "training finished in $((SECONDS - T_START)) s, $FAILED failed"
fi

# Curves: per group and config set, every complete seed found on disk.
plot_opts() {
  case "$1" in
    cartpole) echo "--smooth 100 --hline 195" ;;  # the 100-episode mean is the solved criterion itself
    pendulum) echo "--smooth 10 --hline -200" ;;
    snakes|std_*) echo "--smooth 20" ;;  # other bodies: no one bar
    *) echo "--smooth 20 --hline 360" ;;
  esac
}
for g in "${GROUPS_LIST[@]}"; do
  for c in "${CONFIG_SETS[@]}"; do
    group_args=()
    for v in "${VARIANTS[@]}"; do
      IFS='|' read -r vg vc label id _alg _env _cfg _sets <<<"$v"
      [ "$vg" = "$g" ] || continue
      [ "$vc" = "$c" ] || continue
      dirs=""
      for d in "$OUT/$c/$id"/seed_*; do
        is_complete "$d" && dirs+="$d,"
      done
      [ -n "$dirs" ] && group_args+=(--group "$label=${dirs%,}")
    done
    if [ ${#group_args[@]} -eq 0 ]; then
      log "no complete runs for $g / $c: no plot"
      continue
    fi
    png="$IMAGES/thesis_${g}_${c}.png"
    # shellcheck disable=SC2046
    "$PY" "$ROOT/scripts/plot_progress.py" "${group_args[@]}" -o "$png" --metric episodes $(plot_opts "$g") \
      --title "$g, $c configs: training episode return (mean over seeds, band min-max)" >/dev/null
    log "plot: $png"
    # The std-mode groups compare exploration: their deterministic evaluations too (exploring training returns
    # understate the modes that explore more).
    case "$g" in
      ppo_std|std_*)
        "$PY" "$ROOT/scripts/plot_progress.py" "${group_args[@]}" -o "${png%.png}_eval.png" --metric evaluations \
          --title "$g, $c configs: deterministic evaluation (mean over seeds, band min-max)" >/dev/null
        log "plot: ${png%.png}_eval.png"
        ;;
    esac
  done
done

"$PY" "$ROOT/scripts/summarize_runs.py" "$OUT" --output "$OUT/summary.md"
log "summary: $OUT/summary.md; total $((SECONDS - T_START)) s"
[ "$FAILED" -eq 0 ]
