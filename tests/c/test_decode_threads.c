/* test_decode_threads.c - the predictive decoder on the context's pool: every frame decodes
 * to the same bits with 1, 2 and 7 threads, whole-stream (sac_decode), frame by frame and
 * through sac_decoder_decode_range with random seeks and frame-at-a-time calls between the
 * ranges, with the temporal filter on and off, mixed references, I-frames and P-frames only;
 * the range call's argument errors; a decoder starts no thread (the process's thread count
 * is the context's); sac_decoder_estimate_memory bounds what a decoder allocates (counted
 * through the allocator hooks), within a factor of 2. Then all of it again (but the thread
 * count: an OpenCL runtime starts its own) with pass 2 on an OpenCL device, where there is
 * one with cl_khr_fp64 (and SAC_TEST_NO_DEVICE unset): the same bits as the C path's on 1
 * thread. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "threaded.h"
#include "sac.h"
#include "codec/decoder_state.h"
#include "predictive/postfilter.h"

#ifndef SIDE
#define SIDE 18
#endif
#define FRAMES 37

/* The sheet (threaded.h): SIDE x SIDE vertices, FRAMES frames. */
static void make_sheet(uint32_t **faces_out, size_t *ntris, float **frames_out)
{
    make_sheet_of(SIDE, FRAMES, faces_out, ntris, frames_out);
}

static const char *backend = "cpu"; /* the contexts' backend: "cpu", then "opencl" */

static sac_context *context(unsigned threads, const sac_allocator *a)
{
    sac_context_options o;
    sac_context_options_init(&o);
    o.backend = backend;
    o.threads = threads;
    o.allocator = a;
    sac_context *ctx = NULL;
    CHECK(sac_context_create(&o, &ctx) == SAC_OK, "a %s context of %u threads", backend, threads);
    return ctx;
}

static uint32_t rng_state = 12345;
static uint32_t rnd(uint32_t below)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (rng_state >> 8) % below;
}

/* Decodes data on threads threads three ways and compares every frame with ref bit for bit. */
static void check_threads(const char *what, const void *data, size_t size, const float *ref, size_t n, unsigned threads)
{
    const size_t n3 = 3 * n;
    sac_context *ctx = context(threads, NULL);
    if (!ctx) return;
    const unsigned before = process_threads();
    float *all = malloc(FRAMES * n3 * sizeof *all);
    CHECK(sac_decode(ctx, data, size, all, FRAMES * n3, NULL, 0) == SAC_OK, "%s, %u threads: sac_decode", what, threads);
    CHECK(memcmp(all, ref, FRAMES * n3 * sizeof *all) == 0, "%s, %u threads: sac_decode differs from 1 thread", what, threads);
    sac_decoder *d = NULL;
    CHECK(sac_decoder_create(ctx, data, size, &d) == SAC_OK, "%s: decoder", what);
    if (d && strcmp(backend, "cpu") != 0)
        CHECK(strncmp(sac_decoder_backend(d), "opencl:", 7) == 0, "%s: pass 2 on %s, not on the device", what, sac_decoder_backend(d));
    if (d) {
        for (int round = 0; round < 12; round++) {
            const size_t first = rnd(FRAMES), count = 1 + rnd((uint32_t)(FRAMES - first));
            memset(all, 0, count * n3 * sizeof *all);
            sac_error e = sac_decoder_decode_range(d, first, count, all, count * n3);
            CHECK(e == SAC_OK && memcmp(all, ref + first * n3, count * n3 * sizeof *all) == 0,
                  "%s, %u threads: frames %zu + %zu (error %d)", what, threads, first, count, e);
            CHECK(sac_decoder_position(d) == first + count, "%s: after a range, position %zu", what, sac_decoder_position(d));
            if (first + count < FRAMES) { /* frame-at-a-time goes on from there */
                e = sac_decoder_next_frame(d, all, n3);
                CHECK(e == SAC_OK && memcmp(all, ref + (first + count) * n3, n3 * sizeof *all) == 0, "%s: next frame after a range", what);
            }
            const size_t g = rnd(FRAMES);
            e = sac_decoder_seek(d, g);
            if (e == SAC_OK) e = sac_decoder_next_frame(d, all, n3);
            CHECK(e == SAC_OK && memcmp(all, ref + g * n3, n3 * sizeof *all) == 0, "%s, %u threads: seek to %zu", what, threads, g);
        }
        CHECK(sac_decoder_decode_range(d, 0, 0, all, n3) == SAC_ERROR_INVALID_ARGUMENT, "a range of 0 frames");
        CHECK(sac_decoder_decode_range(d, FRAMES - 2, 3, all, 3 * n3) == SAC_ERROR_INVALID_ARGUMENT, "a range past the end");
        CHECK(sac_decoder_decode_range(d, 0, 2, all, 2 * n3 - 1) == SAC_ERROR_BUFFER_TOO_SMALL, "a range's buffer too small");
        CHECK(sac_decoder_decode_range(d, 0, 1, NULL, n3) == SAC_ERROR_INVALID_ARGUMENT, "a NULL range buffer");
    }
    const unsigned during = strcmp(backend, "cpu") == 0 ? process_threads() : before;
    CHECK(before == during, "%s: the decoder started threads (%u before, %u after)", what, before, during);
    CHECK(during == 0 || during >= threads || strcmp(backend, "cpu") != 0, "%s: %u process threads for a context of %u", what,
          during, threads);
    sac_decoder_destroy(d);
    sac_context_destroy(ctx);
    free(all);
}

/* Bytes allocated now and at most, through the hooks (a header before each block keeps its size). */
typedef struct counter {
    size_t now, peak;
} counter;
static void *count_alloc(void *user, size_t size)
{
    counter *c = user;
    size_t *p = malloc(size + 16);
    if (!p) return NULL;
    p[0] = size;
    c->now += size;
    if (c->now > c->peak) c->peak = c->now;
    return (char *)p + 16;
}
static void count_free(void *user, void *ptr)
{
    if (!ptr) return;
    counter *c = user;
    size_t *p = (size_t *)((char *)ptr - 16);
    c->now -= p[0];
    free(p);
}

static void check_memory(const char *what, const void *data, size_t size, size_t n, unsigned threads)
{
    counter c = {0, 0};
    const sac_allocator a = {count_alloc, count_free, &c};
    sac_context *ctx = context(threads, &a);
    if (!ctx) return;
    sac_stream_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    CHECK(sac_stream_info_get(data, size, &info, NULL, 0) == SAC_OK, "%s: info", what);
    const size_t base = c.now;
    c.peak = base;
    sac_decoder *d = NULL;
    float *frame = malloc(3 * n * sizeof *frame);
    CHECK(sac_decoder_create(ctx, data, size, &d) == SAC_OK, "%s: decoder", what);
    while (d && sac_decoder_next_frame(d, frame, 3 * n) == SAC_OK) {}
    if (d) sac_decoder_seek(d, FRAMES / 2), sac_decoder_next_frame(d, frame, 3 * n);
    sac_decoder_destroy(d);
    const size_t peak = c.peak - base, est = sac_decoder_estimate_memory(&info, threads);
    CHECK(c.now == base, "%s: the decoder left %zu bytes allocated", what, c.now - base);
    CHECK(peak <= est && est <= 2 * peak, "%s, %u threads: peak %zu bytes, estimate %zu (want peak <= estimate <= 2 peak)",
          what, threads, peak, est);
    printf("%s, %u threads: peak %zu bytes, estimate %zu\n", what, threads, peak, est);
    free(frame);
    sac_context_destroy(ctx);
}

/* Every frame of data decoded on a C-path context of threads threads with the post-filter
 * set to filter, into out (FRAMES x n3 floats); 0 if a call failed. */
static int decode_all(const void *data, size_t size, unsigned threads, int filter, float *out, size_t n3)
{
    sac_context *ctx = context(threads, NULL);
    sac_decoder *d = NULL;
    int ok = ctx && sac_decoder_create(ctx, data, size, &d) == SAC_OK && sac_decoder_set_postfilter(d, filter) == SAC_OK;
    for (size_t f = 0; ok && f < FRAMES; f++) ok = sac_decoder_next_frame(d, out + f * n3, n3) == SAC_OK;
    sac_decoder_destroy(d);
    sac_context_destroy(ctx);
    return ok;
}

int main(void)
{
    uint32_t *F;
    size_t m;
    float *X;
    make_sheet(&F, &m, &X);
    const size_t n = SIDE * SIDE;
    struct {
        const char *what;
        int filter, mixed, gop;
        unsigned period;
    } cases[] = {
        {"filter on", 1, 8, 0, 0},
        {"filter off", 0, 8, 0, 0},
        {"mixed refs 4, I-frames every 16, groups of 4", 1, 4, 4, 16},
        {"P-frames only", 0, 8, 1, 0},
    };
    /* a device that takes pass 2: an OpenCL context whose backend string names no C path */
    sac_context_options co;
    sac_context_options_init(&co);
    co.backend = "opencl";
    sac_context *probe = NULL;
    const int device = !getenv("SAC_TEST_NO_DEVICE") && sac_context_create(&co, &probe) == SAC_OK &&
                       !strstr(sac_context_backend(probe), "C path");
    printf("pass 2 on a device: %s\n", device ? sac_context_backend(probe) : "no device with cl_khr_fp64 (skipped)");
    sac_context_destroy(probe);
    sac_context *enc_ctx = context(1, NULL);
    float *unfiltered = malloc(FRAMES * 3 * n * sizeof *unfiltered); /* case 0 decoded without its filter */
    int have_unfiltered = 0;
    for (size_t c = 0; c < sizeof cases / sizeof *cases && enc_ctx; c++) {
        sac_encode_options o;
        sac_encode_options_init(&o);
        o.step = 0.05;
        o.temporal_filter = cases[c].filter;
        o.mixed_refs = (unsigned)cases[c].mixed;
        o.gop = (unsigned)cases[c].gop;
        o.iframe_period = cases[c].period;
        void *data = NULL;
        size_t size = 0;
        sac_error e = sac_encode(enc_ctx, &o, n, m, FRAMES, F, X, &data, &size, NULL, NULL);
        CHECK(e == SAC_OK, "%s: encode (%d)", cases[c].what, e);
        if (e != SAC_OK) continue;
        float *ref = malloc(FRAMES * 3 * n * sizeof *ref);
        sac_context *one = context(1, NULL);
        sac_decoder *d = NULL;
        CHECK(one && sac_decoder_create(one, data, size, &d) == SAC_OK, "%s: decoder on 1 thread", cases[c].what);
        for (size_t f = 0; d && f < FRAMES; f++)
            CHECK(sac_decoder_next_frame(d, ref + 3 * n * f, 3 * n) == SAC_OK, "%s: frame %zu on 1 thread", cases[c].what, f);
        sac_decoder_destroy(d);
        sac_context_destroy(one);
        if (c == 0 && unfiltered) { /* without its filter: the same frames on 1 and 7 threads, not the filtered ones */
            float *seven = malloc(FRAMES * 3 * n * sizeof *seven);
            have_unfiltered = decode_all(data, size, 1, 0, unfiltered, 3 * n);
            CHECK(have_unfiltered, "%s: decoding with the post-filter off", cases[c].what);
            CHECK(seven && decode_all(data, size, 7, 0, seven, 3 * n) &&
                      memcmp(seven, unfiltered, FRAMES * 3 * n * sizeof *seven) == 0,
                  "%s: without the post-filter, 7 threads differ from 1", cases[c].what);
            CHECK(memcmp(unfiltered, ref, FRAMES * 3 * n * sizeof *ref) != 0, "%s: the post-filter moved nothing", cases[c].what);
            free(seven);
        }
        if (c == 1 && have_unfiltered) /* the filtered stream's frame sections are this one's */
            CHECK(memcmp(unfiltered, ref, FRAMES * 3 * n * sizeof *ref) == 0,
                  "the filtered stream without its filter differs from the unfiltered stream");
        if (c == 0 && !getenv("SAC_TEST_NO_DEVICE")) { /* where the post-filter runs: the device only where named */
            const char *names[2] = {"auto", "opencl"};
            for (int b = 0; b < 2; b++) {
                sac_context_options ao;
                sac_context_options_init(&ao);
                ao.backend = names[b];
                sac_context *ac = NULL;
                sac_decoder *ad = NULL;
                if (sac_context_create(&ao, &ac) != SAC_OK || strncmp(sac_context_backend(ac), "opencl:", 7) != 0 ||
                    (b == 1 && !device)) {
                    sac_context_destroy(ac);
                    continue;
                }
                CHECK(sac_decoder_create(ac, data, size, &ad) == SAC_OK && ad->pf, "%s: a decoder on %s", cases[c].what, names[b]);
                if (ad && ad->pf)
                    CHECK(strcmp(sac__postfilter_table_name(ad->pf), b ? "opencl" : "cpu") == 0,
                          "%s: the post-filter on %s under \"%s\" (%s)", cases[c].what, sac__postfilter_table_name(ad->pf), names[b],
                          sac_context_backend(ac));
                sac_decoder_destroy(ad);
                sac_context_destroy(ac);
            }
        }
        for (int b = 0; b < 2; b++) {
            if (b == 1 && !device) break;
            backend = b ? "opencl" : "cpu";
            if (b) check_threads(cases[c].what, data, size, ref, n, 1);
            check_threads(cases[c].what, data, size, ref, n, 2);
            check_threads(cases[c].what, data, size, ref, n, 7);
            check_memory(cases[c].what, data, size, n, 1);
            check_memory(cases[c].what, data, size, n, 7);
        }
        backend = "cpu";
        free(ref);
        sac_free(enc_ctx, data);
    }
    sac_context_destroy(enc_ctx);
    free(unfiltered);
    CHECK(sac_decoder_set_postfilter(NULL, 1) == SAC_ERROR_INVALID_ARGUMENT, "set_postfilter of no decoder");
    sac_context *ctx = context(1, NULL);
    sac_encode_options o;
    sac_encode_options_init(&o);
    o.step = 0.05;
    void *data = NULL;
    size_t size = 0;
    sac_decoder *d = NULL;
    if (ctx && sac_encode(ctx, &o, n, m, FRAMES, F, X, &data, &size, NULL, NULL) == SAC_OK &&
        sac_decoder_create(ctx, data, size, &d) == SAC_OK) {
        char msg[256];
        CHECK(sac_decoder_set_postfilter(d, 2) == SAC_ERROR_INVALID_ARGUMENT && sac_decoder_last_error(d, msg, sizeof msg) &&
                  strstr(msg, "enabled is 2"),
              "set_postfilter(2)");
        CHECK(sac_decoder_set_postfilter(d, -1) == SAC_ERROR_INVALID_ARGUMENT, "set_postfilter(-1)");
        CHECK(sac_decoder_set_postfilter(d, 0) == SAC_OK && sac_decoder_set_postfilter(d, 1) == SAC_OK, "set_postfilter(0, 1)");
    } else {
        CHECK(0, "an encode and a decoder for set_postfilter's checks");
    }
    sac_decoder_destroy(d);
    sac_free(ctx, data);
    sac_context_destroy(ctx);
    sac_stream_info none;
    memset(&none, 0, sizeof none);
    CHECK(sac_decoder_estimate_memory(&none, 1) == 0 && sac_decoder_estimate_memory(NULL, 1) == 0, "estimate of no stream");
    free(F);
    free(X);
    return failures != 0;
}
