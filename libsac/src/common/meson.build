sac_sources += files('alloc.c', 'error.c', 'bytes.c', 'crc32.c', 'cholesky.c')
