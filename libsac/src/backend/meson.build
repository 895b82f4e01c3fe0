# backend: the context (decoder too); the stage API and its OpenCL implementation.
sac_dec_sources += files('context.c', 'opencl.c')
sac_full_sources += files('stages.c', 'opencl_rhs.c', 'opencl_stages.c')
