/* fuzz_common.h - helpers shared by the fuzz targets: a context (3 threads), and the repair of a
 * stream's checksums so that mutations reach the parsers behind them (a mutated byte
 * almost always breaks a crc, and a fuzzer would otherwise test only the crc checks). */
#ifndef SAC_FUZZ_COMMON_H
#define SAC_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"
#include "common/crc32.h"

/* The backend the targets run on: $SAC_FUZZ_BACKEND where set (such as "opencl": the
 * predictive decoder's pass 2 on the device), else "cpu". */
static inline const char *fuzz_backend(void)
{
    const char *b = getenv("SAC_FUZZ_BACKEND");
    return b && *b ? b : "cpu";
}

/* A context of fuzz_backend() on 3 threads: damaged streams reach the decoder's pool too. */
static inline sac_context *fuzz_context(void)
{
    sac_context_options o;
    sac_context_options_init(&o);
    o.backend = fuzz_backend();
    o.threads = 3;
    sac_context *ctx = NULL;
    if (sac_context_create(&o, &ctx) != SAC_OK) return NULL;
    return ctx;
}

/* Reports why the target rejects an outcome, with the context's last message, then aborts
 * (a crash for libFuzzer and for the replay driver). */
static inline void fuzz_fail(sac_context *ctx, sac_error e, const char *what)
{
    char text[1024] = "";
    if (ctx) sac_context_last_error(ctx, text, sizeof text);
    fprintf(stderr, "fuzz: %s (%s: %s)\n", what, sac_error_name(e), text);
    abort();
}

static inline uint32_t fuzz_le32(const uint8_t *p)
{
    return p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static inline void fuzz_put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

/* Rewrites the header crc and the crc of every section whose framing fits (doc/format.md:
 * 12-byte preamble + 48-byte header + crc, then type, reserved[3], length, payload, crc).
 * Returns 1 if a byte changed. */
static inline int fuzz_fix_crcs(uint8_t *s, size_t size)
{
    int changed = 0;
    if (size < 64) return 0;
    uint32_t c = sac__crc32(s, 60);
    if (fuzz_le32(s + 60) != c) {
        fuzz_put32(s + 60, c);
        changed = 1;
    }
    size_t p = 64;
    while (size - p >= 12) {
        uint32_t len = fuzz_le32(s + p + 4);
        if ((size_t)len > size - p - 12) break;
        c = sac__crc32(s + p, 8 + (size_t)len);
        if (fuzz_le32(s + p + 8 + len) != c) {
            fuzz_put32(s + p + 8 + len, c);
            changed = 1;
        }
        p += 12 + (size_t)len;
    }
    return changed;
}

#endif
