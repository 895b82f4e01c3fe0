#!/usr/bin/env bash
# Builds libsac's decoder as WebAssembly: meson's decoder-only static library for emscripten
# (web/emscripten.ini, in build-wasm-plain/), then emcc links it with src/sac_web.c into an
# ES module, web/dist/sac_decoder_plain.{js,wasm}. With --simd also a -msimd128 build
# (build-wasm-simd/, dist/sac_decoder_simd.*; createSacDecoder({ simd: true })), which
# web/bench.py measures: it decodes no faster than the plain one beyond the noise
# (bench/README.md), so the package ships the plain build. Needs emcc (apt: emscripten).
# Usage: bash web/build.sh [--simd]
set -euo pipefail
cd "$(dirname "$0")/.."
export NODE_PATH=/usr/share/nodejs   # emcc's JS optimizer needs Debian's acorn under a non-Debian node
variants=plain
if [ "${1:-}" = --simd ]; then variants="plain simd"; fi
out=web/dist
mkdir -p "$out"

exports='_sac_version_string,_sac_error_name,_sac_context_destroy,_sac_context_last_error,'
exports+='_sac_decoder_create,_sac_decoder_destroy,_sac_decoder_faces,_sac_decoder_next_frame,'
exports+='_sac_decoder_position,_sac_decoder_seek,_sac_decoder_set_postfilter,_sac_decoder_last_error,_sacweb_context_create,'
exports+='_sacweb_info,_malloc,_free'
link_flags=(-O3 --no-entry -sMODULARIZE=1 -sEXPORT_ES6=1 -sEXPORT_NAME=createSacModule
  -sENVIRONMENT=web,worker -sALLOW_MEMORY_GROWTH=1 -sFILESYSTEM=0 -sTOTAL_STACK=1048576
  "-sEXPORTED_FUNCTIONS=$exports" -sEXPORTED_RUNTIME_METHODS=[] -sINCOMING_MODULE_JS_API=[locateFile,wasmBinary,instantiateWasm])

for variant in $variants; do
  dir="build-wasm-$variant"
  simd=()
  c_args="['-fno-exceptions']"
  if [ "$variant" = simd ]; then
    simd=(-msimd128)
    c_args="['-fno-exceptions', '-msimd128']"
  fi
  if [ ! -f "$dir/build.ninja" ]; then
    meson setup "$dir" --cross-file web/emscripten.ini -Ddecoder_only=true -Ddefault_library=static \
      -Db_staticpic=false --buildtype=release -Dc_args="$c_args" >"${TMPDIR:-/tmp}/sac-web-setup.log" 2>&1 ||
      { cat "${TMPDIR:-/tmp}/sac-web-setup.log"; rm -rf "$dir"; exit 1; }
  fi
  ninja -C "$dir" libsac/libsac.a >/dev/null
  wasm="$out/sac_decoder_$variant.wasm"
  # relink only when the library, the helper or this script changed
  if [ -f "$wasm" ] && [ -z "$(find "$dir/libsac/libsac.a" web/src/sac_web.c web/build.sh -newer "$wasm")" ]; then
    continue
  fi
  emcc "${simd[@]}" -O3 -std=c99 -Wall -Wextra -Ilibsac/include -c web/src/sac_web.c -o "$dir/sac_web.o"
  emcc "${simd[@]}" "${link_flags[@]}" "$dir/sac_web.o" "$dir/libsac/libsac.a" -o "$out/sac_decoder_$variant.js"
done
ls -l "$out"/*.wasm
