/* test_opencl_local_fit.c - kernels/local_fit.cl (the predictive mode's local fit on the
 * device; the decoder's pass 2, predict.cl, calls its functions) against sac__local_fit in both arithmetics
 * (SAC_FIT_ARITH_POLAR of formats 1.x, SAC_FIT_ARITH_HORN of format 2.x) on random rings: the
 * rigid fit and the three ridge fits of predict_fit (ridge 0, 0.003, 0.03, 0.3), rings of 0 to
 * 16 points that are ordinary (a rotated, stretched, noisy copy), collinear, coincident (every
 * point at one place), collapsed in the reference (a huge stretch), non-finite, an exact rigid
 * motion or flat in the reference. An arith the kernel does not know fits no ring.
 *
 * Tolerance 0: the return value is the same for every ring and, where the fit exists, pc, qc
 * and J have the C path's bits (the fit is part of the bitstream's arithmetic). Each
 * arithmetic's kernel output must also differ from the other arithmetic's C fit on some ring,
 * so that the kernel's arith argument is seen to select.
 * Exits 77 (meson's "skipped") when there is no OpenCL device with cl_khr_fp64, or libsac has
 * no OpenCL. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "backend/opencl.h"
#include "geometry/local_fit.h"
#include "geometry/rotation.h"

#define RING 16
#define NRINGS 6000

#ifdef SAC_HAVE_OPENCL
static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* Ring i's points at p, q, w (count of them); its kind is i % 8. */
static void make_ring(unsigned long long *s, size_t i, uint32_t count, double *p, double *q, double *w)
{
    double a[3], U[9];
    for (int r = 0; r < 3; r++) a[r] = (2.0 * uniform(s) - 1.0) * 2.0;
    sac__rotation_exp3(a, U);
    const int kind = (int)(i % 8);
    const int rigid = kind == 6; /* q an exact rotation of p: Horn's Newton starts at its root */
    for (uint32_t j = 0; j < count; j++) {
        double x[3];
        for (int r = 0; r < 3; r++) x[r] = uniform(s) - 0.5;
        if (kind == 1) x[1] = x[2] = 0.3 * x[0];       /* collinear: Horn's double eigenvalue */
        if (kind == 2) x[0] = x[1] = x[2] = 0.125;     /* coincident */
        if (kind == 7) x[2] = 0.25;                    /* flat reference: a rank-2 H */
        for (int r = 0; r < 3; r++) {
            p[3 * j + (uint32_t)r] = kind == 3 ? 1e-9 * x[r] : x[r]; /* collapsed reference */
            q[3 * j + (uint32_t)r] = rigid ? 1.0 + U[3 * r] * x[0] + U[3 * r + 1] * x[1] + U[3 * r + 2] * x[2]
                                           : 1.0 + U[3 * r] * x[0] * 1.1 + U[3 * r + 1] * x[1] +
                                                 U[3 * r + 2] * x[2] * 0.9 + 0.01 * (uniform(s) - 0.5);
        }
        w[j] = 0.1 + uniform(s);
    }
    if (kind == 4 && count > 0) q[0] = INFINITY;
}

static int run_kernel(sac_opencl *cl, sac_message *msg, double ridge, cl_uint arith, size_t nrings, const uint32_t *start,
                      const double *p, const double *q, const double *w, double *out, int *ok)
{
    const size_t npts = start[nrings];
    cl_program prog;
    cl_int err = CL_SUCCESS;
    sac__opencl_lock(cl);
    sac_error status = sac__opencl_program(cl, msg, "local_fit", 1, &prog);
    cl_kernel k = status == SAC_OK ? clCreateKernel(prog, "sac_local_fit", &err) : NULL;
    cl_context ctx = sac__opencl_context(cl);
    cl_mem m[6] = {0};
    if (status == SAC_OK && err == CL_SUCCESS) {
        const cl_mem_flags in = CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR;
        m[0] = clCreateBuffer(ctx, in, (nrings + 1) * sizeof(cl_uint), (void *)start, &err);
        if (err == CL_SUCCESS) m[1] = clCreateBuffer(ctx, in, 3 * npts * sizeof(double), (void *)p, &err);
        if (err == CL_SUCCESS) m[2] = clCreateBuffer(ctx, in, 3 * npts * sizeof(double), (void *)q, &err);
        if (err == CL_SUCCESS) m[3] = clCreateBuffer(ctx, in, npts * sizeof(double), (void *)w, &err);
        if (err == CL_SUCCESS) m[4] = clCreateBuffer(ctx, CL_MEM_WRITE_ONLY, 15 * nrings * sizeof(double), NULL, &err);
        if (err == CL_SUCCESS) m[5] = clCreateBuffer(ctx, CL_MEM_WRITE_ONLY, nrings * sizeof(cl_int), NULL, &err);
        cl_uint n = (cl_uint)nrings;
        if (err == CL_SUCCESS) err = clSetKernelArg(k, 0, sizeof n, &n);
        if (err == CL_SUCCESS) err = clSetKernelArg(k, 1, sizeof ridge, &ridge);
        if (err == CL_SUCCESS) err = clSetKernelArg(k, 2, sizeof arith, &arith);
        for (cl_uint a = 0; a < 6 && err == CL_SUCCESS; a++) err = clSetKernelArg(k, 3 + a, sizeof(cl_mem), &m[a]);
        size_t global = nrings;
        cl_command_queue queue = sac__opencl_queue(cl);
        if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, k, 1, NULL, &global, NULL, 0, NULL, NULL);
        if (err == CL_SUCCESS)
            err = clEnqueueReadBuffer(queue, m[4], CL_TRUE, 0, 15 * nrings * sizeof(double), out, 0, NULL, NULL);
        if (err == CL_SUCCESS) err = clEnqueueReadBuffer(queue, m[5], CL_TRUE, 0, nrings * sizeof(cl_int), ok, 0, NULL, NULL);
    }
    for (int a = 0; a < 6; a++)
        if (m[a]) clReleaseMemObject(m[a]);
    if (k) clReleaseKernel(k);
    sac__opencl_unlock(cl);
    if (status != SAC_OK) return 0;
    if (err != CL_SUCCESS) {
        printf("     OpenCL error %d\n", (int)err);
        return 0;
    }
    return 1;
}

int main(void)
{
    sac_message msg;
    msg.text[0] = 0;
    sac_opencl *cl = NULL;
    sac_error e = sac__opencl_create(NULL, &msg, getenv("SAC_TEST_DEVICE"), &cl);
    if (e == SAC_ERROR_NO_DEVICE || e == SAC_ERROR_UNSUPPORTED || (e == SAC_OK && !sac__opencl_has_fp64(cl))) {
        printf("test_opencl_local_fit: skipped (%s)\n", e == SAC_OK ? "the device has no cl_khr_fp64" : msg.text);
        sac__opencl_destroy(cl);
        return 77;
    }
    if (e != SAC_OK) {
        printf("FAIL opening an OpenCL device: %s\n", msg.text);
        return 1;
    }
    uint32_t *start = malloc((NRINGS + 1) * sizeof *start);
    double *p = malloc(3 * RING * NRINGS * sizeof *p), *q = malloc(3 * RING * NRINGS * sizeof *q);
    double *w = malloc(RING * NRINGS * sizeof *w), *out = malloc(15 * NRINGS * sizeof *out);
    int *ok = malloc(NRINGS * sizeof *ok), failures = 0;
    if (!start || !p || !q || !w || !out || !ok) return 1;
    unsigned long long s = 2026;
    uint32_t at = 0;
    for (size_t i = 0; i < NRINGS; i++) {
        start[i] = at;
        uint32_t count = (uint32_t)(uniform(&s) * (RING + 1));
        if (count > RING) count = RING;
        make_ring(&s, i, count, p + 3 * at, q + 3 * at, w + at);
        at += count;
    }
    start[NRINGS] = at;
    static const double ridges[4] = {0.0, 0.003, 0.03, 0.3}; /* predict.c's fit_ridge */
    static const sac_fit_arith ariths[2] = {SAC_FIT_ARITH_POLAR, SAC_FIT_ARITH_HORN};
    static const char *const names[2] = {"polar (1.x)", "horn (2.x)"};
    for (int a = 0; a < 2 && !failures; a++)
        for (int f = 0; f < 4; f++) {
            if (!run_kernel(cl, &msg, ridges[f], (cl_uint)ariths[a], NRINGS, start, p, q, w, out, ok)) {
                printf("FAIL running sac_local_fit: %s\n", msg.text);
                failures++;
                break;
            }
            size_t differ = 0, fits = 0, other = 0; /* other: rings where the other arithmetic's bits differ */
            for (size_t i = 0; i < NRINGS; i++) {
                const uint32_t j = start[i], count = start[i + 1] - j;
                double pc[3], qc[3], J[9], pc2[3], qc2[3], J2[9];
                int c_ok = sac__local_fit(ariths[a], count, p + 3 * j, q + 3 * j, w + j, ridges[f], pc, qc, J);
                int c2_ok = sac__local_fit(ariths[1 - a], count, p + 3 * j, q + 3 * j, w + j, ridges[f], pc2, qc2, J2);
                fits += c_ok != 0;
                if (c_ok && c2_ok && ok[i] && memcmp(J2, out + 15 * i + 6, sizeof J2)) other++;
                if (c_ok != ok[i]) {
                    differ++;
                    continue;
                }
                if (c_ok && (memcmp(pc, out + 15 * i, sizeof pc) || memcmp(qc, out + 15 * i + 3, sizeof qc) ||
                             memcmp(J, out + 15 * i + 6, sizeof J)))
                    differ++;
            }
            const int bad = differ != 0 || fits < NRINGS / 2 || other == 0;
            printf("%s %s ridge %-5g: %zu of %d rings differ from sac__local_fit in any bit (%zu fits exist; "
                   "tolerance 0); %zu differ from the other arithmetic's fit\n",
                   bad ? "FAIL" : "ok  ", names[a], ridges[f], differ, NRINGS, fits, other);
            failures += bad;
        }
    /* an arith the kernel does not know: no ring fits, rather than one of the two guessed */
    if (!failures) {
        size_t fitted = 0;
        if (!run_kernel(cl, &msg, 0.0, 2u, NRINGS, start, p, q, w, out, ok)) {
            printf("FAIL running sac_local_fit: %s\n", msg.text);
            failures++;
        } else {
            for (size_t i = 0; i < NRINGS; i++) fitted += ok[i] != 0;
            printf("%s arith 2 (unknown): %zu of %d rings fit (0 expected)\n", fitted ? "FAIL" : "ok  ", fitted, NRINGS);
            failures += fitted != 0;
        }
    }
    free(start);
    free(p);
    free(q);
    free(w);
    free(out);
    free(ok);
    sac__opencl_destroy(cl);
    printf("test_opencl_local_fit: %s\n", failures ? "FAILED" : "all passed");
    return failures != 0;
}
#else
int main(void)
{
    printf("test_opencl_local_fit: skipped (libsac was built without OpenCL)\n");
    return 77;
}
#endif
