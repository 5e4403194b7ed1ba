#!/usr/bin/env bash
# The real launch / launch_ros for the tests, from ../shared/vendor (no registry serves them):
# composition_interfaces generated into $VENV like the package's own interfaces, launch and launch_ros
# (and their two PyPI dependencies, test/launch-requirements.txt) into $LAUNCH_PREFIX/site, which the
# tests put on PYTHONPATH. Both are cached: nothing is redone when they are already there.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
VENV=${VENV:-$HERE/.venv}
VENDOR=${VENDOR:-$HERE/../shared/vendor}
PREFIX=${LAUNCH_PREFIX:-$HERE/build/launch}
if [ ! -d "$VENDOR/ros2-launch/launch" ] || [ ! -d "$VENDOR/ros2-launch_ros/launch_ros" ]; then
  echo "setup_launch: error: no launch sources in $VENDOR" >&2
  exit 2
fi
PACKAGES=composition_interfaces INTERFACES_SRC="$VENDOR/ros2-composition_interfaces" VENV="$VENV" \
  "$HERE/scripts/build_interfaces.sh"
stamp="$PREFIX/.installed"
want=$(cat "$HERE/test/launch-requirements.txt" "$VENDOR/ros2-launch/launch/package.xml" \
       "$VENDOR/ros2-launch_ros/launch_ros/package.xml" | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "setup_launch: launch and launch_ros already in $PREFIX/site"
  exit 0
fi
rm -rf "$PREFIX"
mkdir -p "$PREFIX"
"$VENV/bin/python" -m pip install -q --no-deps --target "$PREFIX/site" "$VENDOR/ros2-launch/launch" \
  "$VENDOR/ros2-launch_ros/launch_ros" -r "$HERE/test/launch-requirements.txt" 2>&1 | grep -v "^WARNING: Location" || true
PYTHONPATH="$PREFIX/site" "$VENV/bin/python" -c "import launch, launch_ros.actions" \
  || { echo "setup_launch: error: launch_ros does not import from $PREFIX/site" >&2; exit 1; }
echo "$want" > "$stamp"
echo "setup_launch: launch and launch_ros installed into $PREFIX/site"
