#!/usr/bin/env bash
# The installed library, as an engine uses it (run by tools/test.sh, after tools/setup.sh):
#  1. `meson install` of the build folder into a staging folder;
#  2. examples/player.c compiled against the staged library through pkg-config alone, run on
#     the bundled sample (encoded here), printing its decode time per frame; its frames must
#     equal the Python binding's decode of the same stream, bit for bit;
#     examples/player_ahead.c too (the decoding on a worker thread, a group ahead, with 2 loops
#     and a seek back): its frames must equal them as well;
#  3. where cmake exists: a CMake project that does find_package(libsac) builds the player too;
#  4. with SAC_CHECK_WHEEL=1: `pip install .` into a fresh venv, then `import sac` there.
# Usage: tools/check_install.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "check_install: meson install -C $BUILD --destdir $tmp/stage"
meson install -C "$BUILD" --destdir "$tmp/stage" --no-rebuild --quiet >/dev/null
pc=$(find "$tmp/stage" -name libsac.pc | head -n 1)
[ -n "$pc" ] || { echo "check_install: no libsac.pc installed" >&2; exit 1; }
export PKG_CONFIG_PATH="$(dirname "$pc")" PKG_CONFIG_SYSROOT_DIR="$tmp/stage"
staged() { local p; p=$(pkg-config --variable="$1" libsac); echo "$tmp/stage${p#$tmp/stage}"; }
libdir=$(staged libdir)
for f in "$libdir/libsac.so" "$(staged includedir)/sac.h" \
         "$libdir/cmake/libsac/libsacConfig.cmake" "$libdir/cmake/libsac/libsacConfigVersion.cmake"; do
  [ -e "$f" ] || { echo "check_install: not installed: $f" >&2; exit 1; }
done

echo "check_install: cc examples/player.c \$(pkg-config --cflags --libs libsac)"
cc -std=c99 -Wall -Wextra -Werror -O2 examples/player.c $(pkg-config --cflags --libs libsac) -o "$tmp/player"
python3 -m sac --quiet encode python/sac/data/cloth_vellum_drape.npz "$tmp/sample.sac" --backend cpu
# (grep without -q: it reads all of ldd's output, so ldd never dies of SIGPIPE, which pipefail
# would report as a failure)
LD_LIBRARY_PATH="$libdir" ldd "$tmp/player" | grep "$tmp/stage" >/dev/null \
  || { echo "check_install: the player does not load the installed libsac" >&2; exit 1; }
LD_LIBRARY_PATH="$libdir" "$tmp/player" "$tmp/sample.sac" --backend cpu --dump "$tmp/frames.f32" | tee "$tmp/player.out" \
  | awk 'NR <= 4 || /^decoded/'
grep -q "^frame 59: [0-9.]* ms" "$tmp/player.out"
python3 - "$tmp/sample.sac" "$tmp/frames.f32" <<'EOF'
import sys
import numpy as np
import sac
data = open(sys.argv[1], "rb").read()
_, frames = sac.decode(data, backend="cpu")
dumped = np.fromfile(sys.argv[2], dtype=np.float32).reshape(frames.shape)
assert np.array_equal(dumped, frames), "the player's frames differ from sac.decode's"
print("check_install: the player's %d frames equal sac.decode's, bit for bit" % len(frames))
EOF
echo "check_install: cc examples/player_ahead.c \$(pkg-config --cflags --libs libsac) -lpthread"
cc -std=c99 -Wall -Wextra -Werror -O2 examples/player_ahead.c $(pkg-config --cflags --libs libsac) -lpthread -o "$tmp/player_ahead"
LD_LIBRARY_PATH="$libdir" "$tmp/player_ahead" "$tmp/sample.sac" --backend cpu --fps 240 --loops 2 --quiet \
  --dump "$tmp/frames_ahead.f32" | tee "$tmp/player_ahead.out"
grep -q "^played 120 frames: render thread" "$tmp/player_ahead.out"
cmp "$tmp/frames.f32" "$tmp/frames_ahead.f32" \
  || { echo "check_install: player_ahead's frames differ from the player's" >&2; exit 1; }
echo "check_install: player_ahead's frames equal the player's, bit for bit"

if command -v cmake >/dev/null 2>&1; then
  echo "check_install: find_package(libsac) from CMake"
  mkdir -p "$tmp/cmake"
  cat > "$tmp/cmake/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.13)
project(player C)
find_package(libsac $(python3 tools/version.py) REQUIRED)
add_executable(player "$PWD/examples/player.c")
target_link_libraries(player PRIVATE libsac::sac)
EOF
  cmake -S "$tmp/cmake" -B "$tmp/cmake/build" -DCMAKE_PREFIX_PATH="$(staged prefix)" >/dev/null
  cmake --build "$tmp/cmake/build" >/dev/null
  LD_LIBRARY_PATH="$libdir" "$tmp/cmake/build/player" "$tmp/sample.sac" --backend cpu --quiet
fi

if [ "${SAC_CHECK_WHEEL:-0}" = 1 ]; then
  echo "check_install: pip install . in a fresh venv"
  start=$(date +%s)
  python3 -m venv "$tmp/venv"
  env -u SAC_LIBRARY -u PYTHONPATH "$tmp/venv/bin/pip" install -q --disable-pip-version-check . 2>&1 | grep -v "Running pip as the 'root' user" || true
  (cd "$tmp" && env -u SAC_LIBRARY -u PYTHONPATH "$tmp/venv/bin/python" -c "
import sac, sac._native as n
assert n.library_path.startswith('$tmp/venv'), n.library_path
print('check_install: wheel: sac', sac.__version__, 'loads', n.library_path)")
  echo "check_install: wheel build and install took $(( $(date +%s) - start )) s"
fi
echo "check_install: ok"
