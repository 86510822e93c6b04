#!/usr/bin/env bash
# Adaptation to the water, measured: a policy trained in randomized water (config/ppo_swimmer_changing_water.yaml)
# against specialists trained in exactly one fluid each, every policy evaluated in fixed test fluids.
#
#   scripts/reproduce_adaptation.sh     (environment variables below; nothing to pass)
#
# The test fluids are factors on the nominal viscosity 0.1 and density 4000: SNAKE_RL_SETTINGS, a list of
# name:viscosity_factor:density_factor (default: v0.25:0.25:1 v4:4:1 d0.5:1:0.5 d2:1:2 v0.5d1.5:0.5:1.5
# v2d0.7:2:0.7, spanning 0.25x to 4x the viscosity and 0.5x to 2x the density). The training distribution
# draws factors continuously from those ranges, so these exact settings were never the training fluid of an
# episode. For each robot and seed:
#   - randomized: train with config/ppo_swimmer_changing_water.yaml;
#   - specialist <setting>: config/ppo_swimmer.yaml with env_options.viscosity/density set to the setting
#     (and env_options.history as the randomized policy's, SNAKE_RL_SPECIALIST_HISTORY, default 0: the
#     plain specialist);
#   - nominal: the default config/ppo_swimmer.yaml (the nominal fluid's specialist), evaluated everywhere.
# Every final checkpoint is evaluated with `evaluate --episodes N` in each test fluid with randomization off.
# The swimmer's return is its forward speed summed over the episode (minus a control cost of about 1e-4 of
# it), so the ratio of two mean returns over the same episode length is the ratio of their speeds.
#
#   SNAKE_RL_ROBOTS="swimmer urdf/snake5.urdf"  robots (an env name or a URDF path; default both)
#   SNAKE_RL_SEEDS="1 2 3 4 5"                  seeds
#   SNAKE_RL_STEPS=N                            every run's budget (default: the configs' own, 2M randomized, 1M)
#   SNAKE_RL_RANDOMIZED_STEPS=N                 the randomized policy's budget alone (default: SNAKE_RL_STEPS)
#   SNAKE_RL_EPISODES=100                       evaluation episodes per checkpoint and fluid
#   SNAKE_RL_SPECIALISTS=1                      0: skip the per-setting specialists (randomized and nominal only)
#   SNAKE_RL_OUT=runs/adaptation                where runs go; a run with checkpoints/final.ckpt is kept
#   SNAKE_RL_BIN=DIR                            the train and evaluate binaries (default: the devel space's)
#
# Output: OUT/<robot>/<policy>/seed_<S>/ (a train run), OUT/<robot>/<policy>/seed_<S>/eval_<setting>.txt, and
# OUT/summary.md: per robot and setting, the median over seeds of each policy's mean return, and the
# randomized policy's ratio to the specialist (the target: >= 0.9 in every setting).
set -euo pipefail
# shellcheck source=common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
export PATH="/usr/bin:/bin:$PATH"

robots="${SNAKE_RL_ROBOTS:-swimmer urdf/snake5.urdf}"
seeds="${SNAKE_RL_SEEDS:-1 2 3 4 5}"
settings="${SNAKE_RL_SETTINGS:-v0.25:0.25:1 v4:4:1 d0.5:1:0.5 d2:1:2 v0.5d1.5:0.5:1.5 v2d0.7:2:0.7}"
episodes="${SNAKE_RL_EPISODES:-100}"
specialists="${SNAKE_RL_SPECIALISTS:-1}"
specialist_history="${SNAKE_RL_SPECIALIST_HISTORY:-0}"
out="${SNAKE_RL_OUT:-$SNAKE_RL_ROOT/runs/adaptation}"
bin="${SNAKE_RL_BIN:-$SNAKE_RL_ROOT/devel/lib/snake_rl}"
for tool in train evaluate; do
  [ -x "$bin/$tool" ] || { snake_rl_log "FAILED: no $bin/$tool (build first, or set SNAKE_RL_BIN)"; exit 1; }
done
export SNAKE_RL_DIR="$SNAKE_RL_ROOT"
nominal_viscosity=0.1
nominal_density=4000
mkdir -p "$out"

robot_name() { basename "${1%.urdf}"; }
# A URDF path relative to the package (urdf/snake5.urdf) works from any directory.
robot_path() {
  if [[ "$1" == *.urdf && ! -f "$1" && -f "$SNAKE_RL_ROOT/$1" ]]; then echo "$SNAKE_RL_ROOT/$1"; else echo "$1"; fi
}
# A fluid factor times its nominal value.
times() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.10g", a * b }'; }
# Randomization off, the fluid of setting $1 (name:viscosity_factor:density_factor).
fluid_args() {
  local v d
  IFS=: read -r _ v d <<<"$1"
  echo "--set env_options.dr_viscosity_min=1 --set env_options.dr_viscosity_max=1" \
    "--set env_options.dr_density_min=1 --set env_options.dr_density_max=1" \
    "--set env_options.viscosity=$(times "$v" "$nominal_viscosity")" \
    "--set env_options.density=$(times "$d" "$nominal_density")"
}

# train DIR ROBOT SEED CONFIG [--set ...]: skipped if DIR has its final checkpoint.
train_run() {
  local dir="$1" robot="$2" seed="$3" config="$4"
  shift 4
  if [ -f "$dir/checkpoints/final.ckpt" ]; then
    snake_rl_log "kept $dir"
    return
  fi
  # train needs a budget: the config's trainer.total_steps unless SNAKE_RL_STEPS says otherwise.
  local steps
  steps="${SNAKE_RL_STEPS:-$(sed -n 's/^  total_steps: *\([0-9]*\).*/\1/p' "$config" | head -1)}"
  if [[ "$dir" == */randomized/* && -n "${SNAKE_RL_RANDOMIZED_STEPS:-}" ]]; then steps="$SNAKE_RL_RANDOMIZED_STEPS"; fi
  [ -n "$steps" ] || { snake_rl_log "FAILED: no trainer.total_steps in $config (set SNAKE_RL_STEPS)"; exit 1; }
  snake_rl_log "training $dir"
  mkdir -p "$(dirname "$dir")"
  "$bin/train" --algorithm ppo --env "$robot" --config "$config" --seed "$seed" --out "$dir" --force --quiet \
    --steps "$steps" "$@" >"$dir.log" 2>&1 || { snake_rl_log "FAILED: $dir (log: $dir.log)"; exit 1; }
}

# evaluate DIR SETTING -> DIR/eval_<name>.txt
evaluate_run() {
  local dir="$1" setting="$2" name
  name="${setting%%:*}"
  [ -f "$dir/eval_$name.txt" ] && return
  # shellcheck disable=SC2046  # the --set words split on purpose
  "$bin/evaluate" --checkpoint "$dir/checkpoints/final.ckpt" --episodes "$episodes" $(fluid_args "$setting") \
    >"$dir/eval_$name.txt" 2>&1 || { snake_rl_log "FAILED: evaluating $dir in $name"; cat "$dir/eval_$name.txt" >&2; exit 1; }
}

for robot in $robots; do
  r="$(robot_name "$robot")"
  robot="$(robot_path "$robot")"
  for seed in $seeds; do
    train_run "$out/$r/randomized/seed_$seed" "$robot" "$seed" "$SNAKE_RL_ROOT/config/ppo_swimmer_changing_water.yaml"
    train_run "$out/$r/nominal/seed_$seed" "$robot" "$seed" "$SNAKE_RL_ROOT/config/ppo_swimmer.yaml"
    for setting in $settings; do
      evaluate_run "$out/$r/randomized/seed_$seed" "$setting"
      evaluate_run "$out/$r/nominal/seed_$seed" "$setting"
      if [ "$specialists" = 1 ]; then
        name="${setting%%:*}"
        dir="$out/$r/specialist_$name/seed_$seed"
        # shellcheck disable=SC2046
        train_run "$dir" "$robot" "$seed" "$SNAKE_RL_ROOT/config/ppo_swimmer.yaml" $(fluid_args "$setting") \
          --set env_options.history="$specialist_history"
        evaluate_run "$dir" "$setting"
      fi
    done
  done
done

# The summary: medians over seeds of mean_return, per robot, setting and policy.
summary="$out/summary.md"
{
  echo "# Adaptation to the water: mean return over $episodes episodes, median over seeds ($seeds)"
  echo
  for robot in $robots; do
    r="$(robot_name "$robot")"
    echo "## $r"
    echo
    echo "| test fluid (viscosity x, density x) | specialist | randomized | nominal | randomized / specialist |"
    echo "|---|---|---|---|---|"
    for setting in $settings; do
      IFS=: read -r name v d <<<"$setting"
      median_of() {
        local values=()
        for seed in $seeds; do
          local f="$out/$r/$1/seed_$seed/eval_$name.txt"
          [ -f "$f" ] && values+=("$(sed -n 's/^mean_return: *//p' "$f")")
        done
        [ "${#values[@]}" -eq 0 ] && { echo "-"; return; }
        printf '%s\n' "${values[@]}" | sort -g | awk '{ a[NR] = $1 } END { m = (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2; printf "%.1f", m }'
      }
      spec="$(median_of "specialist_$name")"
      rand="$(median_of randomized)"
      nom="$(median_of nominal)"
      ratio="-"
      if [ "$spec" != "-" ] && [ "$rand" != "-" ]; then
        ratio="$(awk -v a="$rand" -v b="$spec" 'BEGIN { printf "%.2f", a / b }')"
      fi
      echo "| $name ($v, $d) | $spec | $rand | $nom | $ratio |"
    done
    echo
  done
} >"$summary"
cat "$summary"
