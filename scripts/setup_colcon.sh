#!/usr/bin/env bash
# colcon for the colcon-build test, from PyPI (test/colcon-requirements.txt, pinned, no other
# dependency pulled in) into $COLCON_PREFIX/site; its `colcon` script runs with the venv's
# interpreter, so the scripts it installs have rclpy. Cached: nothing is redone when it is there.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/.." && pwd)
VENV=${VENV:-$HERE/.venv}
PREFIX=${COLCON_PREFIX:-$HERE/build/colcon}
stamp="$PREFIX/.installed"
want=$(sha256sum "$HERE/test/colcon-requirements.txt" | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "setup_colcon: colcon already in $PREFIX/site"
  exit 0
fi
rm -rf "$PREFIX"
mkdir -p "$PREFIX"
"$VENV/bin/python" -m pip install -q --no-deps --target "$PREFIX/site" -r "$HERE/test/colcon-requirements.txt" 2>&1 \
  | grep -v "^WARNING: Location" || true
PYTHONPATH="$PREFIX/site" "$VENV/bin/python" -c "import colcon_core, colcon_ros, colcon_bash" \
  || { echo "setup_colcon: error: colcon does not import from $PREFIX/site" >&2; exit 1; }
echo "$want" > "$stamp"
echo "setup_colcon: colcon installed into $PREFIX/site"
