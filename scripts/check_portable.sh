#!/usr/bin/env bash
# Checks that the default build is portable: configures the default configuration (no SNAKE_RL_NATIVE, so no
# -march flag; only the SIMD kernel files get AVX flags) in its own build dir, builds the unit-test binaries
# of the core layers, and
#   1. checks that the SIMD kernel files export nothing but their kernel tables (an inline function emitted
#      there would be compiled with AVX and could be the copy the linker keeps for everyone: src/nn/simd.h),
#   2. runs the nn tests natively once per SIMD path this CPU has (SNAKE_RL_SIMD=generic|avx2|avx512),
#   3. runs every core test binary under qemu-x86_64 -cpu Nehalem (SSE4.2, no AVX at all), where any AVX
#      instruction outside a correctly dispatched kernel dies with SIGILL; the nn tests must also report that
#      only the generic path is available there,
#   4. runs the nn tests under qemu-x86_64 -cpu Haswell (AVX2 + FMA, no AVX-512; qemu >= 7.2 emulates AVX2):
#      the avx2 path must be chosen, contain no AVX-512 instruction and agree with the generic one.
# Installs what is missing (the package's Debian packages and qemu-user). Exits non-zero on any failure and
# names the binary. x86-64 hosts only.
#
#   SNAKE_RL_PORTABLE_BUILD=DIR   build dir (default: build_portable/ in the repository)
#   SNAKE_RL_QEMU_CPU=MODEL       qemu CPU model without AVX (default: Nehalem)
#   SNAKE_RL_QEMU_AVX2_CPU=MODEL  qemu CPU model with AVX2 but not AVX-512 (default: Haswell; empty skips step 4)
#   SNAKE_RL_QEMU_AVX2_FILTER=PATTERN  the --gtest_filter of step 4 (default: all but the sin-fitting learning test,
#                                 which takes over 2 minutes under qemu's AVX2 emulation and checks no instruction
#                                 the kernel tests do not; it runs natively on every path in step 2)
#   SNAKE_RL_QEMU_FILTER_<layer>=PATTERN   a --gtest_filter for that binary under qemu (e.g.
#                                 SNAKE_RL_QEMU_FILTER_rl='-*Learning*'); by default every test runs
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

build="${SNAKE_RL_PORTABLE_BUILD:-$SNAKE_RL_ROOT/build_portable}"
cpu="${SNAKE_RL_QEMU_CPU:-Nehalem}"
avx2_cpu="${SNAKE_RL_QEMU_AVX2_CPU-Haswell}"
avx2_filter="${SNAKE_RL_QEMU_AVX2_FILTER--Mlp.FitsSinWithAdamBelowTheStatedError}"
layers=(common nn env sim rl)

case "$(uname -m)" in
  x86_64 | amd64) ;;
  *) snake_rl_log "check_portable.sh checks x86-64 builds; this host is $(uname -m)"; exit 2 ;;
esac

snake_rl_install_deps qemu-user
command -v qemu-x86_64 >/dev/null || { snake_rl_log "qemu-x86_64 not found after installing qemu-user"; exit 1; }

export PATH="/usr/bin:/bin:$PATH"  # ROS's tools need Debian's python3
snake_rl_log "configuring the default configuration in $build"
mkdir -p "$build"
# -U drops a cached SNAKE_RL_NATIVE so the option's default applies even in a reused build dir.
cmake -S "$SNAKE_RL_ROOT" -B "$build" -USNAKE_RL_NATIVE -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DCMAKE_BUILD_TYPE=Release >"$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
native=$(sed -n 's/^SNAKE_RL_NATIVE:BOOL=//p' "$build/CMakeCache.txt")
[ "$native" = "OFF" ] || { snake_rl_log "SNAKE_RL_NATIVE is '$native' in $build: the default must be OFF"; exit 1; }

targets=()
available=$(cmake --build "$build" --target help)
for layer in "${layers[@]}"; do
  if grep -q "snake_rl_test_$layer\$" <<<"$available"; then
    targets+=("snake_rl_test_$layer")
  fi
done
[ ${#targets[@]} -gt 0 ] || { snake_rl_log "no unit-test targets found (is googletest installed?)"; exit 1; }
snake_rl_log "building ${targets[*]}"
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"

status=0
now_ms() { echo $(($(date +%s%N) / 1000000)); }
seconds_since() { local ms=$(($(now_ms) - $1)); printf '%d.%01d' $((ms / 1000)) $((ms % 1000 / 100)); }
fail() {
  snake_rl_log "FAILED: $*"
  status=1
}

# 1. No weak (COMDAT) or other global symbols but the kernel tables in the SIMD objects.
snake_rl_log "checking the symbols of the SIMD kernel objects"
objects=$(find "$build" \( -name 'kernels_avx2.cpp.o' -o -name 'kernels_avx512.cpp.o' \) -path '*snake_rl_nn.dir*')
[ -n "$objects" ] || fail "no SIMD kernel objects found under $build"
for obj in $objects; do
  # Defined, non-local symbols other than the one getter: W/V/u (weak, unique) and T/D/B/R (global).
  extra=$(nm -C --defined-only "$obj" | awk '$2 ~ /^[TDBRWVui]$/' | grep -Ev 'snake_rl::nn::detail::simd::avx(2|512)Kernels\(\)$' || true)
  if [ -n "$extra" ]; then
    fail "$(basename "$obj") exports symbols besides its kernel table (would be compiled with AVX for everyone):"
    echo "$extra" >&2
  fi
done

bin="$(snake_rl_devel "$build")/lib/snake_rl"
binary_of() { echo "$bin/snake_rl_test_$1"; }

# 2. The nn tests on every path this CPU has.
nn_bin=$(binary_of nn)
if [ -x "$nn_bin" ]; then
  paths=$("$nn_bin" --gtest_filter='SimdPaths.ForcingAPathSelectsItAndSimdPathReportsIt' | sed -n 's/^simd paths on this CPU: //p' || true)
  [ -n "$paths" ] || fail "snake_rl_test_nn did not report the SIMD paths"
  for path in $paths; do
    snake_rl_log "snake_rl_test_nn natively with SNAKE_RL_SIMD=$path"
    out=$(cd "$SNAKE_RL_ROOT" && SNAKE_RL_SIMD=$path "$nn_bin" 2>&1) || { echo "$out" | tail -30 >&2; fail "snake_rl_test_nn with SNAKE_RL_SIMD=$path"; continue; }
    echo "$out" | grep -E '^\[  PASSED  \]' >&2 || true
  done
fi

# qemu's complaints about CPU-model features TCG does not emulate (pcid, x2apic, ...): not ours.
qemu_noise="^qemu-x86_64: warning: TCG doesn't support requested feature"

# 3. Under qemu without AVX.
snake_rl_log "running the tests under qemu-x86_64 -cpu $cpu (no AVX: a stray AVX instruction is SIGILL)"
total_start=$(now_ms)
for layer in "${layers[@]}"; do
  exe=$(binary_of "$layer")
  [ -x "$exe" ] || continue
  filter_var="SNAKE_RL_QEMU_FILTER_$layer"
  args=()
  [ -n "${!filter_var:-}" ] && args+=("--gtest_filter=${!filter_var}")
  start=$(now_ms)
  set +e
  out=$(cd "$SNAKE_RL_ROOT" && env -u SNAKE_RL_SIMD qemu-x86_64 -cpu "$cpu" "$exe" "${args[@]}" 2>&1 | grep -v "$qemu_noise")
  rc=$?
  set -e
  secs=$(seconds_since "$start")
  summary=$(echo "$out" | grep -E '^\[  (PASSED|FAILED)  \]' | head -2 | tr '\n' ' ' || true)
  snake_rl_log "$(basename "$exe") ${args[*]}: exit $rc in ${secs}s: $summary"
  if [ "$rc" -ne 0 ]; then
    echo "$out" | tail -30 >&2
    if [ "$rc" -eq 132 ] || echo "$out" | grep -qi 'illegal instruction'; then
      fail "$(basename "$exe") died of SIGILL under -cpu $cpu: an instruction this CPU lacks ran"
    else
      fail "$(basename "$exe") under qemu -cpu $cpu (exit $rc)"
    fi
  elif [ "$layer" = nn ] && ! echo "$out" | grep -q '^simd paths on this CPU: generic$'; then
    fail "$(basename "$exe") under -cpu $cpu: expected only the generic SIMD path, got: $(echo "$out" | grep '^simd paths')"
  fi
done
snake_rl_log "qemu runs without AVX took $(seconds_since "$total_start")s in all"

# 4. The avx2 path on a CPU without AVX-512.
if [ -n "$avx2_cpu" ] && [ -x "$nn_bin" ]; then
  start=$(now_ms)
  set +e
  out=$(cd "$SNAKE_RL_ROOT" && env -u SNAKE_RL_SIMD qemu-x86_64 -cpu "$avx2_cpu" "$nn_bin" \
    --gtest_filter="${avx2_filter:-*}" 2>&1 | grep -v "$qemu_noise")
  rc=$?
  set -e
  paths=$(echo "$out" | sed -n 's/^simd paths on this CPU: //p')
  summary=$(echo "$out" | grep -E '^\[  (PASSED|FAILED)  \]' | head -2 | tr '\n' ' ' || true)
  snake_rl_log "snake_rl_test_nn under qemu-x86_64 -cpu $avx2_cpu (paths: $paths): exit $rc in $(seconds_since "$start")s: $summary"
  if [ "$rc" -ne 0 ]; then
    echo "$out" | tail -30 >&2
    fail "snake_rl_test_nn under qemu -cpu $avx2_cpu (exit $rc$([ "$rc" -eq 132 ] && echo ', SIGILL'))"
  elif [ "$paths" != "generic avx2" ]; then
    snake_rl_log "note: qemu -cpu $avx2_cpu offers paths '$paths', not 'generic avx2' (qemu < 7.2 has no AVX2): step 4 proves nothing here"
  fi
fi

if [ "$status" -eq 0 ]; then
  snake_rl_log "portable: all checks passed"
fi
exit "$status"
