#!/usr/bin/env bash
# The whole test suite (after tools/setup.sh): the C tests, the sanitizer stages (ASan+UBSan,
# valgrind), then pytest twice — with OpenCL gone (no ICD platform at all) and with PoCL as
# the only platform. The last line is pytest's.
set -euo pipefail
cd "$(dirname "$0")/.."

# The optional test-only Python packages (OpenMesh compiles for ~2 minutes the first time).
python3 -m pip install -q --disable-pip-version-check openmesh DracoPy meshoptimizer zstandard 2>&1 | grep -v "Running pip as the 'root' user" || true

echo "== C tests (meson test)"
meson test -C build --print-errorlogs

echo "== the installed library: pkg-config and CMake consumers, the C player on the bundled sample, the wheel"
SAC_CHECK_WHEEL=1 bash tools/check_install.sh build

echo "== the decoder-only build (build-dec): no CHOLMOD/ARPACK/BLAS/OpenCL, the player on the bundled sample"
bash tools/check_decoder_only.sh build-dec

# ---- sanitizers: an ASan+UBSan build (clang) in a second build folder, its C tests and a
# subset of pytest on its library; valgrind on the C tests of the plain build. About 7 minutes.
san_start=$(date +%s)
echo "== sanitizers: ASan+UBSan build (clang, build-asan) and its C tests"
if [ ! -f build-asan/build.ninja ]; then
  CC=clang meson setup build-asan -Db_sanitize=address,undefined -Db_lundef=false --buildtype=debugoptimized >/dev/null
fi
ninja -C build-asan >/dev/null
ubsan=halt_on_error=1:print_stacktrace=1
UBSAN_OPTIONS=$ubsan LSAN_OPTIONS="suppressions=$PWD/tools/lsan-pocl.supp" \
  ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1 meson test -C build-asan --print-errorlogs -t 3
echo "== sanitizers: pytest (binding, codec, command-line files, mutation, input checks, B-frames, local fits, reorder, both orders kept, intra grid and drift cap, mixed references, temporal filter, vertex steps, threads, format 2.0, decode-speed levels; no rate-control searches) on the ASan+UBSan library"
# The Python process is not instrumented: the ASan runtime must be loaded first, and CPython's
# deliberate leaks at exit are not reported. Left out here (they run in both pytest runs
# below): the rate-control searches, a dozen encodes each of the same code paths. With them
# this pytest took 634 s on the 2-core machine (libsac 0.7.0, whose mixed references make
# encodes 3 to 4 times slower), without them 177 s.
LD_PRELOAD="$(clang -print-file-name=libclang_rt.asan-x86_64.so)" ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=$ubsan \
  SAC_LIBRARY="$PWD/build-asan/libsac/libsac.so" python3 -m pytest -q -p no:cacheprovider \
  tests/python/test_binding.py tests/python/test_codec.py tests/python/test_cli_files.py tests/python/test_mutation.py \
  tests/python/test_input_checks.py tests/python/test_gop.py tests/python/test_fits.py tests/python/test_reorder.py \
  tests/python/test_keep_orders.py tests/python/test_intra_drift.py tests/python/test_mixed_refs.py tests/python/test_temporal_filter.py tests/python/test_vertex_steps.py tests/python/test_threads.py \
  tests/python/test_format2.py tests/python/test_decode_speed.py \
  -k "not rate_control and not error_targets and not papers_own_sted and not cost_fewer_bits_at_the_same_sted and not chooses_the_group_size"
echo "== sanitizers: ThreadSanitizer (clang, build-tsan): the pool's, the threaded decoder's and the threaded encoder's C tests"
# Only their three targets are built (the internal library and them); about 2 minutes with the build
# (test_encode_threads: 8 s under TSan on the 2-core machine).
if [ ! -f build-tsan/build.ninja ]; then
  CC=clang meson setup build-tsan -Db_sanitize=thread -Db_lundef=false --buildtype=debugoptimized >/dev/null
fi
ninja -C build-tsan tests/test_pool tests/test_decode_threads tests/test_encode_threads >/dev/null
TSAN_OPTIONS=halt_on_error=1 build-tsan/tests/test_pool
TSAN_OPTIONS=halt_on_error=1 SAC_TEST_NO_DEVICE=1 build-tsan/tests/test_decode_threads  # the C path's pool: PoCL's own threads are not TSan's to judge
TSAN_OPTIONS=halt_on_error=1 timeout 300 build-tsan/tests/test_encode_threads
echo "== valgrind: the C tests of build (C path; without the OpenCL tests and the three slowest under valgrind; --fair-sched for the pool's threads)"
# Excluded: codec (its every-prefix loop, ~7 min under valgrind; test_golden decodes every
# prefix of two streams instead), spectral (~3 min of eigen solves), opencl_* (PoCL compiles
# kernels under valgrind for minutes; they pass with tools/valgrind-pocl.supp; so does
# fuzz_decode_replay_device, the corpus on the device), decode_threads
# (four encodes; it runs under ASan above, and the pool's own test, pool, runs here). encode_threads
# stays (85 s under valgrind): its phase-1 arrays start uninitialized, which only valgrind checks.
vg_tests=$(meson test -C build --list 2>/dev/null | sed 's/^[^:]*://' | grep -vxE 'codec|spectral|opencl_.*|decode_threads|fuzz_decode_replay_device')
OCL_ICD_VENDORS=/nonexistent meson test -C build --print-errorlogs -t 4 \
  --wrap="valgrind --fair-sched=yes --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite --suppressions=$PWD/tools/valgrind-pocl.supp" \
  $vg_tests
echo "sanitizers: $(( $(date +%s) - san_start )) s"

# ---- web: the decoder as WebAssembly (web/) in headless chromium. Set-up here (apt emscripten
# and chromium, npm ci of web/package-lock.json, web/build.sh; bounded), the browser tests
# (tests/python/test_web.py) in the PoCL pytest below, failing, not skipping, if a piece is
# missing (SAC_EXPECT_WEB).
echo "== web: set-up of the WebAssembly decoder and its browser tests (web/setup.sh)"
web_start=$(date +%s)
timeout 480 bash web/setup.sh
export SAC_EXPECT_WEB=1
echo "web set-up: $(( $(date +%s) - web_start )) s"

# ---- Blender (optional): bpy 4.5.4 pins numpy<2, so tools/setup_bpy.sh gives it a venv of its own
# (build-bpy/venv; the main environment never gets it). Its tests (the add-on's round trips, Alembic,
# skinned glTF against Blender's importer) run here once (the install bounded to 300 s: 150 s measured
# with no pip cache on a loaded 2-core machine; the tests to 300 s) and are switched off
# (SAC_BPY_PYTHON empty) for the two full pytest runs below.
bpy_start=$(date +%s)
echo "== Blender (bpy in build-bpy/venv): the add-on, Alembic, skinned glTF against Blender's importer"
if timeout 300 bash tools/setup_bpy.sh; then
  timeout 300 python3 -m pytest -q -p no:cacheprovider \
    tests/python/test_blender_addon.py tests/python/test_alembic.py tests/python/test_gltf_skin.py
else
  echo "bpy: tools/setup_bpy.sh failed or ran out of time: the Blender tests skip"
fi
echo "bpy: $(( $(date +%s) - bpy_start )) s"
export SAC_BPY_PYTHON=""

echo "== pytest without any OpenCL platform (the C path)"
OCL_ICD_VENDORS=/nonexistent SAC_EXPECT_NO_OPENCL=1 python3 -m pytest -q tests/python -p no:cacheprovider

echo "== pytest with PoCL"
python3 -m pytest -q tests/python -p no:cacheprovider
