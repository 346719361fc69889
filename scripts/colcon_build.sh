#!/usr/bin/env bash
# Build both packages with colcon against the ROS 2 Jazzy wheels of .venv, as a ROS user builds a workspace.
#
#   scripts/colcon_build.sh [WORKSPACE]      (default: ./ws; make colcon runs it)
#
# Then `source WORKSPACE/install/setup.bash` and run the node as `ros2 run` would:
#   WORKSPACE/install/contact_state_estimator/lib/contact_state_estimator/contact_state_estimator --ros-args ...
# On a real ROS 2 install, a plain `colcon build` in a workspace holding this repository is enough; against
# the wheels, CMake needs the venv as a prefix (AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH) and one fix-up of the
# wheels' CMake exports (scripts/colcon_wheels_fixup.cmake), or it stops at "No 'rosidl_typesupport_c' found".
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
venv="${VENV:-$here/.venv}"
ws="$(mkdir -p "${1:-ws}" && cd "${1:-ws}" && pwd)"
export VIRTUAL_ENV="$venv" AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
cd "$ws"
exec "$venv/bin/colcon" --log-base "$ws/log" build --build-base "$ws/build" --install-base "$ws/install" \
    --paths "$here/contact_state_msgs" "$here" \
    --cmake-args "-DCMAKE_PROJECT_INCLUDE=$here/scripts/colcon_wheels_fixup.cmake"
