#!/usr/bin/env bash
# Installs what is missing (the package's Debian packages plus libtorch-dev and libopenblas0-pthread, which
# only the libtorch comparison needs: the build, the tests and CI never do), builds the benchmarks in the
# standard build dir and runs them: env_throughput, train_throughput, ros_lockstep (which starts its own
# rosmaster on a free port and its own swimmer_sim processes: no roscore needed), nn_vs_libtorch
# (docs/BENCHMARKS.md says what each measures). Exits non-zero if a benchmark fails to run or nn_vs_libtorch
# finds the two networks disagree; a figure below its target is reported, not an error.
#
#   SNAKE_RL_TRAIN_STEPS=N   env steps per train_throughput measurement (default: the program's, 204800)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

# Debian's libtorch calls whatever libblas.so.3 is active; libopenblas0-pthread makes that OpenBLAS.
snake_rl_install_deps libtorch-dev libopenblas0-pthread
snake_rl_build --target env_throughput train_throughput ros_lockstep swimmer_sim nn_vs_libtorch

bin="$(snake_rl_devel)/lib/snake_rl"
blas="$(readlink -f /etc/alternatives/libblas.so.3-x86_64-linux-gnu 2>/dev/null || echo unknown)"
snake_rl_log "libblas.so.3 alternative: $blas"
case "$blas" in
  *openblas*) ;;
  *) snake_rl_log "warning: libblas.so.3 is not OpenBLAS; libtorch's figures will not count" \
       "(update-alternatives --config libblas.so.3-x86_64-linux-gnu)" ;;
esac
snake_rl_log "load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"

status=0
run() {
  local name=$1
  shift
  snake_rl_log "running $name $*"
  "$bin/$name" "$@" || { snake_rl_log "$name failed (exit $?)"; status=1; }
}

run env_throughput
if [ -n "${SNAKE_RL_TRAIN_STEPS:-}" ]; then
  run train_throughput --steps "$SNAKE_RL_TRAIN_STEPS"
else
  run train_throughput
fi
run ros_lockstep
# OpenBLAS picks its kernels from the CPU id unless OPENBLAS_CORETYPE says otherwise; an inherited override
# (Haswell's AVX2 kernels on an AVX-512 core, say) would handicap libtorch, so libtorch gets the detected ones.
if [ -n "${OPENBLAS_CORETYPE:-}" ]; then
  snake_rl_log "ignoring OPENBLAS_CORETYPE=$OPENBLAS_CORETYPE for nn_vs_libtorch: OpenBLAS detects the CPU itself"
fi
snake_rl_log "running nn_vs_libtorch"
env -u OPENBLAS_CORETYPE "$bin/nn_vs_libtorch" || { snake_rl_log "nn_vs_libtorch failed (exit $?)"; status=1; }
exit "$status"
