#!/usr/bin/env bash
# roslaunch env-loader for a machine that runs sims for a learner elsewhere (multi_env.launch remote_host:=...):
# roslaunch runs it over ssh with the node's command line. It sets up this checkout's devel space
# (devel/setup.bash next to this script's folder) and Debian's ROS, then runs the command.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="/usr/bin:/bin:$PATH"
if [ ! -f "$here/devel/setup.bash" ]; then
  echo "env_loader.sh: no $here/devel/setup.bash on $(hostname): build snake_rl there first" >&2
  exit 1
fi
# shellcheck disable=SC1091
source "$here/devel/setup.bash"
exec "$@"
