# common: errors, allocator hooks, byte I/O, checksums, a small dense Cholesky.
sac_dec_sources += files('alloc.c', 'error.c', 'bytes.c', 'crc32.c', 'cholesky.c')
