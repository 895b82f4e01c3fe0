# libsac: Spectral Animation Compression. The version lives in one place: sac.h.
project('libsac', 'c',
  version: run_command('python3', files('tools/version.py'), check: true).stdout().strip(),
  license: 'MIT',
  meson_version: '>=1.1.0',
  default_options: ['c_std=c99', 'warning_level=2', 'buildtype=release', 'b_ndebug=if-release'])

cc = meson.get_compiler('c')
# Every decoded bit is part of the format, so no multiply and add may fuse into one rounding:
# clang contracts by default, GCC outside ISO mode, wherever the target has FMA (aarch64).
add_project_arguments(cc.get_supported_arguments('-ffp-contract=off'), language: 'c')
python3 = find_program('python3')

m_dep = cc.find_library('m', required: false)
# WebAssembly without shared memory starts no threads: the pool runs on the caller alone
# (contexts there are made with threads = 1), so no -pthread and no atomics in the module.
if host_machine.system() == 'emscripten'
  thread_dep = dependency('', required: false)
else
  thread_dep = dependency('threads')
endif
# The decoder-only build: the predictive mode's decoder in plain C99, without CHOLMOD,
# ARPACK, BLAS or OpenCL (a paper-mode stream is refused with SAC_ERROR_UNSUPPORTED).
decoder_only = get_option('decoder_only')
sac_inc = include_directories('libsac/include', 'libsac/src')
sac_c_args = ['-D_POSIX_C_SOURCE=200809L', '-DSAC_EXPERIMENTAL']
if decoder_only
  sac_c_args += ['-DSAC_DECODER_ONLY=1']
  opencl_dep = disabler()
  kernels_embedded = []
else
  # SuiteSparse 5.x ships no pkg-config file (see doc/dependencies in the README).
  cholmod_dep = cc.find_library('cholmod', has_headers: ['suitesparse/cholmod.h'])
  arpack_dep = dependency('arpack')
  blas_dep = dependency('openblas', required: false)
  if not blas_dep.found()
    blas_dep = dependency('blas')
  endif
  opencl_dep = dependency('OpenCL', required: get_option('opencl'))
  if opencl_dep.found()
    sac_c_args += ['-DSAC_HAVE_OPENCL=1', '-DCL_TARGET_OPENCL_VERSION=120']
  endif
  subdir('kernels')
endif

subdir('libsac')
subdir('examples')
if not decoder_only
  subdir('tests')
  subdir('cmake')
  subdir('python')
endif
