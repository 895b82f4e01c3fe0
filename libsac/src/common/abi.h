/* abi.h - how the public structs that begin with struct_size are filled in, so that a program
 * built against an older sac.h (a smaller struct) and a newer library never writes past it. */
#ifndef SAC_COMMON_ABI_H
#define SAC_COMMON_ABI_H

#include <stddef.h>
#include <string.h>

/* Copies the first size bytes of defaults (a full struct of full bytes, struct_size first)
 * into dst, zero beyond full, and sets dst's struct_size to size. Writes exactly size bytes;
 * nothing where size cannot hold struct_size. */
static inline void sac__struct_init(void *dst, size_t size, const void *defaults, size_t full)
{
    if (!dst || size < sizeof(size_t)) return;
    memset(dst, 0, size);
    memcpy(dst, defaults, size < full ? size : full);
    memcpy(dst, &size, sizeof size);
}

#endif
