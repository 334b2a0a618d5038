#!/usr/bin/env bash
# Build every package in src/ with colcon into a scratch prefix against the venv's ROS 2 wheels,
# then prove the install works on its own: each package imports from the install prefix (not the
# editable sources in the venv), the cpt_interfaces libraries load from it, and console scripts
# from install/<pkg>/lib/<pkg>/ run (`cpt --version`, a cpt_relay_node with --ros-args remaps
# relaying a cpt_interfaces message). The venv and build/cpt_interfaces are not touched.
# Usage: scripts/colcon_build.sh VENV OUT_DIR      (make colcon: .venv build/colcon)
# Details: docs/toolchain.md, "make colcon".
set -euo pipefail
[[ $# -eq 2 ]] || { echo "usage: $0 VENV OUT_DIR" >&2; exit 2; }
[[ -x "$1/bin/python" ]] || { echo "colcon_build: no venv at $1 (run make setup)" >&2; exit 1; }
[[ -x "$1/bin/colcon" ]] || { echo "colcon_build: colcon is not installed in $1 (run make setup)" >&2; exit 1; }
venv=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
case "$2" in /*) out=$2 ;; *) out=$PWD/$2 ;; esac
case "$out" in "$venv"|"$venv"/*|"$root"|"$root"/build|"$root"/src|"$root"/src/*|"$root"/build/cpt_interfaces*)
  echo "colcon_build: refusing OUT_DIR $out (it would overwrite the venv, the sources or build/cpt_interfaces)" >&2
  exit 2 ;;
esac
py=$venv/bin/python
pyver=$("$py" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
install=$out/install
log=$out/colcon.log

# A scratch prefix every time: a package removed from src/ must not linger in install/.
rm -rf "$out"
mkdir -p "$out"
pkgs=()
for xml in "$root"/src/*/package.xml; do pkgs+=("$(basename "$(dirname "$xml")")"); done
echo "colcon build of ${#pkgs[@]} packages (${pkgs[*]}) into $install (log: $log)"

# The venv is the underlay, as /opt/ros/jazzy is on a ROS install.
build_env=(env AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
           COLCON_HOME="$out/home" COLCON_PYTHON_EXECUTABLE="$py")
if ! (cd "$root" && "${build_env[@]}" "$venv/bin/colcon" --log-base "$out/log" build \
        --base-paths src --build-base "$out/build" --install-base "$install" \
        --cmake-args -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF) >"$log" 2>&1; then
  grep -E '^(Finished|Failed|Aborted) *<<<' "$log" || tail -n 30 "$log"
  echo "colcon_build: colcon build failed; full log in $log, per-package logs in $out/log/latest_build" >&2
  exit 1
fi
grep -E '^(Finished|Failed|Aborted) *<<<' "$log" || true

# The install's own environment in a clean shell: only the venv as underlay, nothing of the caller's
# PYTHONPATH. local_setup.sh (colcon) prepends the install's PYTHONPATH, AMENT_PREFIX_PATH,
# CMAKE_PREFIX_PATH and LD_LIBRARY_PATH. The venv's ros_wheels_bootstrapper would re-exec Python
# with LD_LIBRARY_PATH rebuilt from a set (order lost), letting the venv's copy of
# libcpt_interfaces__*.so shadow the install's; so do its job here in a fixed order and mark it done.
wheel_libs=$(find "$venv/lib/python$pyver/site-packages" -maxdepth 1 -type d -name 'ros_*.libs' | sort | paste -sd: -)
check_env=(env -i HOME="$HOME" PATH="/usr/local/bin:/usr/bin:/bin" LANG="${LANG:-C.UTF-8}"
           TMPDIR="${TMPDIR:-/tmp}" AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"
           LD_LIBRARY_PATH="$venv/lib${wheel_libs:+:$wheel_libs}" _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
           ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
           ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(($$ % 90 + 110))}"
           CPT_INSTALL="$install" CPT_PY="$py" CPT_PKGS="${pkgs[*]}")
# shellcheck disable=SC2016  # expanded by the inner shell, after local_setup.sh
if ! "${check_env[@]}" sh -c '. "$CPT_INSTALL/local_setup.sh" && exec "$CPT_PY" - "$CPT_INSTALL" $CPT_PKGS' <<'EOF'
"""Prove the colcon install is usable on its own (run with the install's environment)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

install = Path(sys.argv[1]).resolve()
pkgs = sys.argv[2:]


def fail(msg):
    sys.exit(f"colcon_build: install check failed: {msg}")


def under(path, prefix):
    return Path(path).resolve().is_relative_to(prefix)


from ament_index_python.packages import get_package_prefix  # noqa: E402

for pkg in pkgs:
    prefix = install / pkg
    if not prefix.is_dir():
        fail(f"{pkg} has no install prefix {prefix}")
    if Path(get_package_prefix(pkg)).resolve() != prefix:
        fail(f"ament index finds {pkg} at {get_package_prefix(pkg)}, not in {prefix}")
    mod = __import__(pkg + ".msg" if pkg == "cpt_interfaces" else pkg, fromlist=["_"])
    if not under(mod.__file__, prefix):
        fail(f"import {mod.__name__} loads {mod.__file__}, not from {prefix}")

import rclpy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

import cpt_interfaces.msg as m  # noqa: E402

names = sorted(n for n in dir(m) if hasattr(getattr(m, n), "get_fields_and_field_types"))
for n in names:
    msg = getattr(m, n)()
    if deserialize_message(serialize_message(msg), type(msg)) != msg:
        fail(f"cpt_interfaces/msg/{n} does not round-trip")
libs = {line.split()[-1] for line in open("/proc/self/maps") if "libcpt_interfaces__" in line}
stray = sorted(lib for lib in libs if not under(lib, install / "cpt_interfaces"))
if not libs or stray:
    fail(f"cpt_interfaces libraries not loaded from the install: {stray or 'none loaded'}")
print(f"imports: {len(pkgs)} packages from {install}; {len(names)} messages round-trip; "
      f"{len(libs)} libcpt_interfaces libraries from the install")

cli = install / "cpt_bringup" / "lib" / "cpt_bringup" / "cpt"
version = subprocess.run([str(cli), "--version"], capture_output=True, text=True, timeout=60)
if version.returncode != 0:
    fail(f"{cli} --version exited {version.returncode}: {version.stderr.strip()[-300:]}")
print(f"{cli.relative_to(install)} --version: {version.stdout.strip()}")

relay = install / "cpt_bringup" / "lib" / "cpt_bringup" / "cpt_relay_node"
args = [str(relay), "--ros-args", "-r", "__node:=cpt_colcon_check", "-r", "in:=/cpt_colcon_check/in",
        "-r", "out:=/cpt_colcon_check/out", "-p", "message_type:=cpt_interfaces/msg/GuidanceCommand"]
child = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
rclpy.init()
node = rclpy.create_node("cpt_colcon_checker")
got = []
pub = node.create_publisher(m.GuidanceCommand, "/cpt_colcon_check/in", 10)
node.create_subscription(m.GuidanceCommand, "/cpt_colcon_check/out", got.append, 10)
t0 = time.monotonic()
try:
    while "cpt_colcon_check" not in node.get_node_names() or pub.get_subscription_count() == 0 \
            or node.count_publishers("/cpt_colcon_check/out") == 0:
        if child.poll() is not None:
            fail(f"{relay.name} exited {child.returncode}: {child.stderr.read().strip()[-300:]}")
        if time.monotonic() - t0 > 30:
            fail(f"{relay.name} --ros-args -r __node:=cpt_colcon_check not discovered within 30 s")
        rclpy.spin_once(node, timeout_sec=0.05)
    child_libs = {line.split()[-1] for line in open(f"/proc/{child.pid}/maps") if "libcpt_interfaces__" in line}
    time.sleep(0.2)
    t1 = time.monotonic()
    while not got and time.monotonic() - t1 < 10:
        pub.publish(m.GuidanceCommand(behavior="colcon", active=True, heading=0.25))
        rclpy.spin_once(node, timeout_sec=0.1)
    if not got or got[0].heading != 0.25:
        fail(f"no GuidanceCommand came back through {relay.name}")
finally:
    node.destroy_node()
    rclpy.try_shutdown()
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
if child.returncode != 0:
    fail(f"{relay.name} exited {child.returncode} on SIGINT: {child.stderr.read().strip()[-300:]}")
if any(not under(lib, install / "cpt_interfaces") for lib in child_libs):
    fail(f"{relay.name} loaded cpt_interfaces libraries outside the install: {sorted(child_libs)}")
print(f"{relay.relative_to(install)} --ros-args -r __node:=cpt_colcon_check: discovered, relayed a "
      f"cpt_interfaces/msg/GuidanceCommand, clean exit on SIGINT (ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']})")
EOF
then
  echo "colcon_build: the colcon build succeeded but its install does not work on its own (see above)" >&2
  exit 1
fi
echo "colcon build ok: ${#pkgs[@]} packages in $install"
