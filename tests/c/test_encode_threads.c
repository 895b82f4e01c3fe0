/* test_encode_threads.c - the predictive encoder on the context's pool: with 1, 2 and 7
 * threads it writes the same bytes, the same reconstruction and the same statistics, for a
 * fixed step with B-frames, mixed references, the temporal filter and I-frames; P-frames
 * only; the rate control with both error targets (its every search: caps, vertex steps);
 * and a rate target with the vertex steps. Each stream decodes to the encoder's
 * reconstruction. A progress callback's cancel at a given frame stops every thread count
 * there, with the same message; an encode starts no thread, and allocates only on the
 * calling thread (the allocator hooks need not be thread-safe). */
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "threaded.h"
#include "sac.h"

#define SIDE 14
#define FRAMES 33

/* The sheet (threaded.h): SIDE x SIDE vertices, FRAMES frames. */
static void make_sheet(uint32_t **faces_out, size_t *ntris, float **frames_out)
{
    make_sheet_of(SIDE, FRAMES, faces_out, ntris, frames_out);
}

/* Allocator hooks that count the calls made on a thread other than the test's. */
static pthread_t main_thread;
static size_t foreign_allocs = 0;
static void *hook_alloc(void *user, size_t size)
{
    (void)user;
    if (!pthread_equal(pthread_self(), main_thread)) __atomic_add_fetch(&foreign_allocs, 1, __ATOMIC_RELAXED);
    return malloc(size);
}
static void hook_free(void *user, void *ptr)
{
    (void)user;
    if (ptr && !pthread_equal(pthread_self(), main_thread)) __atomic_add_fetch(&foreign_allocs, 1, __ATOMIC_RELAXED);
    free(ptr);
}
static const sac_allocator hooks = {hook_alloc, hook_free, NULL};

static sac_context *context(unsigned threads)
{
    sac_context_options o;
    sac_context_options_init(&o);
    o.backend = "cpu";
    o.threads = threads;
    o.allocator = &hooks;
    sac_context *ctx = NULL;
    CHECK(sac_context_create(&o, &ctx) == SAC_OK, "a cpu context of %u threads", threads);
    return ctx;
}

typedef struct result {
    sac_error err;
    void *data;
    size_t size;
    float *recon;
    sac_encode_stats st;
    char msg[256];
} result;

static size_t cancel_at = 0; /* the progress callback cancels once this many frames are done (0: never) */
static int progress(void *user, size_t done, size_t total)
{
    (void)user, (void)total;
    return cancel_at && done >= cancel_at;
}

static result encode(sac_context *ctx, const sac_encode_options *o, size_t n, size_t m, const uint32_t *F, const float *X)
{
    result r;
    memset(&r, 0, sizeof r);
    r.recon = malloc(FRAMES * 3 * n * sizeof *r.recon);
    memset(&r.st, 0, sizeof r.st);
    r.st.struct_size = sizeof r.st;
    const unsigned before = process_threads();
    r.err = sac_encode(ctx, o, n, m, FRAMES, F, X, &r.data, &r.size, r.recon, &r.st);
    CHECK(process_threads() == before, "the encode left %u threads running, %u before", process_threads(), before);
    if (r.err != SAC_OK) sac_context_last_error(ctx, r.msg, sizeof r.msg);
    return r;
}

/* Encodes with o on 1, 2 and 7 threads; every output must be the 1-thread one's. */
static void check_case(const char *what, const sac_encode_options *o, size_t n, size_t m, const uint32_t *F,
                       const float *X, sac_context *const ctx[3], const unsigned threads[3])
{
    result ref = encode(ctx[0], o, n, m, F, X);
    CHECK(ref.err == SAC_OK, "%s: encode on 1 thread (%s)", what, ref.msg);
    if (ref.err != SAC_OK) return;
    printf("%s: %zu bytes, %u passes, step %g\n", what, ref.size, ref.st.rate_iterations, ref.st.step);
    /* the stream decodes to the encoder's reconstruction */
    float *dec = malloc(FRAMES * 3 * n * sizeof *dec);
    const sac_error de = sac_decode(ctx[0], ref.data, ref.size, dec, FRAMES * 3 * n, NULL, 0);
    CHECK(de == SAC_OK, "%s: decode (%d)", what, de);
    if (de == SAC_OK)
        CHECK(memcmp(dec, ref.recon, FRAMES * 3 * n * sizeof *dec) == 0, "%s: the decoded frames are not the reconstruction", what);
    free(dec);
    for (int k = 1; k < 3; k++) {
        result r = encode(ctx[k], o, n, m, F, X);
        CHECK(r.err == SAC_OK, "%s: encode on %u threads (%s)", what, threads[k], r.msg);
        if (r.err == SAC_OK) {
            CHECK(r.size == ref.size && memcmp(r.data, ref.data, r.size) == 0, "%s, %u threads: %zu bytes, not the 1-thread stream (%zu)",
                  what, threads[k], r.size, ref.size);
            CHECK(memcmp(r.recon, ref.recon, FRAMES * 3 * n * sizeof *r.recon) == 0, "%s, %u threads: another reconstruction", what,
                  threads[k]);
            CHECK(r.st.rate_iterations == ref.st.rate_iterations && r.st.step == ref.st.step && r.st.kg == ref.st.kg &&
                      r.st.sted == ref.st.sted && r.st.bytes_pframes == ref.st.bytes_pframes &&
                      r.st.bytes_iframes == ref.st.bytes_iframes,
                  "%s, %u threads: other statistics (%u passes, step %g; 1 thread: %u, %g)", what, threads[k],
                  r.st.rate_iterations, r.st.step, ref.st.rate_iterations, ref.st.step);
        }
        sac_free(ctx[k], r.data);
        free(r.recon);
    }
    sac_free(ctx[0], ref.data);
    free(ref.recon);
}

int main(void)
{
    uint32_t *F;
    size_t m;
    float *X;
    make_sheet(&F, &m, &X);
    const size_t n = SIDE * SIDE;
    main_thread = pthread_self();
    const unsigned threads[3] = {1, 2, 7};
    sac_context *ctx[3] = {context(1), context(2), context(7)};
    if (!ctx[0] || !ctx[1] || !ctx[2]) return 1;

    sac_encode_options o;
    sac_encode_options_init(&o);
    o.step = 0.05;
    o.gop = 8;
    o.iframe_period = 16;
    o.temporal_filter = 1;
    check_case("step 0.05: B-frames, 8 mixed references, the filter, I-frames every 16", &o, n, m, F, X, ctx, threads);

    sac_encode_options_init(&o);
    o.step = 0.03;
    o.gop = 1;
    o.mixed_refs = 0;
    check_case("step 0.03: P-frames only, no mix", &o, n, m, F, X, ctx, threads);

    sac_encode_options_init(&o);
    o.target_sted = 0.02;
    o.target_kg = 0.5;
    o.reorder = 1;
    check_case("target_sted 0.02 and target_kg 0.5 (every search), reordered", &o, n, m, F, X, ctx, threads);

    sac_encode_options_init(&o);
    o.target_bpvf = 6;
    o.vertex_steps = 1;
    o.gop = 4;
    check_case("target_bpvf 6, vertex steps, groups of 4", &o, n, m, F, X, ctx, threads);

    /* a cancel stops every thread count at the same frame, with the same message, and
     * writes nothing */
    sac_encode_options_init(&o);
    o.step = 0.05;
    o.progress = progress;
    cancel_at = 11;
    char first[256] = "";
    for (int k = 0; k < 3; k++) {
        result r = encode(ctx[k], &o, n, m, F, X);
        CHECK(r.err == SAC_ERROR_CANCELLED && r.data == NULL, "cancel on %u threads: %d", threads[k], r.err);
        CHECK(strstr(r.msg, "cancelled") != NULL, "cancel on %u threads: message '%s'", threads[k], r.msg);
        if (k == 0) memcpy(first, r.msg, sizeof first);
        else CHECK(strcmp(first, r.msg) == 0, "cancel on %u threads: '%s', on 1: '%s'", threads[k], r.msg, first);
        sac_free(ctx[k], r.data);
        free(r.recon);
    }
    cancel_at = 0;
    CHECK(foreign_allocs == 0, "%zu allocator calls on the pool's threads", foreign_allocs);

    for (int k = 0; k < 3; k++) sac_context_destroy(ctx[k]);
    free(F);
    free(X);
    return failures != 0;
}
