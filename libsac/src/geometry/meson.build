# geometry: what the predictive mode's fits need (decoder too), and the paper mode's fields and rotations.
sac_dec_sources += files('gradient.c', 'polar.c', 'horn.c', 'local_fit.c', 'mix.c', 'normals.c')
sac_full_sources += files('rotation.c', 'fields.c')
