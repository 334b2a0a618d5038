#!/usr/bin/env bash
# Build cpt_interfaces with rosidl and plain CMake into the venv (no colcon needed); first, if the
# environment has no tf2_msgs (the PyPI wheels have none), the vendored tf2_msgs/TFMessage
# (vendor/tf2_msgs) the same way. An installed tf2_msgs (a ROS install, a future wheel) is kept.
# Usage: scripts/build_interfaces.sh VENV BUILD_DIR      (tf2_msgs builds in BUILD_DIR/../tf2_msgs)
set -euo pipefail
venv=$(cd "$1" && pwd)
build=$2
root=$(cd "$(dirname "$0")/.." && pwd)
export AMENT_PREFIX_PATH="$venv"
export PATH="$venv/bin:$PATH"

# build_pkg NAME SRC BUILD_DIR IMPORT_CHECK
build_pkg() {
  local name=$1 src=$2 dir=$3 check=$4
  mkdir -p "$dir"
  local log="$dir/build.log"
  echo "building $name into $venv (log: $log)"
  if ! { cmake -S "$src" -B "$dir" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
          -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
       && cmake --build "$dir" -j 2 && cmake --install "$dir"; } >"$log" 2>&1; then
    tail -n 30 "$log"
    echo "$name build failed; full log in $log" >&2
    exit 1
  fi
  "$venv/bin/python" -c "$check" || { echo "$name built but does not import from $venv" >&2; exit 1; }
}

tf2_check="from tf2_msgs.msg import TFMessage"
if "$venv/bin/python" -c "$tf2_check" 2>/dev/null; then
  echo "tf2_msgs is installed: using it"
else
  build_pkg tf2_msgs "$root/vendor/tf2_msgs" "$(dirname "$build")/tf2_msgs" "$tf2_check"
fi
build_pkg cpt_interfaces "$root/src/cpt_interfaces" "$build" "from cpt_interfaces.msg import GuidanceCommand, Lcdp"
