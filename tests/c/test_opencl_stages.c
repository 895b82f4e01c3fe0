/* test_opencl_stages.c - the OpenCL launchers that Python cannot reach (the dense
 * reconstruction, the encoder's fused frame: gradients -> fields -> projection) against the
 * C path, in double and in float.
 *
 * Tolerances (relative Frobenius norm over the batch, against the C reference):
 *   double 1e-12, float 1e-5. Repeated dense applications must give the same bits (fixed
 *   summation order). The fused encoder frame (sac__opencl_frame_descriptors) against the C
 *   chain, same bounds. The post-filter's estimate through the OpenCL table against the C
 *   reference on random rings and frames, and the C reference on 1 and on 2 threads: the same
 *   bits (tolerance 0: the arithmetic is part of the format).
 * Exits 77 (meson's "skipped") when there is no OpenCL device or libsac has no OpenCL. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "backend/backend.h"
#include "backend/context.h"
#include "backend/opencl.h"
#include "backend/opencl_stages.h"
#include "predictive/postfilter.h"
#include "geometry/fields.h"
#include "geometry/gradient.h"
#include "spectral/projection.h"

static void check(int *failures, int ok, const char *what, double value, double tol)
{
    printf("%s %-58s %.3g (tolerance %.3g)\n", ok ? "ok  " : "FAIL", what, value, tol);
    if (!ok) (*failures)++;
}

static double rel(const double *x, const double *ref, size_t n)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < n; i++) {
        num += (x[i] - ref[i]) * (x[i] - ref[i]);
        den += ref[i] * ref[i];
    }
    return sqrt(num / (den > 0 ? den : 1));
}

/* xorshift: reproducible test data without global state */
static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

static void test_dense(int *failures, sac_opencl *cl, int dbl, size_t m, size_t l)
{
    double *PmT = malloc(m * l * sizeof *PmT), *Rt = malloc(m * l * sizeof *Rt);
    double *F = malloc(9 * m * sizeof *F), *F0 = malloc(9 * m * sizeof *F0), *F1 = malloc(9 * m * sizeof *F1);
    double *D0 = malloc(9 * l * sizeof *D0);
    if (!PmT || !Rt || !F || !F0 || !F1 || !D0) {
        check(failures, 0, "allocation", 0, 0);
        return;
    }
    unsigned long long s = 12345;
    /* smooth-ish operators and fields with a nonzero mean, like basis functions and fields */
    for (size_t i = 0; i < m * l; i++) PmT[i] = (uniform(&s) - 0.3) / (double)m;
    for (size_t i = 0; i < m * l; i++) Rt[i] = uniform(&s) - 0.3;
    for (size_t i = 0; i < 9 * m; i++) F[i] = uniform(&s) - 0.4;
    sac_projection proj;
    memset(&proj, 0, sizeof proj);
    proj.ntris = m;
    proj.l = l;
    proj.PmT = PmT;
    proj.Rt = Rt;
    const double tol = dbl ? 1e-12 : 1e-5;
    const char *p = dbl ? "double" : "float";
    char what[120];
    sac_message msg;
    msg.text[0] = 0;
    sac_opencl_dense *P = NULL, *R = NULL;
    sac_error err = sac__opencl_projection_create(cl, NULL, &msg, dbl, l, m, PmT, &P);
    if (err == SAC_OK) err = sac__opencl_reconstruction_create(cl, NULL, &msg, dbl, l, m, Rt, &R);
    if (err != SAC_OK) {
        printf("     %s\n", msg.text);
        check(failures, 0, "creating the dense operators", 0, 0);
        goto out;
    }
    sac__project(&proj, F, D0);
    sac__reconstruct(&proj, D0, F0);
    err = sac__opencl_reconstruct(R, &msg, D0, F1);
    snprintf(what, sizeof what, "reconstruct %s, m %zu l %zu", p, m, l);
    check(failures, err == SAC_OK && rel(F1, F0, 9 * m) < tol, what, rel(F1, F0, 9 * m), tol);
    if (dbl) {
        size_t differ = 0;
        for (size_t i = 0; i < 9 * m; i++) differ += F1[i] != F0[i];
        printf("     reconstruct double: %zu of %zu values differ in any bit from the C path\n", differ, 9 * m);
    }
    err = sac__opencl_reconstruct(R, &msg, D0, F);
    snprintf(what, sizeof what, "reconstruct %s: two applications, same bits", p);
    check(failures, err == SAC_OK && memcmp(F1, F, 9 * m * sizeof *F) == 0, what, 0, 0);
    /* the wrong kind is refused */
    err = sac__opencl_reconstruct(P, &msg, D0, F1);
    check(failures, err == SAC_ERROR_INVALID_ARGUMENT, "reconstruct with a projection operator is refused",
          (double)err, 0);
out:
    sac__opencl_dense_destroy(P);
    sac__opencl_dense_destroy(R);
    free(PmT);
    free(Rt);
    free(F);
    free(F0);
    free(F1);
    free(D0);
}

/* The fused encoder frame (gradients -> fields -> descriptors on the device) against the C
 * chain sac__gradients + sac__fields_from_gradients + sac__project, on a bent, twisted grid.
 * Float: the positions themselves are rounded to float, so each J carries about
 * FLT_EPSILON x |position| / |edge| (~60 eps here); the descriptors, weighted sums over all
 * triangles, still meet 1e-5. */
static void test_frame(int *failures, sac_opencl *cl, int dbl)
{
    const size_t g = 60, n = g * g, m = 2 * (g - 1) * (g - 1), l = 50;
    uint32_t *faces = malloc(3 * m * sizeof *faces);
    double *src = malloc(3 * n * sizeof *src), *dst = malloc(3 * n * sizeof *dst);
    double *J = malloc(9 * m * sizeof *J), *F = malloc(9 * m * sizeof *F), *PmT = malloc(m * l * sizeof *PmT);
    double *D0 = malloc(9 * l * sizeof *D0), *D1 = malloc(9 * l * sizeof *D1);
    if (!faces || !src || !dst || !J || !F || !PmT || !D0 || !D1) {
        check(failures, 0, "allocation", 0, 0);
        return;
    }
    size_t t = 0;
    for (size_t y = 0; y + 1 < g; y++)
        for (size_t x = 0; x + 1 < g; x++) {
            uint32_t a = (uint32_t)(y * g + x), b = a + 1, c = a + (uint32_t)g, d = c + 1;
            uint32_t tri[6] = {a, b, d, a, d, c};
            memcpy(faces + 3 * t, tri, sizeof tri);
            t += 2;
        }
    for (size_t i = 0; i < n; i++) {
        double u = (double)(i % g) / (double)(g - 1), v = (double)(i / g) / (double)(g - 1);
        src[3 * i] = u;
        src[3 * i + 1] = v;
        src[3 * i + 2] = 0.1 * sin(4.0 * u);
        double th = 1.2 * v; /* twist about the v axis, and a bend */
        dst[3 * i] = cos(th) * (u - 0.5) + 0.5 + 0.2 * v * v;
        dst[3 * i + 1] = v;
        dst[3 * i + 2] = sin(th) * (u - 0.5) + 0.1 * sin(4.0 * u + v);
    }
    unsigned long long s = 777;
    for (size_t i = 0; i < m * l; i++) PmT[i] = (uniform(&s) - 0.3) / (double)m;
    sac_projection proj;
    memset(&proj, 0, sizeof proj);
    proj.ntris = m;
    proj.l = l;
    proj.PmT = PmT;
    const double tol = dbl ? 1e-12 : 1e-5;
    const char *p = dbl ? "double" : "float";
    char what[120];
    sac_message msg;
    msg.text[0] = 0;
    sac_opencl_dense *P = NULL;
    sac_opencl_frame *fr = NULL;
    sac_error err = sac__opencl_projection_create(cl, NULL, &msg, dbl, l, m, PmT, &P);
    if (err == SAC_OK) err = sac__opencl_frame_create(cl, NULL, &msg, n, m, faces, P, &fr);
    if (err != SAC_OK) {
        printf("     %s\n", msg.text);
        check(failures, 0, "creating the frame pipeline", 0, 0);
        goto out;
    }
    for (int polar = 1; polar >= 0; polar--) {
        size_t nf0 = 0, nf1 = 0, ns0 = 0, ns1 = 0;
        sac__gradients(m, faces, src, dst, J);
        sac__fields_from_gradients(m, J, polar, F, &nf0, &ns0);
        sac__project(&proj, F, D0);
        err = sac__opencl_frame_descriptors(fr, &msg, src, dst, polar, D1, &nf1, &ns1);
        if (err != SAC_OK) printf("     %s\n", msg.text);
        snprintf(what, sizeof what, "frame pipeline %s, %s: descriptors", p, polar ? "polar" : "raw J");
        check(failures, err == SAC_OK && rel(D1, D0, 9 * l) < tol, what, rel(D1, D0, 9 * l), tol);
        snprintf(what, sizeof what, "frame pipeline %s, %s: flipped, singular counts", p, polar ? "polar" : "raw J");
        double dcount = fabs((double)nf1 - (double)nf0) + fabs((double)ns1 - (double)ns0);
        check(failures, nf1 == nf0 && ns1 == ns0, what, dcount, 0);
    }
    /* a second frame through the same buffers gives the same bits */
    double *D2 = malloc(9 * l * sizeof *D2);
    err = D2 ? sac__opencl_frame_descriptors(fr, &msg, src, dst, 1, D2, NULL, NULL) : SAC_ERROR_OUT_OF_MEMORY;
    double *D3 = malloc(9 * l * sizeof *D3);
    if (err == SAC_OK) err = D3 ? sac__opencl_frame_descriptors(fr, &msg, src, dst, 1, D3, NULL, NULL) : SAC_ERROR_OUT_OF_MEMORY;
    snprintf(what, sizeof what, "frame pipeline %s: two frames, same bits", p);
    check(failures, err == SAC_OK && memcmp(D2, D3, 9 * l * sizeof *D2) == 0, what, 0, 0);
    free(D2);
    free(D3);
out:
    sac__opencl_frame_destroy(fr);
    sac__opencl_dense_destroy(P);
    free(faces);
    free(src);
    free(dst);
    free(J);
    free(F);
    free(PmT);
    free(D0);
    free(D1);
}

/* n vertices with random rings (0..SAC_POSTFILTER_RING distinct neighbours, ascending; some
 * collinear or coincident, so that fits fail too), cur and k refs with their normals. */
static void test_postfilter(int *failures, sac_context *cl_ctx)
{
    const size_t n = 3000;
    uint32_t *start = malloc((n + 1) * sizeof *start), *ring = malloc(n * SAC_POSTFILTER_RING * sizeof *ring);
    double *x = malloc(14 * 3 * n * sizeof *x), *est0 = malloc(3 * n * sizeof *est0), *est1 = malloc(3 * n * sizeof *est1);
    if (!start || !ring || !x || !est0 || !est1) {
        check(failures, 0, "allocation", 0, 0);
        return;
    }
    unsigned long long s = 4242;
    uint32_t at = 0;
    for (size_t v = 0; v < n; v++) {
        start[v] = at;
        uint32_t count = (uint32_t)(uniform(&s) * (SAC_POSTFILTER_RING + 1));
        if (count > SAC_POSTFILTER_RING) count = SAC_POSTFILTER_RING;
        uint32_t u = (uint32_t)(uniform(&s) * 40);
        for (uint32_t i = 0; i < count && u < n; i++, u += 1 + (uint32_t)(uniform(&s) * (double)(n / 40))) ring[at++] = u;
    }
    start[n] = at;
    for (size_t i = 0; i < 14 * 3 * n; i++) x[i] = uniform(&s) - 0.5;
    for (size_t v = 0; v < n; v += 7) /* a collapsed vertex: all its neighbours' positions in frame 1 equal */
        for (uint32_t i = start[v]; i < start[v + 1]; i++)
            for (int r = 0; r < 3; r++) x[3 * n + 3 * (size_t)ring[i] + (size_t)r] = 0.25;
    const double *cur = x, *ncur = x + 7 * 3 * n, *refs[6], *nrefs[6];
    for (int j = 0; j < 6; j++) refs[j] = x + (size_t)(1 + j) * 3 * n, nrefs[j] = x + (size_t)(8 + j) * 3 * n;
    const sac_backend_filter_mesh mesh = {n, start, ring, 2};
    sac_context *c1 = NULL, *c2 = NULL;
    sac_context_options o;
    sac_context_options_init(&o);
    o.backend = "cpu";
    o.threads = 1;
    sac_error err = sac_context_create(&o, &c1);
    o.threads = 2;
    if (err == SAC_OK) err = sac_context_create(&o, &c2);
    sac_context *ctxs[3] = {c1, c2, cl_ctx};
    const char *names[3] = {"cpu, 1 thread", "cpu, 2 threads", "opencl"};
    sac_message msg;
    msg.text[0] = 0;
    for (size_t k = 0; k <= 6 && err == SAC_OK; k += 3)
        for (int c = 0; c < 3 && err == SAC_OK; c++) {
            sac_backend_filter *st = NULL;
            err = ctxs[c]->be->filter_create(ctxs[c], &msg, &mesh, &st);
            if (err == SAC_OK) err = ctxs[c]->be->postfilter_estimate(st, &msg, cur, ncur, refs, nrefs, k, est1);
            if (st) ctxs[c]->be->filter_destroy(st);
            if (err != SAC_OK) printf("     %s\n", msg.text);
            if (c == 0) sac__postfilter_estimate_range(&mesh, 0, n, cur, ncur, refs, nrefs, k, est0);
            size_t differ = 0;
            for (size_t i = 0; i < 3 * n; i++) differ += memcmp(&est0[i], &est1[i], sizeof *est0) != 0;
            char what[120];
            snprintf(what, sizeof what, "post-filter estimate, %zu refs, %s: values differing from the C reference", k, names[c]);
            check(failures, err == SAC_OK && differ == 0, what, (double)differ, 0);
            if (c == 0 && k == 6) { /* the data exercises the fits: most vertices move */
                size_t moved = 0;
                for (size_t i = 0; i < 3 * n; i++) moved += est0[i] != cur[i];
                check(failures, moved > 3 * n / 2, "post-filter estimate, 6 refs: coordinates moved by a fit",
                      (double)moved, (double)(3 * n / 2));
            }
        }
    if (err != SAC_OK) check(failures, 0, "the post-filter estimates ran", (double)err, 0);
    sac_context_destroy(c1);
    sac_context_destroy(c2);
    free(start);
    free(ring);
    free(x);
    free(est0);
    free(est1);
}

int main(void)
{
    int failures = 0;
    sac_message msg;
    msg.text[0] = 0;
    sac_opencl *cl = NULL;
    sac_error err = sac__opencl_create(NULL, &msg, getenv("SAC_TEST_DEVICE"), &cl);
    if (err == SAC_ERROR_NO_DEVICE || err == SAC_ERROR_UNSUPPORTED) {
        printf("test_opencl_stages: skipped (%s)\n", msg.text);
        return 77;
    }
    if (err != SAC_OK) {
        printf("FAIL opening an OpenCL device: %s\n", msg.text);
        return 1;
    }
    printf("device: %s (fp64: %s)\n", sac__opencl_device_name(cl), sac__opencl_has_fp64(cl) ? "yes" : "no");
    for (int dbl = 1; dbl >= 0; dbl--) {
        if (dbl && !sac__opencl_has_fp64(cl)) continue;
        test_dense(&failures, cl, dbl, 5000, 37);  /* l not a multiple of 4 or 64, m not of 2048 */
        test_dense(&failures, cl, dbl, 20000, 100);
        test_frame(&failures, cl, dbl);
    }
    sac__opencl_destroy(cl);
    sac_context_options o;
    sac_context_options_init(&o);
    const char *dev = getenv("SAC_TEST_DEVICE");
    char name[300];
    snprintf(name, sizeof name, "opencl%s%s", dev ? ":" : "", dev ? dev : "");
    o.backend = name;
    sac_context *ctx = NULL;
    if (sac_context_create(&o, &ctx) == SAC_OK) {
        printf("context: %s\n", sac_context_backend(ctx));
        test_postfilter(&failures, ctx);
    } else {
        check(&failures, 0, "an OpenCL context", 0, 0);
    }
    sac_context_destroy(ctx);
    printf("test_opencl_stages: %s\n", failures ? "FAILED" : "all passed");
    return failures != 0;
}
