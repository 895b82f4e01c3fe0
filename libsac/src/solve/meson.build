# solve: the Poisson reconstruction (paper mode).
sac_full_sources += files('poisson.c')
