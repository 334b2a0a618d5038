#!/usr/bin/env bash
# Build cpt_interfaces with rosidl and plain CMake into the venv (no colcon needed).
# Usage: scripts/build_interfaces.sh VENV BUILD_DIR
set -euo pipefail
venv=$(cd "$1" && pwd)
build=$2
src=$(cd "$(dirname "$0")/../src/cpt_interfaces" && pwd)
mkdir -p "$build"
export AMENT_PREFIX_PATH="$venv"
export PATH="$venv/bin:$PATH"
log="$build/build.log"
echo "building cpt_interfaces into $venv (log: $log)"
if ! { cmake -S "$src" -B "$build" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
        -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
     && cmake --build "$build" -j 2 && cmake --install "$build"; } >"$log" 2>&1; then
  tail -n 30 "$log"
  echo "cpt_interfaces build failed; full log in $log" >&2
  exit 1
fi
"$venv/bin/python" -c "from cpt_interfaces.msg import GuidanceCommand, Lcdp" \
  || { echo "cpt_interfaces built but does not import from $venv" >&2; exit 1; }
