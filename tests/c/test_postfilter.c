/* test_postfilter.c - the temporal post-filter's two ways through a segment
 * (predictive/postfilter.c, sac__postfilter_segment): the encoder's whole pass (every target's
 * estimate from one sweep, each frame's fits made once for all the targets whose window holds
 * it; backend.h, sac_backend_filter_pass.estimates) against its per-target loop (a table
 * without postfilter_pass), on 1 and 3 threads and inline; then the decoder, given the
 * strengths the encoder chose, against the encoder's output.
 *
 * Tolerance 0: the strengths are the same bytes and every output frame has the same bits (the
 * decoder repeats the encoder's filter, so a bit off would be a mismatch). Some strengths
 * must be neither 0 nor 16, so that the blend is seen to run. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "backend/context.h"
#include "predictive/postfilter.h"

#define SIDE 17
#define N (SIDE * SIDE)
#define M (2 * (SIDE - 1) * (SIDE - 1))
#define GOP 8
#define PASSES 2

static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* The segment's frames: a sheet bending over time (target), and decoded = target plus noise
 * of about a step (what the filter removes). in[0] is the anchor a. */
static void make_frames(uint32_t *faces, double *target, double *decoded)
{
    size_t t = 0;
    for (int y = 0; y + 1 < SIDE; y++)
        for (int x = 0; x + 1 < SIDE; x++) {
            const uint32_t v = (uint32_t)(y * SIDE + x);
            const uint32_t f[6] = {v, v + 1, v + SIDE + 1, v, v + SIDE + 1, v + SIDE};
            memcpy(faces + 3 * t, f, sizeof f);
            t += 2;
        }
    unsigned long long s = 99;
    for (int f = 0; f <= GOP; f++)
        for (int v = 0; v < N; v++) {
            const double u = (double)(v % SIDE) / (SIDE - 1), w = (double)(v / SIDE) / (SIDE - 1);
            double *p = target + 3 * ((size_t)f * N + (size_t)v), *q = decoded + 3 * ((size_t)f * N + (size_t)v);
            p[0] = u, p[1] = w, p[2] = 0.2 * sin(3.0 * u + 0.3 * f) * cos(2.0 * w);
            for (int r = 0; r < 3; r++) q[r] = p[r] + 0.004 * (uniform(&s) - 0.5);
        }
}

/* One segment through pf (encoder: target given, kappa written; decoder: kappa read). */
static void run(sac_postfilter *pf, const double *decoded, const double *target, uint8_t *kappa, double *out)
{
    const double *in[GOP + 1], *tg[GOP];
    double *o[GOP];
    for (int f = 0; f <= GOP; f++) in[f] = decoded + 3 * (size_t)f * N;
    for (int f = 0; f < GOP; f++) tg[f] = target ? target + 3 * (size_t)(f + 1) * N : NULL, o[f] = out + 3 * (size_t)f * N;
    sac__postfilter_segment(pf, 0, GOP, 0, PASSES, in, target ? tg : NULL, kappa, o);
}

int main(void)
{
    static uint32_t faces[3 * M];
    static double target[(GOP + 1) * 3 * N], decoded[(GOP + 1) * 3 * N], out[4][GOP * 3 * N], dec_out[GOP * 3 * N];
    uint8_t kappa[4][PASSES * GOP];
    make_frames(faces, target, decoded);
    sac_backend per_target = sac__backend_cpu; /* the same C table without its whole pass */
    per_target.postfilter_pass = NULL;
    const char *names[4] = {"whole pass, 3 threads", "per target, 3 threads", "whole pass, inline", "whole pass, 1 thread"};
    for (int w = 0; w < 4; w++) {
        sac_context_options co;
        sac_context_options_init(&co);
        co.backend = "cpu";
        co.threads = w == 3 ? 1 : 3;
        sac_context *ctx = NULL;
        sac_message msg;
        msg.text[0] = 0;
        sac_postfilter *pf = NULL;
        CHECK(sac_context_create(&co, &ctx) == SAC_OK, "a context");
        CHECK(sac__postfilter_create(NULL, &msg, N, M, faces, GOP, &pf) == SAC_OK, "%s: create: %s", names[w], msg.text);
        if (!ctx || !pf) return 1;
        if (w != 2) CHECK(sac__postfilter_bind_table(pf, ctx, w == 1 ? &per_target : &sac__backend_cpu, &msg) == SAC_OK, "%s: bind", names[w]);
        memset(kappa[w], 0xff, sizeof kappa[w]);
        run(pf, decoded, target, kappa[w], out[w]);
        if (w > 0) {
            CHECK(memcmp(kappa[w], kappa[0], sizeof kappa[0]) == 0, "%s: other strengths than the whole pass on 3 threads", names[w]);
            CHECK(memcmp(out[w], out[0], sizeof out[0]) == 0, "%s: other frames than the whole pass on 3 threads", names[w]);
        }
        if (w == 0) { /* the decoder, given the strengths, gives the encoder's frames */
            run(pf, decoded, NULL, kappa[0], dec_out);
            CHECK(memcmp(dec_out, out[0], sizeof dec_out) == 0, "the decoder's frames differ from the encoder's");
        }
        sac__postfilter_destroy(pf);
        sac_context_destroy(ctx);
    }
    int blended = 0;
    for (int i = 0; i < PASSES * GOP; i++) blended += kappa[0][i] > 0 && kappa[0][i] < SAC_POSTFILTER_ONE;
    CHECK(blended >= GOP / 2, "only %d of %d strengths blend (neither 0 nor 16)", blended, PASSES * GOP);
    printf("test_postfilter: strengths");
    for (int i = 0; i < PASSES * GOP; i++) printf(" %u", kappa[0][i]);
    printf("; %d failures\n", failures);
    return failures != 0;
}
