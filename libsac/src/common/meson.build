# common: errors, allocator hooks, byte I/O, checksums, a small dense Cholesky, the thread pool.
sac_dec_sources += files('alloc.c', 'error.c', 'bytes.c', 'crc32.c', 'cholesky.c', 'pool.c')
