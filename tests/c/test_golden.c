/* test_golden.c - the golden streams of tests/golden (written by make_golden.py): each valid
 * stream decodes to frames whose SHA-256 is the recorded one, so an accidental change of the
 * bitstream or of the decoder's arithmetic fails here; each damaged stream fails with its
 * recorded error after its recorded number of frames, frame by frame and through sac_decode;
 * and every prefix of the valid streams stops with an error, never a crash (run it under
 * ASan or valgrind for the out-of-bounds part). All of it on 1 thread and on 7 (the
 * context's pool: the same bits, the same errors), the prefixes on 1.
 *
 * The folder is argv[1], else $SAC_GOLDEN_DIR, else ../golden next to this source file
 * (meson runs tests from the build root, where __FILE__ is a relative path). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"

#include "check.h"

/* ---- SHA-256 (FIPS 180-4), small and slow: the streams decode to a few KB */
typedef struct sha256 {
    uint32_t h[8];
    uint8_t buf[64];
    size_t used;
    uint64_t bits;
} sha256;

static const uint32_t K256[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98,
    0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786,
    0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8,
    0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13,
    0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819,
    0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a,
    0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
    0xc67178f2};

static uint32_t ror(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

static void sha_block(sha256 *s, const uint8_t *p)
{
    uint32_t w[64], v[8];
    for (int i = 0; i < 16; i++) w[i] = (uint32_t)p[4 * i] << 24 | (uint32_t)p[4 * i + 1] << 16 | (uint32_t)p[4 * i + 2] << 8 | p[4 * i + 3];
    for (int i = 16; i < 64; i++) {
        uint32_t s0 = ror(w[i - 15], 7) ^ ror(w[i - 15], 18) ^ (w[i - 15] >> 3);
        uint32_t s1 = ror(w[i - 2], 17) ^ ror(w[i - 2], 19) ^ (w[i - 2] >> 10);
        w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    memcpy(v, s->h, sizeof v);
    for (int i = 0; i < 64; i++) {
        uint32_t t1 = v[7] + (ror(v[4], 6) ^ ror(v[4], 11) ^ ror(v[4], 25)) + ((v[4] & v[5]) ^ (~v[4] & v[6])) + K256[i] + w[i];
        uint32_t t2 = (ror(v[0], 2) ^ ror(v[0], 13) ^ ror(v[0], 22)) + ((v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]));
        memmove(v + 1, v, 7 * sizeof *v);
        v[4] += t1;
        v[0] = t1 + t2;
    }
    for (int i = 0; i < 8; i++) s->h[i] += v[i];
}

static void sha_init(sha256 *s)
{
    static const uint32_t h0[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                   0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
    memcpy(s->h, h0, sizeof h0);
    s->used = 0;
    s->bits = 0;
}

static void sha_update(sha256 *s, const void *data, size_t n)
{
    const uint8_t *p = data;
    s->bits += 8 * (uint64_t)n;
    while (n--) {
        s->buf[s->used++] = *p++;
        if (s->used == 64) {
            sha_block(s, s->buf);
            s->used = 0;
        }
    }
}

static void sha_hex(sha256 *s, char out[65])
{
    uint64_t bits = s->bits;
    uint8_t pad = 0x80, zero = 0, len[8];
    sha_update(s, &pad, 1);
    while (s->used != 56) sha_update(s, &zero, 1);
    for (int i = 0; i < 8; i++) len[i] = (uint8_t)(bits >> (56 - 8 * i));
    sha_update(s, len, 8);
    for (int i = 0; i < 8; i++) sprintf(out + 8 * i, "%08x", (unsigned)s->h[i]);
}

/* Little-endian float32 bytes, as the manifest's hashes are defined. */
static void sha_floats(sha256 *s, const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        uint8_t b[4] = {(uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16), (uint8_t)(u >> 24)};
        sha_update(s, b, 4);
    }
}

/* ---- files */
static uint8_t *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *buf = malloc(n > 0 ? (size_t)n : 1);
    if (buf && n > 0 && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    *size = n > 0 ? (size_t)n : 0;
    return buf;
}

static const char *code_name(sac_error e) { return e == SAC_OK ? "ok" : sac_error_name(e); }

/* Frame-by-frame: the error that stops decoding and the frames before it (-1: create fails).
 * sha gets the frames' hash when every frame decodes and the stream ends cleanly. */
static sac_error decode_frames(sac_context *ctx, const uint8_t *data, size_t size, long *frames, char sha[65])
{
    sac_decoder *d = NULL;
    sac_error e = sac_decoder_create(ctx, data, size, &d);
    *frames = -1;
    sha[0] = 0;
    if (e != SAC_OK) return e;
    sac_stream_info info;
    info.struct_size = sizeof info;
    sac_decoder_info(d, &info);
    float *pos = malloc(3 * info.nverts * sizeof *pos);
    sha256 s;
    sha_init(&s);
    long ok = 0;
    while ((size_t)ok < info.nframes && (e = sac_decoder_next_frame(d, pos, 3 * info.nverts)) == SAC_OK) {
        sha_floats(&s, pos, 3 * info.nverts);
        ok++;
    }
    if ((size_t)ok == info.nframes) {
        e = sac_decoder_next_frame(d, pos, 3 * info.nverts);
        if (e == SAC_ERROR_END_OF_STREAM) {
            e = SAC_OK;
            sha_hex(&s, sha);
        }
    }
    *frames = ok;
    free(pos);
    sac_decoder_destroy(d);
    return e;
}

static void check_entry(sac_context *ctx, const char *dir, const char *file, const char *expect, long want_frames,
                        const char *want_sha, int prefixes)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    size_t size = 0;
    uint8_t *data = read_file(path, &size);
    CHECK(data != NULL, "cannot read %s", path);
    if (!data) return;
    long frames = 0;
    char sha[65];
    sac_error e = decode_frames(ctx, data, size, &frames, sha);
    CHECK(strcmp(code_name(e), expect) == 0 && frames == want_frames, "%s: %s after %ld frames, expected %s after %ld",
          file, code_name(e), frames, expect, want_frames);
    if (e == SAC_OK) CHECK(strcmp(sha, want_sha) == 0, "%s: decoded frames hash to %s, expected %s", file, sha, want_sha);

    /* sac_decode agrees */
    sac_stream_info info;
    info.struct_size = sizeof info;
    if (sac_stream_info_get(data, size, &info, NULL, 0) == SAC_OK) {
        size_t cap = info.nframes * info.nverts * 3;
        float *all = malloc(cap * sizeof *all);
        sac_error e2 = sac_decode(ctx, data, size, all, cap, NULL, 0);
        CHECK(e2 == e, "%s: sac_decode gives %s, frame by frame %s", file, code_name(e2), code_name(e));
        if (e2 == SAC_OK) {
            sha256 s;
            char sha2[65];
            sha_init(&s);
            sha_floats(&s, all, cap);
            sha_hex(&s, sha2);
            CHECK(strcmp(sha2, want_sha) == 0, "%s: sac_decode's frames hash to %s", file, sha2);
        }
        free(all);
    } else {
        CHECK(want_frames == -1, "%s: no stream info, yet it opens", file);
    }

    /* every prefix stops with an error (truncated, or unsupported for a cut magic) */
    size_t opened = 0;
    for (size_t cut = 0; prefixes && cut < size; cut++) {
        long f = 0;
        char s2[65];
        sac_error pe = decode_frames(ctx, data, cut, &f, s2);
        CHECK(pe == SAC_ERROR_TRUNCATED_STREAM || (pe == SAC_ERROR_UNSUPPORTED_VERSION && cut < 8),
              "%s: prefix of %zu bytes gives %s", file, cut, code_name(pe));
        if (f >= 0) opened++;
    }
    if (prefixes) printf("  %s: %zu prefixes, %zu opened, each stopped with an error\n", file, size, opened);
    free(data);
}

int main(int argc, char **argv)
{
    char dir[4096];
    const char *env = getenv("SAC_GOLDEN_DIR");
    if (argc > 1) snprintf(dir, sizeof dir, "%s", argv[1]);
    else if (env && *env) snprintf(dir, sizeof dir, "%s", env);
    else {
        snprintf(dir, sizeof dir, "%s", __FILE__);
        char *slash = strrchr(dir, '/');
        if (slash) *slash = 0;
        else snprintf(dir, sizeof dir, ".");
        strncat(dir, "/../golden", sizeof dir - strlen(dir) - 1);
    }
    char path[4200];
    snprintf(path, sizeof path, "%s/MANIFEST.txt", dir);
    FILE *m = fopen(path, "r");
    if (!m) {
        printf("FAIL: cannot open %s (pass the golden folder as argv[1] or $SAC_GOLDEN_DIR)\n", path);
        return 1;
    }
    int valid = 0, damaged = 0;
    /* every stream on 1 thread and on 7 (the pool's path: the same bits and the same errors) */
    const unsigned thread_counts[] = {1, 7};
    for (unsigned tc = 0; tc < 2; tc++) {
        sac_context_options o;
        sac_context_options_init(&o);
        o.backend = "cpu";
        o.threads = thread_counts[tc];
        sac_context *ctx = NULL;
        if (sac_context_create(&o, &ctx) != SAC_OK) {
            fclose(m);
            printf("FAIL: no cpu context\n");
            return 1;
        }
        rewind(m);
        valid = damaged = 0;
        char line[512];
        while (fgets(line, sizeof line, m)) {
            char file[256], expect[64], sha[80];
            long frames;
            if (line[0] == '#' || line[0] == '\n') continue;
            if (sscanf(line, "%255s %63s %ld %79s", file, expect, &frames, sha) != 4) {
                CHECK(0, "bad manifest line: %s", line);
                continue;
            }
            int ok = strcmp(expect, "ok") == 0;
            /* every prefix of the first valid stream of each mode (the slow part; on 1 thread) */
            int prefixes = tc == 0 && ok && (strcmp(file, "paper-sheet.sac") == 0 || strcmp(file, "predictive-sheet.sac") == 0);
            check_entry(ctx, dir, file, expect, frames, sha, prefixes);
            if (ok) valid++;
            else damaged++;
        }
        sac_context_destroy(ctx);
    }
    fclose(m);
    CHECK(valid >= 3 && damaged >= 10, "the manifest lists %d valid and %d damaged streams", valid, damaged);
    printf("golden: %d valid streams decode to their hashes, %d damaged ones fail as recorded, on 1 and 7 threads\n", valid, damaged);
    printf("%s\n", failures ? "FAILED" : "all golden checks passed");
    return failures != 0;
}
