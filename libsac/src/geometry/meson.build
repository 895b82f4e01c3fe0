sac_sources += files('gradient.c', 'polar.c', 'rotation.c', 'fields.c', 'local_fit.c', 'mix.c', 'normals.c')
