# spectral: manifold harmonic bases (paper mode).
sac_full_sources += files('basis_rule.c', 'symeig.c', 'mhb.c', 'fingerprint.c', 'projection.c')
