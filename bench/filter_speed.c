/* filter_speed.c - times the predictive mode's temporal post-filter as the decoder runs it
 * (sac__postfilter_segment over one segment, every strength 16, SAC_POSTFILTER_PASSES passes)
 * on each backend table, in one run: cpu on 1 thread, cpu on the machine's threads, and the
 * OpenCL table (the first device, or $SAC_BENCH_DEVICE). Checks that every table's output
 * has the bits of the first.
 *
 *   filter_speed FRAMES.bin REPS
 *   FRAMES.bin: u64 n, u64 m, u64 t (2..65), faces (m x 3 u32), frames (t x n x 3 f64); the
 *   segment is (0, t - 1].
 *
 * Prints one line per table: the median of REPS segments, per segment and per frame (after one
 * warm-up segment that builds the kernel). Link: the internal archive and OpenCL.
 * Build: cc -std=c99 -O2 -D_POSIX_C_SOURCE=200809L -DSAC_HAVE_OPENCL=1
 *   -DCL_TARGET_OPENCL_VERSION=120 -Ilibsac/include -Ilibsac/src bench/filter_speed.c
 *   build/libsac/libsac_internal.a -lOpenCL -lcholmod -larpack -lopenblas -lm -lpthread */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "backend/context.h"
#include "predictive/postfilter.h"

#define MAX_REPS 50

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: filter_speed FRAMES.bin REPS\n");
        return 2;
    }
    int reps = atoi(argv[2]);
    FILE *f = fopen(argv[1], "rb");
    uint64_t h[3];
    if (reps < 1 || reps > MAX_REPS || !f || fread(h, sizeof h[0], 3, f) != 3 || h[2] < 2 || h[2] > 65) {
        fprintf(stderr, "filter_speed: bad arguments or %s unreadable\n", argv[1]);
        return 2;
    }
    const size_t n = (size_t)h[0], m = (size_t)h[1], t = (size_t)h[2], len = t - 1;
    uint32_t *faces = malloc(3 * m * sizeof *faces);
    double *x = malloc(t * 3 * n * sizeof *x), *y = malloc(2 * len * 3 * n * sizeof *y);
    uint8_t kappa[SAC_POSTFILTER_PASSES * 64];
    if (!faces || !x || !y || fread(faces, sizeof *faces, 3 * m, f) != 3 * m ||
        fread(x, sizeof *x, t * 3 * n, f) != t * 3 * n) {
        fprintf(stderr, "filter_speed: %s is short\n", argv[1]);
        return 3;
    }
    fclose(f);
    memset(kappa, 16, sizeof kappa);
    const double *in[65];
    double *out[2][64];
    for (size_t i = 0; i < t; i++) in[i] = x + i * 3 * n;
    for (int o = 0; o < 2; o++)
        for (size_t i = 0; i < len; i++) out[o][i] = y + ((size_t)o * len + i) * 3 * n;
    const char *dev = getenv("SAC_BENCH_DEVICE");
    char cl_name[300];
    snprintf(cl_name, sizeof cl_name, "opencl%s%s", dev ? ":" : "", dev ? dev : "");
    const char *backends[3] = {"cpu", "cpu", cl_name};
    const unsigned threads[3] = {1, 0, 0};
    printf("%zu vertices, a segment of %zu frames, %d passes\n", n, len, SAC_POSTFILTER_PASSES);
    for (int b = 0; b < 3; b++) {
        sac_context_options o;
        sac_context_options_init(&o);
        o.backend = backends[b];
        o.threads = threads[b];
        sac_context *ctx = NULL;
        sac_postfilter *pf = NULL;
        sac_message msg;
        msg.text[0] = 0;
        if (sac_context_create(&o, &ctx) != SAC_OK ||
            sac__postfilter_create(NULL, &msg, n, m, faces, (unsigned)len, &pf) != SAC_OK ||
            sac__postfilter_bind(pf, ctx, &msg) != SAC_OK) {
            printf("  %s: not run (%s)\n", backends[b], msg.text);
            sac__postfilter_destroy(pf);
            sac_context_destroy(ctx);
            continue;
        }
        double times[MAX_REPS];
        double *const *dst = out[b == 0 ? 0 : 1];
        sac__postfilter_segment(pf, 0, len, 0, SAC_POSTFILTER_PASSES, in, NULL, kappa, dst); /* warm-up */
        for (int r = 0; r < reps; r++) {
            double t0 = now();
            sac__postfilter_segment(pf, 0, len, 0, SAC_POSTFILTER_PASSES, in, NULL, kappa, dst);
            times[r] = now() - t0;
        }
        qsort(times, (size_t)reps, sizeof *times, cmp);
        const double med = times[reps / 2];
        int same = b == 0 || memcmp(out[0][0], out[1][0], len * 3 * n * sizeof(double)) == 0;
        printf("  %-70s threads %u: %.1f ms per segment, %.2f ms per frame; output %s%s%s\n", sac_context_backend(ctx),
               sac__pool_threads(ctx->pool), 1e3 * med, 1e3 * med / (double)len,
               b == 0 ? "(the reference)" : same ? "bit-identical" : "DIFFERS",
               sac__postfilter_fallback(pf)[0] ? "; fell back: " : "", sac__postfilter_fallback(pf));
        sac__postfilter_destroy(pf);
        sac_context_destroy(ctx);
    }
    free(faces);
    free(x);
    free(y);
    return 0;
}
