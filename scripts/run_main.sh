#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job: a travelling-wave gait on the 3-link swimmer,
# printing distance, speed and steps/s. (Once the ROS nodes land this becomes the training launch.)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

snake_rl_setup
snake_rl_log "running the swimmer demo"
rosrun snake_rl swimmer_demo --model "$SNAKE_RL_ROOT/urdf/swimmer3.urdf" "$@"
