# Shared by scripts/run_main.sh and scripts/run_tests.sh: installs the Debian packages the package needs
# (only those missing), then configures and builds it with plain CMake in build/ (its catkin devel space is
# devel/, beside it: rosrun ignores executables below <package>/build/).
# Source it; it defines `snake_rl_setup`.

SNAKE_RL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SNAKE_RL_BUILD="${SNAKE_RL_BUILD:-$SNAKE_RL_ROOT/build}"

# Everything comes from Debian 12's own ROS 1 and MuJoCo packages.
SNAKE_RL_PACKAGES=(
  build-essential cmake pkg-config
  ros-core-dev catkin python3-rostest librostest-dev rosbash python3-roslaunch
  libroscpp-dev libstd-msgs-dev libstd-srvs-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev
  libvisualization-msgs-dev libtf2-ros-dev libroslib-dev libros-rosgraph-msgs-dev ros-robot-state-publisher ros-message-generation ros-message-runtime
  libmujoco-dev liburdfdom-dev liburdfdom-tools libeigen3-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev googletest
  python3-matplotlib python3-numpy
  # rostopic, rosservice and rosbag are Python programs: they load the Python module of every message and
  # service type they touch, so each type the nodes publish, subscribe or serve needs its python3-* package.
  python3-rostopic python3-rosservice python3-rosnode python3-rosbag
  python3-std-msgs python3-std-srvs python3-sensor-msgs python3-nav-msgs python3-geometry-msgs python3-visualization-msgs
  python3-tf2-msgs python3-rosgraph-msgs python3-genpy
)

# The devel space of a build dir: devel/ beside the repository's own build/ (CMakeLists.txt), else DIR/devel.
snake_rl_devel() {
  local build="${1:-$SNAKE_RL_BUILD}"
  if [ "$(cd "$build" 2>/dev/null && pwd)" = "$SNAKE_RL_ROOT/build" ] || [ "$build" = "$SNAKE_RL_ROOT/build" ]; then
    echo "$SNAKE_RL_ROOT/devel"
  else
    echo "$build/devel"
  fi
}

snake_rl_log() { printf '\033[1m[snake_rl %s]\033[0m %s\n' "$(date +%H:%M:%S)" "$*" >&2; }

# The standalone builds' Makefiles (check_aarch64.sh, run_fuzzers.sh: no catkin, no CMake).
# snake_rl_flags_stamp BUILD_DIR TEXT: prints BUILD_DIR/flags.stamp, rewritten only when TEXT (the compiler and
# its flags) changed since the last run. Every object depends on it, so other flags rebuild everything.
snake_rl_flags_stamp() {
  local stamp="$1/flags.stamp"
  [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$2" ] || echo "$2" >"$stamp"
  echo "$stamp"
}
# snake_rl_obj_rule OBJ SRC STAMP FLAGS: the make rule compiling SRC to OBJ with $(CXX) FLAGS, and its
# header dependencies (-MMD; the .d file is included when it exists).
snake_rl_obj_rule() {
  echo "$1: $2 $3"
  echo "	@mkdir -p \$(@D)"
  echo "	@echo '  CXX $2'"
  echo "	@\$(CXX) $4 -MMD -MP -c \$< -o \$@"
  echo "-include ${1%.o}.d"
}

snake_rl_install_deps() {
  local missing=()
  local p
  for p in "${SNAKE_RL_PACKAGES[@]}" "$@"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then
    snake_rl_log "all Debian packages present"
    return 0
  fi
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { snake_rl_log "need root or sudo to install: ${missing[*]}"; return 1; }
    sudo=(sudo)
  fi
  snake_rl_log "installing ${#missing[@]} Debian packages: ${missing[*]}"
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

snake_rl_build() {
  # ROS's tools are Python 3 programs of Debian's interpreter; a pyenv or venv python3 lacks their modules.
  export PATH="/usr/bin:/bin:$PATH"
  snake_rl_log "configuring and building in $SNAKE_RL_BUILD"
  mkdir -p "$SNAKE_RL_BUILD"
  cmake -S "$SNAKE_RL_ROOT" -B "$SNAKE_RL_BUILD" -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release >"$SNAKE_RL_BUILD/configure.log" 2>&1 \
    || { cat "$SNAKE_RL_BUILD/configure.log"; return 1; }
  cmake --build "$SNAKE_RL_BUILD" -j"$(nproc)" "$@" || return 1
  # catkin snapshots the devel space's environment at configure time (catkin_generated/setup_cached.sh, which
  # `make run_tests` runs every test under). On a first configure the devel space's lib/python3 does not exist
  # yet, so the snapshot says PYTHONPATH='' and rostopic/rosservice in the tests cannot load our message types.
  # Configure once more now that it exists.
  if grep -q "^export PYTHONPATH=''" "$SNAKE_RL_BUILD/catkin_generated/setup_cached.sh" 2>/dev/null; then
    cmake "$SNAKE_RL_BUILD" >>"$SNAKE_RL_BUILD/configure.log" 2>&1 || { cat "$SNAKE_RL_BUILD/configure.log"; return 1; }
  fi
}

# ROS's nodes reach each other by host name: `localhost` and this machine's name must resolve (a bare chroot or
# container image may come without /etc/hosts, and roslaunch then fails with "cannot resolve host address").
snake_rl_check_hosts() {
  local name
  for name in localhost "$(hostname)"; do
    if ! getent hosts "$name" >/dev/null; then
      snake_rl_log "FAILED: the host name '$name' does not resolve, and ROS needs it: add '127.0.0.1 localhost'" \
        "and '127.0.1.1 $(hostname)' to /etc/hosts"
      return 1
    fi
  done
}

snake_rl_setup() {
  snake_rl_check_hosts || return 1
  snake_rl_install_deps || return 1
  snake_rl_build "$@" || return 1
  # catkin's setup files read unset variables: source them without `set -u`.
  local had_u=0
  case $- in *u*) had_u=1; set +u ;; esac
  # shellcheck disable=SC1091
  source "$(snake_rl_devel)/setup.bash"
  [ "$had_u" -eq 1 ] && set -u
  return 0
}
