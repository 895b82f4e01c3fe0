#!/usr/bin/env bash
# The decoder-only build (meson -Ddecoder_only=true: the predictive decoder in C99, libm and
# pthreads only), as an engine that only plays streams links it (run by tools/test.sh after
# tools/setup.sh): it builds as a shared and a static library with no CHOLMOD, ARPACK, BLAS or
# OpenCL; examples/player.c, linked statically against it, plays the bundled sample and its
# frames equal the full library's sac.decode bit for bit; a paper-mode stream is refused with
# SAC_ERROR_UNSUPPORTED. Prints the libraries' sizes.
# Usage: tools/check_decoder_only.sh [BUILD_DIR]   (default: build-dec)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build-dec}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ ! -f "$BUILD/build.ninja" ]; then
  meson setup "$BUILD" -Ddecoder_only=true -Ddefault_library=both --buildtype=release >/dev/null
fi
ninja -C "$BUILD" >/dev/null
so=$(ls "$BUILD"/libsac/libsac.so.*.*.* | head -n 1)
for dep in cholmod arpack blas lapack OpenCL; do
  if ldd "$so" | grep -i "lib$dep" >/dev/null; then echo "check_decoder_only: $so links $dep" >&2; exit 1; fi
done
cc -std=c99 -Wall -Wextra -Werror -O2 -Ilibsac/include examples/player.c "$BUILD/libsac/libsac.a" -lm -lpthread \
  -o "$tmp/player"
python3 -m sac --quiet encode python/sac/data/cloth_vellum_drape.npz "$tmp/sample.sac" --backend cpu
python3 -m sac --quiet encode python/sac/data/cloth_vellum_drape.npz "$tmp/paper.sac" --mode paper --bases 40 --error-bound 100 --backend cpu
"$tmp/player" "$tmp/sample.sac" --dump "$tmp/frames.f32" --quiet
python3 - "$tmp/sample.sac" "$tmp/frames.f32" <<'PY'
import sys
import numpy as np
import sac
_, frames = sac.decode(open(sys.argv[1], "rb").read(), backend="cpu")
dumped = np.fromfile(sys.argv[2], dtype=np.float32).reshape(frames.shape)
assert np.array_equal(dumped, frames), "the decoder-only player's frames differ from sac.decode's"
print("check_decoder_only: %d frames equal the full library's, bit for bit" % len(frames))
PY
set +e
out=$("$tmp/player" "$tmp/paper.sac" --quiet 2>&1)
rc=$?
set -e
if [ "$rc" -ne 2 ] || ! echo "$out" | grep -q SAC_ERROR_UNSUPPORTED; then
  echo "check_decoder_only: a paper-mode stream was not refused (rc $rc): $out" >&2
  exit 1
fi
echo "check_decoder_only: a paper-mode stream is refused: ${out#*: }"
strip -o "$tmp/libsac.so" "$so"
echo "check_decoder_only: sizes: shared $(stat -c %s "$so") bytes ($(stat -c %s "$tmp/libsac.so") stripped)," \
     "static $(stat -c %s "$BUILD/libsac/libsac.a") bytes, player (static) $(stat -c %s "$tmp/player") bytes"
