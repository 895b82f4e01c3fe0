# backend: the context and the backend interface's tables (the decoder too: the C reference,
# the post-filter's stage); the stage API and the OpenCL launchers.
sac_dec_sources += files('context.c', 'cpu.c', 'opencl.c')
sac_full_sources += files('stages.c', 'opencl_stages.c', 'opencl_backend.c', 'opencl_pred.c')
