# Each pipeline stage's folder lists its own sources (one file per algorithm): those the
# decoder-only build needs in sac_dec_sources, the encoder's and the paper mode's in
# sac_full_sources.
sac_dec_sources = files('src/metrics.c')
sac_full_sources = []
subdir('src/common')
subdir('src/mesh')
subdir('src/geometry')
subdir('src/coding')
subdir('src/codec')
subdir('src/predictive')
subdir('src/backend')
subdir('src/spectral')
subdir('src/solve')
subdir('src/paper')

if decoder_only
  sac_sources = sac_dec_sources
  sac_deps = [m_dep, thread_dep]
else
  sac_sources = sac_dec_sources + sac_full_sources
  sac_deps = [m_dep, cholmod_dep, arpack_dep, blas_dep, thread_dep]
  if opencl_dep.found()
    sac_deps += opencl_dep
  endif
endif

sac_lib_kwargs = {
  'include_directories': sac_inc,
  'c_args': sac_c_args,
  'gnu_symbol_visibility': 'hidden',
  'dependencies': sac_deps,
  'version': meson.project_version(),
  'install': true,
}
# shared, static or both by meson's default_library (the decoder-only build in CI: both)
libsac = library('sac', sac_sources, kernels_embedded, kwargs: sac_lib_kwargs)
if not decoder_only
  # Tests link a static archive too, so they can reach internal (sac__) functions.
  libsac_internal = static_library('sac_internal', sac_sources, kernels_embedded,
    include_directories: sac_inc,
    c_args: sac_c_args,
    dependencies: sac_deps,
    install: false)
  libsac_internal_dep = declare_dependency(link_with: libsac_internal, include_directories: sac_inc,
    dependencies: sac_deps, compile_args: sac_c_args)
endif

libsac_dep = declare_dependency(link_with: libsac, include_directories: include_directories('include'))
install_headers('include/sac.h')
pkg = import('pkgconfig')
pkg.generate(libsac, name: 'libsac', filebase: 'libsac',
  description: 'Spectral Animation Compression for triangle-mesh animations')
