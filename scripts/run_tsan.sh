#!/usr/bin/env bash
# Builds unit-test binaries with clang 14 and ThreadSanitizer (a CMake build dir of its own, build_tsan/ by
# default) and runs them; any data race or lock-order report fails the run. By default the policy controller's
# tests (test/unit/controller/): their threaded cases drive PolicyController from a worker thread and a control
# thread, as the policy node does (status snapshots, pause and stop requests, the abort predicate).
#
#   SNAKE_RL_TSAN_BUILD=DIR     build dir (default: build_tsan/ in the repository, ignored by git)
#   SNAKE_RL_TSAN_TESTS="a b"   the unit-test layers to build and run (default: controller), e.g. "controller rl"
set -euo pipefail
# shellcheck source=common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
export PATH="/usr/bin:/bin:$PATH"

build="${SNAKE_RL_TSAN_BUILD:-$SNAKE_RL_ROOT/build_tsan}"
tests="${SNAKE_RL_TSAN_TESTS:-controller}"
snake_rl_install_deps clang-14
flags="-fsanitize=thread -O1 -g"
mkdir -p "$build"
snake_rl_log "configuring $build (clang++-14, $flags)"
cmake -S "$SNAKE_RL_ROOT" -B "$build" -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_C_COMPILER=clang-14 \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
  -DCATKIN_DEVEL_PREFIX="$build/devel" >"$build/configure.log" 2>&1 ||
  { tail -30 "$build/configure.log" >&2; snake_rl_log "FAILED: cmake (log: $build/configure.log)"; exit 1; }
status=0
for t in $tests; do
  target="snake_rl_test_$t"
  snake_rl_log "building $target with ThreadSanitizer"
  cmake --build "$build" --target "$target" -j"$(nproc)" >"$build/$target.build.log" 2>&1 ||
    { grep -E 'error' "$build/$target.build.log" | head -20 >&2; snake_rl_log "FAILED: building $target"; exit 1; }
  log="$build/$target.tsan.log"
  snake_rl_log "running $target under ThreadSanitizer"
  set +e
  (cd "$SNAKE_RL_ROOT" && TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=0 second_deadlock_stack=1}" \
    timeout --kill-after=10 1800 "$build/devel/lib/snake_rl/$target") >"$log" 2>&1
  rc=$?
  set -e
  races=$(grep -c 'WARNING: ThreadSanitizer' "$log" || true)
  if [ "$rc" -ne 0 ] || [ "$races" -ne 0 ]; then
    snake_rl_log "FAILED: $target: exit $rc, $races ThreadSanitizer report(s) (log: $log)"
    grep -A20 'WARNING: ThreadSanitizer' "$log" | head -40 >&2 || tail -20 "$log" >&2
    status=1
  else
    snake_rl_log "$target: $(grep -E '^\[  PASSED  \]' "$log" | tail -1), no ThreadSanitizer report"
  fi
done
exit "$status"
