/* stages_dense.c - times the per-frame steps of the paper mode that the public API does not
 * expose (the dense reconstruction, the encoder's fused frame): the C path against the OpenCL
 * launchers, in one run. bench/stages.py runs it; it can also run alone.
 *
 *   stages_dense MESH.bin L REPS
 *   MESH.bin: u64 n, u64 m, faces (m x 3 u32), src (n x 3 f64), dst (n x 3 f64): one frame.
 *
 * Prints one JSON object: {"m":..., "l":..., "device":..., "steps": {step: {"c": s, "cl_double":
 * s, "cl_float": s}}}, each the median of REPS calls (after one warm-up call that builds the
 * kernels). Steps: reconstruct, and encode_frame (3a-3c: sac__gradients + fields + project in
 * C; sac__opencl_frame_descriptors, with J and the fields resident on the device). The
 * operators are random: the time of a dense product does not depend on the values.
 * Link: the internal archive (libsac_internal.a) and OpenCL. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "backend/opencl.h"
#include "backend/opencl_stages.h"
#include "geometry/fields.h"
#include "geometry/gradient.h"
#include "spectral/projection.h"

#define MAX_REPS 200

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

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, cmp);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

typedef struct bench {
    size_t n, m, l;
    const uint32_t *faces;
    const double *src, *dst;
    double *J;
    const double *F, *D;
    double *outF, *outD;
    sac_projection proj;
    sac_opencl *cl;
    sac_opencl_dense *P[2], *R[2]; /* [0] float, [1] double */
    sac_opencl_frame *fr[2];
} bench;

/* step: 0 reconstruct, 1 encode_frame. path: 0 C, 1 OpenCL float, 2 OpenCL double. Returns
 * nonzero on failure. */
static int run(bench *b, int step, int path)
{
    sac_message msg;
    msg.text[0] = 0;
    sac_error err = SAC_OK;
    int dbl = path == 2;
    if (step == 0) {
        if (path == 0) sac__reconstruct(&b->proj, b->D, b->outF);
        else err = sac__opencl_reconstruct(b->R[dbl], &msg, b->D, b->outF);
    } else if (path == 0) {
        sac__gradients(b->m, b->faces, b->src, b->dst, b->J);
        sac__fields_from_gradients(b->m, b->J, 1, b->outF, NULL, NULL);
        sac__project(&b->proj, b->outF, b->outD);
    } else {
        err = sac__opencl_frame_descriptors(b->fr[dbl], &msg, b->src, b->dst, 1, b->outD, NULL, NULL);
    }
    if (err != SAC_OK) fprintf(stderr, "stages_dense: %s\n", msg.text);
    return err != SAC_OK;
}

static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: stages_dense MESH.bin L REPS\n");
        return 2;
    }
    unsigned long long s = 88172645463325252ull; /* xorshift seed: the same operators every run */
    bench b;
    memset(&b, 0, sizeof b);
    b.l = (size_t)strtoul(argv[2], NULL, 10);
    int reps = atoi(argv[3]);
    if (reps < 1 || reps > MAX_REPS || b.l == 0) return 2;
    FILE *f = fopen(argv[1], "rb");
    uint64_t hdr[2];
    if (!f || fread(hdr, sizeof hdr[0], 2, f) != 2) {
        fprintf(stderr, "stages_dense: cannot read %s\n", argv[1]);
        return 3;
    }
    b.n = (size_t)hdr[0];
    b.m = (size_t)hdr[1];
    uint32_t *faces = malloc(3 * b.m * sizeof *faces);
    double *src = malloc(3 * b.n * sizeof *src), *dst = malloc(3 * b.n * sizeof *dst);
    double *J = malloc(9 * b.m * sizeof *J);
    if (!faces || !src || !dst || !J || fread(faces, sizeof *faces, 3 * b.m, f) != 3 * b.m ||
        fread(src, sizeof *src, 3 * b.n, f) != 3 * b.n || fread(dst, sizeof *dst, 3 * b.n, f) != 3 * b.n) {
        fprintf(stderr, "stages_dense: %s is short\n", argv[1]);
        return 3;
    }
    fclose(f);
    sac__gradients(b.m, faces, src, dst, J);
    const size_t m = b.m, l = b.l;
    double *F = malloc(9 * m * sizeof *F), *D = malloc(9 * l * sizeof *D);
    b.outF = malloc(9 * m * sizeof *b.outF);
    b.outD = malloc(9 * l * sizeof *b.outD);
    b.proj.PmT = malloc(m * l * sizeof(double));
    b.proj.Rt = malloc(m * l * sizeof(double));
    if (!F || !D || !b.outF || !b.outD || !b.proj.PmT || !b.proj.Rt) return 3;
    b.proj.ntris = m;
    b.proj.l = l;
    for (size_t i = 0; i < m * l; i++) b.proj.PmT[i] = (uniform(&s) - 0.5) / (double)m;
    for (size_t i = 0; i < m * l; i++) b.proj.Rt[i] = uniform(&s) - 0.5;
    sac__fields_from_gradients(m, J, 1, F, NULL, NULL);
    sac__project(&b.proj, F, D);
    b.faces = faces;
    b.src = src;
    b.dst = dst;
    b.J = J;
    b.F = F;
    b.D = D;

    sac_message msg;
    msg.text[0] = 0;
    if (sac__opencl_create(NULL, &msg, getenv("SAC_BENCH_DEVICE"), &b.cl) != SAC_OK) {
        fprintf(stderr, "stages_dense: %s\n", msg.text);
        return 4;
    }
    int have64 = sac__opencl_has_fp64(b.cl);
    for (int dbl = 0; dbl <= have64; dbl++)
        if (sac__opencl_projection_create(b.cl, NULL, &msg, dbl, l, m, b.proj.PmT, &b.P[dbl]) != SAC_OK ||
            sac__opencl_reconstruction_create(b.cl, NULL, &msg, dbl, l, m, b.proj.Rt, &b.R[dbl]) != SAC_OK ||
            sac__opencl_frame_create(b.cl, NULL, &msg, b.n, m, faces, b.P[dbl], &b.fr[dbl]) != SAC_OK) {
            fprintf(stderr, "stages_dense: %s\n", msg.text);
            return 4;
        }
    static const char *const names[2] = {"reconstruct", "encode_frame"};
    static const char *const paths[3] = {"c", "cl_float", "cl_double"};
    printf("{\"m\": %zu, \"l\": %zu, \"device\": \"%s\", \"steps\": {", m, l, sac__opencl_device_name(b.cl));
    /* the paths of a step alternate within each round, so changing load hits all of them */
    double t[3][MAX_REPS];
    for (int step = 0; step < 2; step++) {
        int npaths = have64 ? 3 : 2;
        for (int path = 0; path < npaths; path++)
            if (run(&b, step, path)) return 5; /* warm-up: builds the programs */
        for (int r = 0; r < reps; r++)
            for (int path = 0; path < npaths; path++) {
                double t0 = now();
                if (run(&b, step, path)) return 5;
                t[path][r] = now() - t0;
            }
        printf("%s\"%s\": {", step ? ", " : "", names[step]);
        for (int path = 0; path < npaths; path++)
            printf("%s\"%s\": %.6e", path ? ", " : "", paths[path], median(t[path], reps));
        printf("}");
    }
    printf("}}\n");
    for (int dbl = 0; dbl < 2; dbl++) {
        sac__opencl_frame_destroy(b.fr[dbl]);
        sac__opencl_dense_destroy(b.P[dbl]);
        sac__opencl_dense_destroy(b.R[dbl]);
    }
    sac__opencl_destroy(b.cl);
    free(faces);
    free(src);
    free(dst);
    free(J);
    free(F);
    free(D);
    free(b.outF);
    free(b.outD);
    free(b.proj.PmT);
    free(b.proj.Rt);
    return 0;
}
