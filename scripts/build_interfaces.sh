#!/usr/bin/env bash
# Generate the ROS interface packages under interfaces/ (tf2_msgs, ackermann_msgs, geographic_msgs,
# nav2_msgs: in this order, nav2_msgs needs geographic_msgs) into $VENV, each only when it is not
# importable there already (a ROS install provides them). nav2_msgs takes about 8 min on 2 cores.
# PACKAGES and INTERFACES_SRC (the folder holding them, default interfaces/) build others the same way:
# the real-launch tests build composition_interfaces from ../shared/vendor (scripts/setup_launch.sh).
# Builds with cmake + a C/C++ compiler in a separate build venv of pinned ROS build-tool wheels.
set -euo pipefail
VENV=${VENV:-.venv}
VENV=$(cd "$VENV" && pwd)
HERE=$(cd "$(dirname "$0")/.." && pwd)
PACKAGES=${PACKAGES:-"tf2_msgs ackermann_msgs geographic_msgs nav2_msgs"}
BUILD=${INTERFACES_BUILD:-$HERE/build/interfaces}
SRC=${INTERFACES_SRC:-$HERE/interfaces}

importable() {   # a generated package has msg/ or srv/ (composition_interfaces: services only)
  "$VENV/bin/python" -c "import importlib, sys; p = sys.argv[1]; importlib.import_module(p + ('.msg' if importlib.util.find_spec(p + '.msg') else '.srv'))" "$1" 2>/dev/null
}

missing=()
for pkg in $PACKAGES; do
  if ! importable "$pkg"; then missing+=("$pkg"); fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "interfaces: $PACKAGES importable, nothing to build"
  exit 0
fi
need=()
for tool in cmake cc c++ make; do command -v "$tool" >/dev/null || need+=("$tool"); done
if [ ${#need[@]} -gt 0 ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "interfaces: installing cmake and a C/C++ compiler (missing: ${need[*]})"
  (apt-get install -y -q cmake g++ make >/dev/null 2>&1) || { apt-get update -q >/dev/null && apt-get install -y -q cmake g++ make >/dev/null; }
fi
for tool in cmake cc c++ make; do
  command -v "$tool" >/dev/null || { echo "interfaces: error: '$tool' is needed to build ${missing[*]}" >&2; exit 2; }
done
echo "interfaces: generating ${missing[*]} into $VENV"
BVENV=$BUILD/venv
if [ ! -x "$BVENV/bin/python" ] || ! cmp -s "$HERE/interfaces/build-requirements.txt" "$BVENV/.requirements"; then
  rm -rf "$BVENV"
  "${PYTHON:-python3}" -m venv "$BVENV"
  "$BVENV/bin/python" -m pip install -q --upgrade "pip<26" 2>&1 | grep -v "^WARNING: Location" || true
  "$BVENV/bin/python" -m pip install -q -r "$HERE/interfaces/build-requirements.txt" 2>&1 | grep -v "^WARNING: Location" || true
  "$BVENV/bin/python" -c "import ament_package, catkin_pkg" || { echo "interfaces: error: build venv incomplete" >&2; exit 1; }
  cp "$HERE/interfaces/build-requirements.txt" "$BVENV/.requirements"
fi
PY_INCLUDE=$("$BVENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
NP_INCLUDE=$("$BVENV/bin/python" -c "import numpy; print(numpy.get_include())")
for pkg in "${missing[@]}"; do
  rm -rf "$BUILD/$pkg"
  (
    export AMENT_PREFIX_PATH="$VENV:$BVENV" PATH="$BVENV/bin:$PATH"
    cmake -S "$SRC/$pkg" -B "$BUILD/$pkg" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
      -DCMAKE_PREFIX_PATH="$VENV;$BVENV" -DPython3_EXECUTABLE="$BVENV/bin/python" \
      -DCMAKE_INSTALL_PREFIX="$VENV" -DCMAKE_PROJECT_INCLUDE="$HERE/interfaces/wheel_include_fix.cmake" \
      -DTT_PYTHON_INCLUDE="$PY_INCLUDE" -DTT_NUMPY_INCLUDE="$NP_INCLUDE" >"$BUILD/$pkg.log" 2>&1 &&
    cmake --build "$BUILD/$pkg" -j "$(nproc)" >>"$BUILD/$pkg.log" 2>&1 &&
    cmake --install "$BUILD/$pkg" >>"$BUILD/$pkg.log" 2>&1
  ) || { echo "interfaces: error: building $pkg failed; the log is $BUILD/$pkg.log" >&2; tail -20 "$BUILD/$pkg.log" >&2; exit 1; }
  importable "$pkg" || { echo "interfaces: error: $pkg built but does not import" >&2; exit 1; }
  echo "interfaces: $pkg installed"
done
