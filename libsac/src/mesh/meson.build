# sources of this stage (owned by its stage): sac_sources += files(...)
sac_sources += files('topology.c', 'reorder.c')
sac_sources += files('laplacian.c')
