/* test_input_checks.c - what sac_encode does with bad or unusual meshes (README.md, "Input
 * checks"), in both modes: errors (NaN/Inf, out-of-range and repeated indices, a frame 0
 * without any triangle of non-zero area, a paper-mode mesh too small for the float32 basis
 * fingerprint), each with a message that names the problem; and the cases that are handled
 * (zero-area triangles, non-manifold edges, repeated triangles, isolated vertices,
 * inconsistent orientation, a mirrored frame), each of which must encode, decode to the
 * encoder's reconstruction bit for bit, and stay close to the input. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"

#include "check.h"

enum { G = 6, NV = G * G, NF = 3, MAXV = NV + 2, MAXT = 2 * (G - 1) * (G - 1) + 2 };

static uint32_t faces[3 * MAXT];
static float frames[NF * MAXV * 3];

static size_t grid(void)
{
    size_t m = 0;
    for (uint32_t y = 0; y + 1 < G; y++)
        for (uint32_t x = 0; x + 1 < G; x++) {
            uint32_t a = y * G + x, c = a + G;
            uint32_t f[6] = {a, a + 1, c + 1, a, c + 1, c};
            memcpy(faces + 3 * m, f, sizeof f);
            m += 2;
        }
    return m;
}

/* A sheet bending over NF frames; n >= NV: extra vertices sit above the sheet. */
static void animate(size_t n)
{
    for (size_t f = 0; f < NF; f++)
        for (size_t i = 0; i < n; i++) {
            float *p = frames + (f * n + i) * 3;
            double u = (double)(i % G) / (G - 1), v = (double)(i / G % G) / (G - 1);
            p[0] = (float)u;
            p[1] = (float)(v + 0.05 * (double)f * u);
            p[2] = (float)(0.1 * (double)f * u * u + (i >= NV ? 0.3 : 0.0));
        }
}

/* Encodes in the given mode; returns the error, the message in msg, stats in *st. On success
 * also checks the decode and the distance to the input (max abs error < tol). */
static sac_error encode(sac_context *ctx, int mode, size_t n, size_t m, char *msg, size_t msg_size,
                        sac_encode_stats *st, double tol, const char *what)
{
    sac_encode_options o;
    sac_encode_options_init(&o);
    o.mode = (sac_mode)mode;
    if (mode == SAC_MODE_PAPER) o.bases = 10;
    void *data = NULL;
    size_t size = 0;
    memset(st, 0, sizeof *st);
    st->struct_size = sizeof *st;
    float *rec = malloc(sizeof(float) * NF * n * 3), *dec = malloc(sizeof(float) * NF * n * 3);
    sac_error e = sac_encode(ctx, &o, n, m, NF, faces, frames, &data, &size, rec, st);
    msg[0] = 0;
    if (e != SAC_OK) sac_context_last_error(ctx, msg, msg_size);
    if (e == SAC_OK) {
        sac_error d = sac_decode(ctx, data, size, dec, NF * n * 3, NULL, 0);
        CHECK(d == SAC_OK, "%s (mode %d): the stream does not decode: %s", what, mode, sac_error_name(d));
        CHECK(d != SAC_OK || memcmp(dec, rec, sizeof(float) * NF * n * 3) == 0,
              "%s (mode %d): decoded frames differ from the reconstruction", what, mode);
        double err = 0;
        for (size_t i = 0; i < NF * n * 3; i++) err = fmax(err, fabs((double)rec[i] - (double)frames[i]));
        CHECK(err < tol, "%s (mode %d): max error %g >= %g", what, mode, err, tol);
        sac_free(ctx, data);
    } else {
        CHECK(data == NULL && size == 0, "%s: outputs set on failure", what);
    }
    free(rec);
    free(dec);
    return e;
}

static void expect_error(sac_context *ctx, int mode, size_t n, size_t m, sac_error want, const char *needle,
                         const char *what)
{
    char msg[512];
    sac_encode_stats st;
    sac_error e = encode(ctx, mode, n, m, msg, sizeof msg, &st, 0, what);
    CHECK(e == want, "%s (mode %d): %s, expected %s", what, mode, sac_error_name(e), sac_error_name(want));
    CHECK(strstr(msg, needle) != NULL, "%s (mode %d): message \"%s\" lacks \"%s\"", what, mode, msg, needle);
    printf("  %-34s mode %d: %s: %s\n", what, mode, sac_error_name(e), msg);
}

static void expect_handled(sac_context *ctx, int mode, size_t n, size_t m, double tol, const char *what,
                           sac_encode_stats *st)
{
    char msg[512];
    sac_error e = encode(ctx, mode, n, m, msg, sizeof msg, st, tol, what);
    CHECK(e == SAC_OK, "%s (mode %d): %s: %s", what, mode, sac_error_name(e), msg);
    printf("  %-34s mode %d: handled (degenerate %zu, flipped %zu)\n", what, mode, st->degenerate, st->flipped);
}

int main(void)
{
    sac_context_options co;
    sac_context_options_init(&co);
    co.backend = "cpu";
    sac_context *ctx = NULL;
    if (sac_context_create(&co, &ctx) != SAC_OK) {
        printf("FAIL: no cpu context\n");
        return 1;
    }
    const size_t m0 = grid();
    sac_encode_stats st;
    for (int mode = SAC_MODE_PAPER; mode <= SAC_MODE_PREDICTIVE; mode++) {
        /* ---- errors */
        animate(NV);
        frames[(2 * NV + 7) * 3 + 1] = NAN;
        expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "frame 2, vertex 7", "NaN coordinate");
        animate(NV);
        frames[(1 * NV + 30) * 3] = -INFINITY;
        expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "frame 1, vertex 30", "infinite coordinate");
        grid();
        animate(NV);
        faces[3 * 4 + 2] = NV;
        expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "face 4", "index out of range");
        grid();
        faces[3 * 9 + 1] = faces[3 * 9];
        expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "face 9", "repeated index");
        grid();
        for (size_t f = 0; f < NF; f++)
            for (size_t i = 0; i < NV; i++) { /* every vertex on one line: no area anywhere */
                frames[(f * NV + i) * 3 + 1] = 0;
                frames[(f * NV + i) * 3 + 2] = 0;
            }
        if (mode == SAC_MODE_PAPER)
            expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "no non-degenerate triangle", "frame 0 without area");
        else /* the predictive mode needs no basis: a flat-line animation is just positions */
            expect_handled(ctx, mode, NV, m0, 0.05, "every frame without area", &st);
        for (size_t i = 0; i < NF * NV * 3; i++) frames[i] = 1.0f; /* every vertex at one point */
        expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, mode == SAC_MODE_PAPER ? "non-degenerate" : "extent",
                     "all vertices coincide");
        if (mode == SAC_MODE_PAPER) {
            animate(NV);
            for (size_t i = 0; i < NF * NV * 3; i++) frames[i] *= 1e-25f;
            expect_error(ctx, mode, NV, m0, SAC_ERROR_BAD_MESH, "too small", "mesh of size 1e-25");
        }

        /* ---- handled */
        animate(NV);
        memcpy(frames + 7 * 3, frames + 8 * 3, 3 * sizeof(float)); /* vertices 7 and 8 coincide in frame 0 */
        expect_handled(ctx, mode, NV, m0, 0.15, "zero-area triangles in frame 0", &st);
        if (mode == SAC_MODE_PAPER) CHECK(st.degenerate > 0, "zero-area triangles: not counted as degenerate");
        animate(NV);
        for (size_t i = 0; i < NV; i++) frames[(1 * NV + i) * 3 + 2] = 0, frames[(1 * NV + i) * 3 + 1] = 0;
        /* paper mode: every J of frame 2 is I (its triangles are degenerate in M'_1), so frame
         * 2 keeps frame 1's collapsed shape, only its anchor moves: large error, no failure */
        expect_handled(ctx, mode, NV, m0, mode == SAC_MODE_PAPER ? 2.0 : 0.05, "a frame without area (frame 1)", &st);
        if (mode == SAC_MODE_PAPER) CHECK(st.degenerate > 0, "collapsed frame 1: not counted as degenerate");
        animate(NV);
        for (size_t i = 0; i < NV; i++) frames[(1 * NV + i) * 3] *= -1; /* frame 1 mirrored */
        expect_handled(ctx, mode, NV, m0, 0.1, "mirrored frame (turned over)", &st);
        /* the 4th-vertex gradient has det J = (|n'| / |n|)^(3/2) >= 0: a mirrored triangle is
         * a rotation, never a reflection */
        CHECK(st.flipped == 0, "mirrored frame: %zu triangles with det J < 0", st.flipped);
        animate(NV + 1);
        expect_handled(ctx, mode, NV + 1, m0, 0.05, "isolated vertex", &st);
        animate(NV + 1);
        faces[3 * m0] = faces[0]; /* a third triangle on the edge (faces[0], faces[1]) */
        faces[3 * m0 + 1] = faces[1];
        faces[3 * m0 + 2] = NV;
        expect_handled(ctx, mode, NV + 1, m0 + 1, 0.05, "non-manifold edge", &st);
        animate(NV);
        memcpy(faces + 3 * m0, faces, 3 * sizeof *faces);
        expect_handled(ctx, mode, NV, m0 + 1, 0.05, "repeated triangle", &st);
        uint32_t tmp = faces[3 * 5 + 1];
        faces[3 * 5 + 1] = faces[3 * 5 + 2];
        faces[3 * 5 + 2] = tmp;
        expect_handled(ctx, mode, NV, m0, 0.05, "inconsistent orientation", &st);
        grid();
    }
    sac_context_destroy(ctx);
    printf("%s\n", failures ? "FAILED" : "all input checks passed");
    return failures != 0;
}
