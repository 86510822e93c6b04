#!/usr/bin/env bash
# Builds unit-test binaries with clang 14 and a sanitizer (a CMake build dir of its own per sanitizer) and runs
# them; any sanitizer report fails the run.
#   thread (default): ThreadSanitizer, by default on the worker pool's tests (test/unit/common/: the fork-join
#     hand-off the trainer steps its parallel envs on) and the policy controller's (test/unit/controller/: a
#     worker and a control thread drive PolicyController, as the policy node does).
#   address: AddressSanitizer (with its leak checker) and UndefinedBehaviorSanitizer, on every unit-test layer
#     and every rostest suite by default. A rostest runs the nodes of this build (swimmer_sim, snake_policy,
#     snake_deploy, train and the gtest nodes) through catkin's run_tests target with this build's environment;
#     every process writes a report it finds to its own file (ASAN_OPTIONS log_path), and any such file, or a
#     failed test, fails the run.
#
#   SNAKE_RL_SANITIZER=thread|address
#   SNAKE_RL_SANITIZER_BUILD=DIR       build dir (default: build_tsan/ or build_asan/ in the repository, ignored by git)
#   SNAKE_RL_SANITIZER_TESTS="a b"     the unit-test layers to build and run, e.g. "controller rl" ("" for none)
#   SNAKE_RL_SANITIZER_ROSTESTS="a b"  address only: the rostest suites (test/ros/<name>.test) to run, e.g.
#                                      "sim_lockstep policy_services" ("" for none)
set -euo pipefail
# shellcheck source=common.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
export PATH="/usr/bin:/bin:$PATH"

sanitizer="${SNAKE_RL_SANITIZER:-thread}"
case "$sanitizer" in
  thread)
    flags="-fsanitize=thread -O1 -g -DSNAKE_RL_SANITIZED"
    build="${SNAKE_RL_SANITIZER_BUILD:-$SNAKE_RL_ROOT/build_tsan}"
    tests="${SNAKE_RL_SANITIZER_TESTS-common controller}"
    rostests=""
    ;;
  address)
    flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g -DSNAKE_RL_SANITIZED"
    build="${SNAKE_RL_SANITIZER_BUILD:-$SNAKE_RL_ROOT/build_asan}"
    tests="${SNAKE_RL_SANITIZER_TESTS-$(cd "$SNAKE_RL_ROOT/test/unit" && ls -d -- */ | tr -d / | tr '\n' ' ')}"
    rostests="${SNAKE_RL_SANITIZER_ROSTESTS-$(cd "$SNAKE_RL_ROOT/test/ros" && ls -- *.test | sed 's/\.test$//' | tr '\n' ' ')}"
    ;;
  *)
    snake_rl_log "FAILED: SNAKE_RL_SANITIZER must be thread or address, got '$sanitizer'"
    exit 1
    ;;
esac
if [ -n "${SNAKE_RL_SANITIZER_ROSTESTS:-}" ] && [ "$sanitizer" != address ]; then
  snake_rl_log "FAILED: SNAKE_RL_SANITIZER_ROSTESTS needs SNAKE_RL_SANITIZER=address (roscpp is not built with $sanitizer)"
  exit 1
fi
snake_rl_install_deps clang-14
mkdir -p "$build"
snake_rl_log "configuring $build (clang++-14, $flags)"
# Configured, built and run outside any sourced catkin workspace: catkin records the workspaces on
# CMAKE_PREFIX_PATH (at configure time, and again whenever the build re-runs cmake) as ones this build extends,
# and its environment (devel/env.sh, under which the rostests run) would then keep the main build's
# uninstrumented libraries on LD_LIBRARY_PATH, ahead of this build's.
clean_env=(env -u CMAKE_PREFIX_PATH -u LD_LIBRARY_PATH -u PKG_CONFIG_PATH -u PYTHONPATH -u ROS_PACKAGE_PATH)
"${clean_env[@]}" cmake -S "$SNAKE_RL_ROOT" -B "$build" -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_C_COMPILER=clang-14 \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="$flags" -DCMAKE_SHARED_LINKER_FLAGS="$flags" \
  -DCATKIN_DEVEL_PREFIX="$build/devel" >"$build/configure.log" 2>&1 ||
  { tail -30 "$build/configure.log" >&2; snake_rl_log "FAILED: cmake (log: $build/configure.log)"; exit 1; }
status=0
for t in $tests; do
  target="snake_rl_test_$t"
  snake_rl_log "building $target ($sanitizer sanitizer)"
  "${clean_env[@]}" cmake --build "$build" --target "$target" -j"$(nproc)" >"$build/$target.build.log" 2>&1 ||
    { grep -E 'error' "$build/$target.build.log" | head -20 >&2; snake_rl_log "FAILED: building $target"; exit 1; }
  log="$build/$target.$sanitizer.log"
  bin="$build/devel/lib/snake_rl/$target"
  # The binary's RUNPATH names this build's libraries, but LD_LIBRARY_PATH wins over RUNPATH, and catkin's
  # setup.bash (sourced by the test command) puts the main build's uninstrumented libsnake_rl_*.so there. A
  # binary that loads those cannot see the worker pool's atomics and reports races that are not there.
  libs="$build/devel/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  foreign=$(LD_LIBRARY_PATH="$libs" ldd "$bin" | awk '/libsnake_rl_/ && index($3, "'"$build"'/") != 1 {print $1 " => " $3}')
  if [ -n "$foreign" ]; then
    snake_rl_log "FAILED: $target would load libraries from outside $build: $foreign"
    status=1
    continue
  fi
  snake_rl_log "running $target under the $sanitizer sanitizer"
  set +e
  (cd "$SNAKE_RL_ROOT" && LD_LIBRARY_PATH="$libs" TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=0 second_deadlock_stack=1}" \
    ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}" \
    timeout --kill-after=10 3600 "$bin") >"$log" 2>&1
  rc=$?
  set -e
  reports=$(grep -cE 'WARNING: ThreadSanitizer|ERROR: (Address|Leak)Sanitizer|runtime error:' "$log" || true)
  if [ "$rc" -ne 0 ] || [ "$reports" -ne 0 ]; then
    snake_rl_log "FAILED: $target: exit $rc, $reports sanitizer report(s) (log: $log)"
    grep -A20 -E 'WARNING: ThreadSanitizer|ERROR: (Address|Leak)Sanitizer|runtime error:' "$log" | head -40 >&2 ||
      tail -20 "$log" >&2
    status=1
  else
    snake_rl_log "$target: $(grep -E '^\[  PASSED  \]' "$log" | tail -1), no sanitizer report"
  fi
done

# ---- rostests (address only): this build's nodes under a master, through catkin's run_tests targets ----
if [ -n "$rostests" ]; then
  for t in $rostests; do
    [ -f "$SNAKE_RL_ROOT/test/ros/$t.test" ] ||
      { snake_rl_log "FAILED: no test/ros/$t.test (SNAKE_RL_SANITIZER_ROSTESTS)"; exit 1; }
  done
  snake_rl_log "building the nodes and the rostest binaries ($sanitizer sanitizer)"
  "${clean_env[@]}" cmake --build "$build" --target all tests -j"$(nproc)" >"$build/rostest.build.log" 2>&1 ||
    { grep -E 'error' "$build/rostest.build.log" | head -20 >&2; snake_rl_log "FAILED: building the nodes"; exit 1; }
  # catkin's environment of this build must put its own libraries first, as for the unit tests above.
  for node in swimmer_sim snake_policy snake_deploy train; do
    foreign=$("${clean_env[@]}" "$build/catkin_generated/env_cached.sh" ldd "$build/devel/lib/snake_rl/$node" |
      awk '/libsnake_rl_/ && index($3, "'"$build"'/") != 1 {print $1 " => " $3}')
    if [ -n "$foreign" ]; then
      snake_rl_log "FAILED: $node would load libraries from outside $build in its rostests: $foreign"
      exit 1
    fi
  done
  reports="$build/rostest_reports"
  rm -rf "$reports" "$build/test_results"
  mkdir -p "$reports"
  for t in $rostests; do
    log="$build/rostest_$t.$sanitizer.log"
    snake_rl_log "running test/ros/$t.test with this build's nodes under the $sanitizer sanitizer"
    before=$(ls "$reports" | wc -l)
    # catkin's target runs rostest under this build's devel/env.sh: its nodes, its libraries, its paths. Every
    # sanitized process (the nodes, the gtest nodes, the processes they start) writes a report to its own file.
    set +e
    (cd "$build" && "${clean_env[@]}" ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}:log_path=$reports/asan" \
      UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}:log_path=$reports/ubsan" \
      LSAN_OPTIONS="${LSAN_OPTIONS:-}" timeout --kill-after=10 3600 \
      cmake --build . --target "_run_tests_snake_rl_rostest_test_ros_$t.test") >"$log" 2>&1
    rc=$?
    set -e
    result="$build/test_results/snake_rl/rostest-test_ros_$t.xml"
    new=$(($(ls "$reports" | wc -l) - before))
    # rostest's summary file: <testsuite errors="E" failures="F" ... tests="N">.
    if [ "$rc" -ne 0 ] || [ ! -f "$result" ] || ! grep -q '<testsuite errors="0" failures="0"' "$result" ||
      [ "$new" -ne 0 ]; then
      snake_rl_log "FAILED: test/ros/$t.test: exit $rc, $new sanitizer report file(s) in $reports (log: $log)"
      for f in $(ls -t "$reports" | head -"$((new > 0 ? new : 0))"); do head -40 "$reports/$f" >&2; done
      [ -f "$result" ] && grep -o -E '<(failure|error)[^>]*>' "$result" | head -10 >&2
      status=1
    else
      snake_rl_log "test/ros/$t.test: $(grep -o 'tests="[0-9]*"' "$result" | head -1 | tr -d '"'), passed, no sanitizer report"
    fi
  done
fi
exit "$status"
