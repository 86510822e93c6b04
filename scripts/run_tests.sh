#!/usr/bin/env bash
# Installs what is missing, builds, and runs every test (gtest unit suites and rostest suites), then the unit
# tests again under qemu as a CPU without AVX (scripts/check_portable.sh) and the common and nn layers
# cross-built for aarch64 under qemu-aarch64 (scripts/check_aarch64.sh); those two on x86-64 hosts. Last, the
# style checks (scripts/check_style.sh: clang-format on every file, clang-tidy on the files a change touches) and
# the libFuzzer targets under AddressSanitizer and UBSan (scripts/run_fuzzers.sh, SNAKE_RL_FUZZ_SECONDS per target),
# every unit-test layer and most rostest suites under AddressSanitizer and UBSan (SNAKE_RL_ASAN=0 skips), and the
# threaded tests (worker pool, policy controller, trainer) under ThreadSanitizer (SNAKE_RL_TSAN=0 skips), both
# with scripts/run_sanitizers.sh.
# Exits non-zero if any test fails or errors. `make run_tests` itself exits 0 on failures, so the verdict
# comes from catkin_test_results over the XML results.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

snake_rl_setup
snake_rl_log "building tests"
cmake --build "$SNAKE_RL_BUILD" --target tests -j"$(nproc)"

# Old result files would make a failing suite look green.
rm -rf "$SNAKE_RL_BUILD/test_results"
snake_rl_log "running tests"
cmake --build "$SNAKE_RL_BUILD" --target run_tests -j1 || true

# The same unit-test binaries under qemu as an older CPU (no AVX) would run them, so a stray instruction fails
# here and not on a user's robot; the nn tests also run once per SIMD path this CPU has (scripts/check_portable.sh).
portable_status=0
case "$(uname -m)" in
  x86_64 | amd64)
    snake_rl_log "portability: the unit tests under qemu-x86_64 -cpu Nehalem and on every SIMD path"
    # The default build is the portable one; a build dir configured with SNAKE_RL_NATIVE=ON is left as it is.
    portable_build="$SNAKE_RL_BUILD"
    if grep -q '^SNAKE_RL_NATIVE:BOOL=ON$' "$SNAKE_RL_BUILD/CMakeCache.txt"; then
      portable_build="$SNAKE_RL_ROOT/build_portable"
    fi
    SNAKE_RL_PORTABLE_BUILD="$portable_build" "$SNAKE_RL_ROOT/scripts/check_portable.sh" || portable_status=$?
    # The ROS-free common and nn layers cross-built for aarch64 (robots' computers), tests under qemu-aarch64.
    snake_rl_log "portability: common and nn cross-built for aarch64, their unit tests under qemu-aarch64"
    "$SNAKE_RL_ROOT/scripts/check_aarch64.sh" || portable_status=$?
    ;;
esac

# Formatting of every C++ file, clang-tidy on the translation units the last commit (and uncommitted work) touched.
snake_rl_log "style: clang-format and clang-tidy (scripts/check_style.sh)"
style_status=0
"$SNAKE_RL_ROOT/scripts/check_style.sh" || style_status=$?

# The fuzz targets (fuzz/*_fuzzer.cpp) built with clang, ASan and UBSan, each run over its seed corpus and on for
# SNAKE_RL_FUZZ_SECONDS (default 20): a crash, sanitizer report, leak or broken property fails the run.
snake_rl_log "fuzzing: scripts/run_fuzzers.sh (${SNAKE_RL_FUZZ_SECONDS:-20}s per target)"
fuzz_status=0
"$SNAKE_RL_ROOT/scripts/run_fuzzers.sh" || fuzz_status=$?

# Every unit-test layer, and the rostest suites with this build's nodes, under AddressSanitizer (leaks included)
# and UBSan: a report from any process fails the run. Three suites are left to a run by hand for time (the full
# list passes): deploy_commands (it trains two policies to their targets, 11 minutes under the sanitizer),
# stock_tools (the Python tools, whose nodes the other suites run too) and ros_training (a sim killed, and one
# frozen for 30 s; its training through two sims runs here as ros_training_hosts).
asan_status=0
if [ "${SNAKE_RL_ASAN:-1}" != "0" ]; then
  snake_rl_log "memory: the unit tests and the rostests under AddressSanitizer and UBSan (scripts/run_sanitizers.sh)"
  SNAKE_RL_SANITIZER=address SNAKE_RL_SANITIZER_ROSTESTS="${SNAKE_RL_ASAN_ROSTESTS:-deploy policy_services ros_env \
ros_training_hosts sim_lockstep sim_realtime sim_respawn}" "$SNAKE_RL_ROOT/scripts/run_sanitizers.sh" ||
    asan_status=$?
fi

# The worker pool's tests, the controller's (driven from a worker and a control thread, as the policy node does
# it) and the trainer's (parallel envs, one thread against two): under ThreadSanitizer a data race fails the run.
tsan_status=0
if [ "${SNAKE_RL_TSAN:-1}" != "0" ]; then
  snake_rl_log "threads: the worker pool's, the controller's and the trainer's tests under ThreadSanitizer (scripts/run_sanitizers.sh)"
  SNAKE_RL_SANITIZER=thread SNAKE_RL_SANITIZER_TESTS="common controller train" "$SNAKE_RL_ROOT/scripts/run_sanitizers.sh" ||
    tsan_status=$?
fi

# catkin_test_results gives the verdict catkin users know (and catches missing result files);
# test_summary.py prints the honest count (catkin double-counts gtest >= 1.10 files) as the closing line.
catkin_out=$(catkin_test_results --all "$SNAKE_RL_BUILD/test_results" 2>&1) && catkin_status=0 || catkin_status=$?
echo "$catkin_out" | grep -Ev '^(Skipping|Summary)' || true
/usr/bin/python3 "$SNAKE_RL_ROOT/scripts/test_summary.py" "$SNAKE_RL_BUILD/test_results" && count_status=0 || count_status=$?
if [ "$portable_status" -ne 0 ]; then
  snake_rl_log "portability check failed (scripts/check_portable.sh, above)"
fi
if [ "$style_status" -ne 0 ]; then
  snake_rl_log "style check failed (scripts/check_style.sh, above)"
fi
if [ "$fuzz_status" -ne 0 ]; then
  snake_rl_log "fuzzing found something or did not build (scripts/run_fuzzers.sh, above)"
fi
if [ "$asan_status" -ne 0 ]; then
  snake_rl_log "AddressSanitizer or UBSan found something, a test failed under them, or they did not build (scripts/run_sanitizers.sh, above)"
fi
if [ "$tsan_status" -ne 0 ]; then
  snake_rl_log "ThreadSanitizer found something or did not build (scripts/run_sanitizers.sh, above)"
fi
if [ "$catkin_status" -ne 0 ] || [ "$count_status" -ne 0 ] || [ "$portable_status" -ne 0 ] || [ "$style_status" -ne 0 ] ||
  [ "$fuzz_status" -ne 0 ] || [ "$asan_status" -ne 0 ] || [ "$tsan_status" -ne 0 ]; then
  exit 1
fi
