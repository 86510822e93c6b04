#!/usr/bin/env bash
# The C++ style checks of CI (run by scripts/run_tests.sh):
#   1. clang-format: every tracked .cpp/.h must be formatted as .clang-format says (clang-format-14). A file
#      that drifts fails the check, named; `clang-format-14 -i FILE` fixes it.
#   2. clang-tidy: the translation units a change touches get .clang-tidy's checks, every finding an error.
#      "Touched": the .cpp files that differ from SNAKE_RL_TIDY_BASE (committed or not), and for a changed
#      header every .cpp that includes it directly. Needs the build dir's compile_commands.json (the build
#      exports it).
# Installs clang-format-14 and clang-tidy-14 when missing. Exits non-zero on any finding.
#
#   SNAKE_RL_TIDY_BASE=REV   what a change is measured against (default: HEAD~1, so the last commit plus
#                            uncommitted work; when it does not resolve, as in a depth-1 clone: every unit)
#   SNAKE_RL_TIDY_ALL=1      every translation unit of the build
#   SNAKE_RL_BUILD=DIR       the build dir whose compile_commands.json is used (default: build/)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

snake_rl_install_deps clang-format-14 clang-tidy-14
cd "$SNAKE_RL_ROOT"
status=0

# ---- 1. clang-format ----
# The tracked sources; without git (a tarball, a machine without it) every .cpp/.h outside the build trees.
if command -v git >/dev/null && git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t sources < <(git ls-files '*.cpp' '*.h')
else
  mapfile -t sources < <(find bench fuzz include src test \( -name '*.cpp' -o -name '*.h' \) 2>/dev/null | sort)
fi
[ ${#sources[@]} -gt 0 ] || { snake_rl_log "clang-format: no sources found in $SNAKE_RL_ROOT"; exit 1; }
drift=()
for f in "${sources[@]}"; do
  clang-format-14 --dry-run -Werror "$f" >/dev/null 2>&1 || drift+=("$f")
done
if [ ${#drift[@]} -gt 0 ]; then
  snake_rl_log "clang-format: ${#drift[@]} file(s) differ from .clang-format (fix: clang-format-14 -i FILE):"
  printf '  %s\n' "${drift[@]}" >&2
  status=1
else
  snake_rl_log "clang-format: ${#sources[@]} files as .clang-format says"
fi

# ---- 2. clang-tidy on the units a change touches ----
db="$SNAKE_RL_BUILD/compile_commands.json"
[ -f "$db" ] || { snake_rl_log "clang-tidy: no $db (build first)"; exit 1; }
# The units the build compiles, repository-relative. bench/nn_vs_libtorch.cpp (in the database only where
# libtorch is installed) is left out: libtorch's headers take clang-tidy about ten minutes.
mapfile -t units < <(sed -n 's|^ *"file": "'"$SNAKE_RL_ROOT"'/\(.*\.cpp\)",\?$|\1|p' "$db" | sort -u |
  grep -v '^bench/nn_vs_libtorch\.cpp$')

base="${SNAKE_RL_TIDY_BASE:-HEAD~1}"
selected=()
if [ "${SNAKE_RL_TIDY_ALL:-0}" = 1 ]; then
  selected=("${units[@]}")
  snake_rl_log "clang-tidy: every unit (SNAKE_RL_TIDY_ALL=1)"
elif ! command -v git >/dev/null || ! git rev-parse -q --verify "$base^{commit}" >/dev/null 2>&1; then
  selected=("${units[@]}")
  snake_rl_log "clang-tidy: '$base' does not resolve here: every unit"
else
  mapfile -t changed < <(git diff --name-only "$base" -- '*.cpp' '*.h')
  declare -A pick=()
  for f in "${changed[@]}"; do
    [ -f "$f" ] || continue  # deleted
    case "$f" in
      *.cpp) pick["$f"]=1 ;;
      *.h)
        # Every unit that includes the header, by the path it is included as (include/ stripped).
        inc="${f#include/}"
        for u in "${units[@]}"; do
          grep -qF "\"$inc\"" "$u" 2>/dev/null && pick["$u"]=1
        done
        # A private header (src/<layer>/x.h) is included by its name.
        if [ "$inc" = "$f" ]; then
          for u in "${units[@]}"; do
            [ "$(dirname "$u")" = "$(dirname "$f")" ] && grep -qF "\"$(basename "$f")\"" "$u" && pick["$u"]=1
          done
        fi
        ;;
    esac
  done
  for u in "${units[@]}"; do
    [ -n "${pick[$u]:-}" ] && selected+=("$u")
  done
  snake_rl_log "clang-tidy: ${#selected[@]} unit(s) touched since $base"
fi

if [ ${#selected[@]} -gt 0 ]; then
  log="$SNAKE_RL_BUILD/clang_tidy.log"
  : >"$log"
  # Two at a time (xargs -P): a unit with ROS and Eigen headers takes 5-20 s.
  if ! printf '%s\n' "${selected[@]}" |
    xargs -P "$(nproc)" -n 1 clang-tidy-14 -p "$SNAKE_RL_BUILD" --quiet --warnings-as-errors='*' >>"$log" 2>&1; then
    snake_rl_log "clang-tidy: findings (all of them in $log):"
    grep -E '(warning|error):' "$log" | sort -u | head -50 >&2
    status=1
  else
    snake_rl_log "clang-tidy: no findings in ${#selected[@]} unit(s)"
  fi
fi
exit "$status"
