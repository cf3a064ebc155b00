#!/usr/bin/env bash
# Build tf2_msgs/msg/TFMessage (interfaces/tf2_msgs) into a venv: C/C++/Fast DDS type support in
# $VENV/lib, the Python package in its site-packages. Called by `make setup`; ~35 s on 2 cores.
# Skipped when `import tf2_msgs.msg` already works (e.g. a sourced ROS 2 install provides it).
# usage: scripts/build_tf2_msgs.sh [VENV]   (default: .venv of the repository)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="$(cd "${1:-$root/.venv}" && pwd)"
py="$venv/bin/python"
if "$py" -c 'from tf2_msgs.msg import TFMessage' 2>/dev/null; then
  echo ">>> tf2_msgs already importable: not rebuilt"; exit 0
fi
build="$(mktemp -d /tmp/tf2_msgs_build.XXXXXX)"
trap 'rm -rf "$build"' EXIT
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" CMAKE_PREFIX_PATH="$venv"
echo ">>> building tf2_msgs (TFMessage) into $venv (log: $build/build.log while it runs)"
if ! { cmake -S "$root/interfaces/tf2_msgs" -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" \
         -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
       && cmake --build "$build" -j "$(nproc)" && cmake --install "$build"; } >"$build/build.log" 2>&1; then
  tail -30 "$build/build.log"; echo "tf2_msgs build failed (needs cmake, gcc, g++; see above)" >&2; exit 1
fi
"$py" -c 'from tf2_msgs.msg import TFMessage; TFMessage()' && echo ">>> tf2_msgs built"
