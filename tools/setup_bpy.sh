#!/usr/bin/env bash
# Optional: Blender as a Python module (bpy, pinned) in a virtual environment of its own,
# build-bpy/venv (ignored by git), for Alembic files, the Blender add-on and the tests that
# compare with Blender. bpy pins numpy<2, so it never goes into the main environment, which
# tools/setup.sh sets up without it; sac finds this venv by itself (or $SAC_BPY_PYTHON).
# Idempotent; needs CPython 3.11 (bpy 4.5's wheel is cp311). Prints the time it took.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
VENV=${SAC_BPY_VENV:-build-bpy/venv}
BASE=${SAC_BPY_BASE_PYTHON:-python3}
PACKAGES="bpy==4.5.4 numpy==1.26.4 cffi==2.1.1"

if ! "$BASE" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "setup_bpy: $BASE is Python $("$BASE" -c 'import sys; print(sys.version.split()[0])'), bpy 4.5.4 needs 3.11" >&2
  exit 1
fi
[ -x "$VENV/bin/python" ] || "$BASE" -m venv "$VENV"
rm -f "$VENV/.sac-bpy-ok"     # sac takes the venv only once bpy imports in it (an interrupted install is not one)
if ! "$VENV/bin/python" -c 'import bpy, numpy, cffi, sys; sys.exit(bpy.app.version_string.split()[0] != "4.5.4")' 2>/dev/null; then
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check $PACKAGES 2>&1 | grep -v "Running pip as the 'root' user" || true
fi
"$VENV/bin/python" -c 'import bpy, numpy; print("setup_bpy: ok (bpy %s, numpy %s)" % (bpy.app.version_string, numpy.__version__))'
touch "$VENV/.sac-bpy-ok"
echo "setup_bpy: $VENV took $(( $(date +%s) - start )) s"
