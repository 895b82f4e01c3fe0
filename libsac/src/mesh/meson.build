# mesh: topology checks (decoder too); vertex reordering and the cotangent Laplacian (encoder, paper mode).
sac_dec_sources += files('topology.c')
sac_full_sources += files('reorder.c', 'laplacian.c')
