/* opencl_stages.c - launchers of the per-frame stage kernels (kernels/polar.cl, rotation.cl,
 * fields.cl, projection.cl, gradient.cl).
 *
 * The per-triangle launchers share one pattern (run_per_item): stage the inputs as REAL
 * planes on the host, one work-item per triangle with local size 64 and the global size
 * rounded up, read the outputs back and widen them to the caller's double layout. Buffers
 * live for one call, which is what the public stage API needs; the codec's per-frame loop
 * would rather keep them (see the dense operators, which do). The dense operators upload A
 * once and keep their kernels and buffers, since A (l x m) is the large, per-animation part. */
#include "backend/opencl_stages.h"

#ifndef SAC_HAVE_OPENCL

static sac_error unsupported(sac_message *msg)
{
    return sac__fail(msg, SAC_ERROR_UNSUPPORTED, "libsac was built without OpenCL");
}

sac_error sac__opencl_polar(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                            size_t count, const double *J, double *U, double *P, size_t *flipped,
                            size_t *singular, unsigned *flags)
{
    (void)cl; (void)a; (void)use_double; (void)count; (void)J; (void)U; (void)P; (void)flipped; (void)singular;
    (void)flags;
    return unsupported(msg);
}
sac_error sac__opencl_rotation_log(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *U, double *out_a)
{
    (void)cl; (void)a; (void)use_double; (void)count; (void)U; (void)out_a;
    return unsupported(msg);
}
sac_error sac__opencl_rotation_exp(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *in_a, double *U)
{
    (void)cl; (void)a; (void)use_double; (void)count; (void)in_a; (void)U;
    return unsupported(msg);
}
sac_error sac__opencl_projection_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                        int use_double, size_t l, size_t m, const double *PmT,
                                        sac_opencl_dense **out)
{
    (void)cl; (void)a; (void)use_double; (void)l; (void)m; (void)PmT;
    *out = NULL;
    return unsupported(msg);
}
sac_error sac__opencl_reconstruction_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                            int use_double, size_t l, size_t m, const double *Rt,
                                            sac_opencl_dense **out)
{
    (void)cl; (void)a; (void)use_double; (void)l; (void)m; (void)Rt;
    *out = NULL;
    return unsupported(msg);
}
sac_error sac__opencl_reconstruct(sac_opencl_dense *op, sac_message *msg, const double *desc, double *fields)
{
    (void)op; (void)desc; (void)fields;
    return unsupported(msg);
}
void sac__opencl_dense_destroy(sac_opencl_dense *op) { (void)op; }
sac_error sac__opencl_frame_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg, size_t nverts,
                                   size_t ntris, const uint32_t *faces, sac_opencl_dense *project,
                                   sac_opencl_frame **out)
{
    (void)cl; (void)a; (void)nverts; (void)ntris; (void)faces; (void)project;
    *out = NULL;
    return unsupported(msg);
}
sac_error sac__opencl_frame_descriptors(sac_opencl_frame *fr, sac_message *msg, const double *prev,
                                        const double *target, int polar, double *desc, size_t *flipped,
                                        size_t *singular)
{
    (void)fr; (void)prev; (void)target; (void)polar; (void)desc; (void)flipped; (void)singular;
    return unsupported(msg);
}
void sac__opencl_frame_destroy(sac_opencl_frame *fr) { (void)fr; }

#else

#include <string.h>

#include <CL/cl.h>

#include "common/alloc.h"

#define LOCAL_SIZE 64    /* work-group size: fixed for projection.cl (reqd_work_group_size), the
                          * most for the per-item kernels (less if a kernel cannot run 64) */
#define PROJ_ROWS 4      /* SAC_PROJ_ROWS of projection.cl */
#define PROJ_CHUNK 2048  /* columns per project work-group: 32 strides of 64 lanes; fixed, so the
                          * summation order depends on (l, m) only, never on the device */
#define MAX_BUFS 4

/* ---- host staging: the API's doubles <-> the kernels' REAL planes ---- */

/* planes[k*count + j] = src[width*j + k] (width 9 or 3), in REAL. */
static void *to_planes(const sac_allocator *a, const double *src, size_t count, int width, int dbl)
{
    void *buf = sac__alloc(a, count * (size_t)width, dbl ? sizeof(double) : sizeof(float));
    if (!buf) return NULL;
    for (int k = 0; k < width; k++) {
        if (dbl) {
            double *d = (double *)buf + (size_t)k * count;
            for (size_t j = 0; j < count; j++) d[j] = src[(size_t)width * j + (size_t)k];
        } else {
            float *f = (float *)buf + (size_t)k * count;
            for (size_t j = 0; j < count; j++) f[j] = (float)src[(size_t)width * j + (size_t)k];
        }
    }
    return buf;
}

/* dst[width*j + k] = planes[k*count + j]. */
static void from_planes(const void *planes, size_t count, int width, int dbl, double *dst)
{
    for (int k = 0; k < width; k++) {
        if (dbl) {
            const double *d = (const double *)planes + (size_t)k * count;
            for (size_t j = 0; j < count; j++) dst[(size_t)width * j + (size_t)k] = d[j];
        } else {
            const float *f = (const float *)planes + (size_t)k * count;
            for (size_t j = 0; j < count; j++) dst[(size_t)width * j + (size_t)k] = (double)f[j];
        }
    }
}

static void from_real(const void *src, size_t n, int dbl, double *dst)
{
    if (dbl) memcpy(dst, src, n * sizeof(double));
    else
        for (size_t i = 0; i < n; i++) dst[i] = (double)((const float *)src)[i];
}

static void count_flags(const unsigned char *f, size_t n, size_t *flipped, size_t *singular, unsigned *all)
{
    size_t nf = 0, ns = 0;
    unsigned any = 0;
    for (size_t j = 0; j < n; j++) {
        nf += (f[j] & 1u) != 0; /* SAC_POLAR_FLIPPED */
        ns += (f[j] & 2u) != 0; /* SAC_POLAR_SINGULAR */
        any |= f[j];
    }
    if (flipped) *flipped = nf;
    if (singular) *singular = ns;
    if (all) *all = any;
}

static int effective_double(sac_opencl *cl, int use_double) { return use_double && sac__opencl_has_fp64(cl); }

/* The most work-items of this kernel in one group on cl's device (CL_KERNEL_WORK_GROUP_SIZE:
 * it can be below the device's maximum for a kernel heavy in registers); 0 if unknown. */
static size_t kernel_group_limit(sac_opencl *cl, cl_kernel kernel)
{
    cl_device_id dev;
    size_t limit = 0;
    if (clGetCommandQueueInfo(sac__opencl_queue(cl), CL_QUEUE_DEVICE, sizeof dev, &dev, NULL) != CL_SUCCESS) return 0;
    if (clGetKernelWorkGroupInfo(kernel, dev, CL_KERNEL_WORK_GROUP_SIZE, sizeof limit, &limit, NULL) != CL_SUCCESS)
        return 0;
    return limit;
}

/* Local size for a one-item-per-work-item kernel: 64, or less where the kernel cannot run 64
 * (the result does not depend on it). */
static size_t item_local_size(sac_opencl *cl, cl_kernel kernel)
{
    size_t limit = kernel_group_limit(cl, kernel), local = LOCAL_SIZE;
    while (limit && local > limit) local /= 2;
    return local;
}

/* ---- one work-item per item: kernel(uint m, buf0, buf1, ...) ---- */

typedef struct item_buf {
    void *host;   /* input: the data to upload; output: where to read back */
    size_t bytes;
    int output;
} item_buf;

static sac_error run_per_item(sac_opencl *cl, sac_message *msg, const char *file, const char *name, int dbl,
                              size_t m, item_buf *bufs, int nbufs)
{
    if (m > UINT32_MAX / 9) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "too many triangles for the OpenCL path");
    cl_context context = sac__opencl_context(cl);
    cl_command_queue queue = sac__opencl_queue(cl);
    cl_mem mem[MAX_BUFS] = {0};
    cl_kernel kernel = NULL;
    cl_int err = CL_SUCCESS;
    sac_error status = SAC_OK;

    sac__opencl_lock(cl);
    cl_program prog;
    status = sac__opencl_program(cl, msg, file, dbl, &prog);
    if (status != SAC_OK) goto done;
    kernel = clCreateKernel(prog, name, &err);
    if (err != CL_SUCCESS) {
        status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateKernel(%s) failed (%d)", name, (int)err);
        goto done;
    }
    for (int b = 0; b < nbufs && err == CL_SUCCESS; b++)
        mem[b] = bufs[b].output ? clCreateBuffer(context, CL_MEM_WRITE_ONLY, bufs[b].bytes, NULL, &err)
                                : clCreateBuffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bufs[b].bytes,
                                                 bufs[b].host, &err);
    if (err != CL_SUCCESS) {
        status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for %s", (int)err, name);
        goto done;
    }
    cl_uint mm = (cl_uint)m;
    err = clSetKernelArg(kernel, 0, sizeof mm, &mm);
    for (int b = 0; b < nbufs && err == CL_SUCCESS; b++)
        err = clSetKernelArg(kernel, (cl_uint)(1 + b), sizeof(cl_mem), &mem[b]);
    size_t local = item_local_size(cl, kernel), global = (m + local - 1) / local * local;
    if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, kernel, 1, NULL, &global, &local, 0, NULL, NULL);
    for (int b = 0; b < nbufs && err == CL_SUCCESS; b++)
        if (bufs[b].output)
            err = clEnqueueReadBuffer(queue, mem[b], CL_TRUE, 0, bufs[b].bytes, bufs[b].host, 0, NULL, NULL);
    if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "running %s failed (%d)", name, (int)err);
done:
    if (kernel) clReleaseKernel(kernel);
    for (int b = 0; b < nbufs; b++)
        if (mem[b]) clReleaseMemObject(mem[b]);
    sac__opencl_unlock(cl);
    return status;
}

/* Allocates n REAL-sized host buffers of the given element counts; all or none. */
static int alloc_all(const sac_allocator *a, void **p, const size_t *counts, int n, size_t elem)
{
    for (int i = 0; i < n; i++) {
        p[i] = sac__alloc(a, counts[i], elem);
        if (!p[i]) {
            for (int k = 0; k < i; k++) {
                sac__free(a, p[k]);
                p[k] = NULL;
            }
            return 0;
        }
    }
    return 1;
}

sac_error sac__opencl_polar(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                            size_t count, const double *J, double *U, double *P, size_t *flipped,
                            size_t *singular, unsigned *flags)
{
    const int dbl = effective_double(cl, use_double);
    const size_t rs = dbl ? sizeof(double) : sizeof(float);
    void *hJ = to_planes(a, J, count, 9, dbl);
    void *out[2] = {0};
    const size_t counts[2] = {9 * count, 9 * count};
    unsigned char *hf = sac__alloc(a, count ? count : 1, 1);
    if (!hJ || !hf || !alloc_all(a, out, counts, 2, rs)) {
        sac__free(a, hJ);
        sac__free(a, hf);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    item_buf bufs[4] = {{hJ, 9 * count * rs, 0}, {out[0], 9 * count * rs, 1}, {out[1], 9 * count * rs, 1},
                        {hf, count, 1}};
    sac_error err = run_per_item(cl, msg, "polar", "sac_polar", dbl, count, bufs, 4);
    if (err == SAC_OK) {
        from_planes(out[0], count, 9, dbl, U);
        from_planes(out[1], count, 9, dbl, P);
        count_flags(hf, count, flipped, singular, flags);
    }
    sac__free(a, hJ);
    sac__free(a, hf);
    sac__free(a, out[0]);
    sac__free(a, out[1]);
    return err;
}

sac_error sac__opencl_rotation_log(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *U, double *out_a)
{
    const int dbl = effective_double(cl, use_double);
    const size_t rs = dbl ? sizeof(double) : sizeof(float);
    void *hU = to_planes(a, U, count, 9, dbl);
    void *ha = sac__alloc(a, 3 * count, rs);
    if (!hU || !ha) {
        sac__free(a, hU);
        sac__free(a, ha);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    item_buf bufs[2] = {{hU, 9 * count * rs, 0}, {ha, 3 * count * rs, 1}};
    sac_error err = run_per_item(cl, msg, "rotation", "sac_rotation_log", dbl, count, bufs, 2);
    if (err == SAC_OK) from_planes(ha, count, 3, dbl, out_a);
    sac__free(a, hU);
    sac__free(a, ha);
    return err;
}

sac_error sac__opencl_rotation_exp(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *in_a, double *U)
{
    const int dbl = effective_double(cl, use_double);
    const size_t rs = dbl ? sizeof(double) : sizeof(float);
    void *ha = to_planes(a, in_a, count, 3, dbl);
    void *hU = sac__alloc(a, 9 * count, rs);
    if (!hU || !ha) {
        sac__free(a, hU);
        sac__free(a, ha);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    item_buf bufs[2] = {{ha, 3 * count * rs, 0}, {hU, 9 * count * rs, 1}};
    sac_error err = run_per_item(cl, msg, "rotation", "sac_rotation_exp", dbl, count, bufs, 2);
    if (err == SAC_OK) from_planes(hU, count, 9, dbl, U);
    sac__free(a, hU);
    sac__free(a, ha);
    return err;
}

/* ---- dense operators ---- */

struct sac_opencl_dense {
    sac_opencl *cl;
    const sac_allocator *alloc;
    int dbl;
    int tall;              /* 1: reconstruction (A stored transposed), 0: projection */
    size_t rows, cols;
    size_t nchunks;        /* projection: column chunks of PROJ_CHUNK */
    cl_mem A, X, Y, partial;
    cl_kernel k1, k2;      /* projection: partial, finish; reconstruction: k1 */
    void *hX, *hY;         /* REAL staging of one application's input and output */
};

void sac__opencl_dense_destroy(sac_opencl_dense *op)
{
    if (!op) return;
    if (op->k1) clReleaseKernel(op->k1);
    if (op->k2) clReleaseKernel(op->k2);
    cl_mem mems[4] = {op->A, op->X, op->Y, op->partial};
    for (int i = 0; i < 4; i++)
        if (mems[i]) clReleaseMemObject(mems[i]);
    sac__free(op->alloc, op->hX);
    sac__free(op->alloc, op->hY);
    sac__free(op->alloc, op);
}

static sac_error dense_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double, int tall,
                              size_t rows, size_t cols, const double *A, sac_opencl_dense **out)
{
    *out = NULL;
    if (rows == 0 || cols == 0 || rows > UINT32_MAX / 9 || cols > UINT32_MAX / 9)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "a %zu x %zu operator is not supported on OpenCL", rows, cols);
    const int dbl = effective_double(cl, use_double);
    const size_t rs = dbl ? sizeof(double) : sizeof(float);
    sac_opencl_dense *op = sac__calloc(a, 1, sizeof *op);
    if (!op) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    op->cl = cl;
    op->alloc = a;
    op->dbl = dbl;
    op->tall = tall;
    op->rows = rows;
    op->cols = cols;
    op->nchunks = tall ? 0 : (cols + PROJ_CHUNK - 1) / PROJ_CHUNK;
    op->hX = sac__alloc(a, 9 * cols, rs);
    op->hY = sac__alloc(a, 9 * rows, rs);
    /* The device copy in REAL: projection Pm row-major (rows = l, cols = m) from PmT; the
     * reconstruction (rows = m, cols = l) keeps Rt, the transposed layout its kernel reads. */
    void *hA = sac__alloc(a, rows * cols, rs);
    if (!op->hX || !op->hY || !hA) {
        sac__free(op->alloc, hA);
        sac__opencl_dense_destroy(op);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    for (size_t c = 0; c < cols; c++)
        for (size_t r = 0; r < rows; r++) {
            /* element (r, c) of the operator: A is PmT (m x l) or Rt (l x m) */
            double x = A[c * rows + r];
            size_t dst = tall ? c * rows + r : r * cols + c;
            if (dbl) ((double *)hA)[dst] = x;
            else ((float *)hA)[dst] = (float)x;
        }

    cl_context context = sac__opencl_context(cl);
    cl_int err = CL_SUCCESS;
    sac_error status = SAC_OK;
    sac__opencl_lock(cl);
    cl_program prog;
    status = sac__opencl_program(cl, msg, "projection", dbl, &prog);
    if (status == SAC_OK) {
        op->k1 = clCreateKernel(prog, tall ? "sac_reconstruct" : "sac_project_partial", &err);
        if (err == CL_SUCCESS && !tall) op->k2 = clCreateKernel(prog, "sac_project_finish", &err);
        if (err != CL_SUCCESS)
            status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateKernel (projection.cl) failed (%d)", (int)err);
    }
    if (status == SAC_OK) {
        /* 64 is part of the summation order (reqd_work_group_size): no smaller fallback */
        size_t lim1 = kernel_group_limit(cl, op->k1), lim2 = op->k2 ? kernel_group_limit(cl, op->k2) : LOCAL_SIZE;
        if ((lim1 && lim1 < LOCAL_SIZE) || (lim2 && lim2 < LOCAL_SIZE))
            status = sac__fail(msg, SAC_ERROR_UNSUPPORTED, "%s runs at most %zu work-items of the %s kernel, not 64",
                               sac__opencl_device_name(cl), lim1 < lim2 ? lim1 : lim2, tall ? "reconstruct" : "project");
    }
    if (status == SAC_OK) {
        op->A = clCreateBuffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, rows * cols * rs, hA, &err);
        if (err == CL_SUCCESS) op->X = clCreateBuffer(context, CL_MEM_READ_ONLY, 9 * cols * rs, NULL, &err);
        if (err == CL_SUCCESS) op->Y = clCreateBuffer(context, CL_MEM_READ_WRITE, 9 * rows * rs, NULL, &err);
        if (err == CL_SUCCESS && !tall)
            op->partial = clCreateBuffer(context, CL_MEM_READ_WRITE, 9 * rows * op->nchunks * rs, NULL, &err);
        if (err != CL_SUCCESS)
            status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for a %zu x %zu operator", (int)err,
                               rows, cols);
    }
    if (status == SAC_OK) {
        /* the arguments that do not change between applications */
        cl_uint r = (cl_uint)rows, c = (cl_uint)cols, chunk = PROJ_CHUNK, n = (cl_uint)(9 * rows),
                nch = (cl_uint)op->nchunks;
        err = clSetKernelArg(op->k1, 0, sizeof r, &r);
        if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 1, sizeof c, &c);
        if (tall) {
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 2, sizeof(cl_mem), &op->A);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 3, sizeof(cl_mem), &op->X);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 4, sizeof(cl_mem), &op->Y);
        } else {
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 2, sizeof chunk, &chunk);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 3, sizeof(cl_mem), &op->A);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 4, sizeof(cl_mem), &op->X);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k1, 5, sizeof(cl_mem), &op->partial);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k2, 0, sizeof n, &n);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k2, 1, sizeof nch, &nch);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k2, 2, sizeof(cl_mem), &op->partial);
            if (err == CL_SUCCESS) err = clSetKernelArg(op->k2, 3, sizeof(cl_mem), &op->Y);
        }
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clSetKernelArg failed (%d)", (int)err);
    }
    sac__opencl_unlock(cl);
    sac__free(op->alloc, hA);
    if (status != SAC_OK) {
        sac__opencl_dense_destroy(op);
        return status;
    }
    *out = op;
    return SAC_OK;
}

sac_error sac__opencl_projection_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                        int use_double, size_t l, size_t m, const double *PmT,
                                        sac_opencl_dense **out)
{
    return dense_create(cl, a, msg, use_double, 0, l, m, PmT, out);
}

sac_error sac__opencl_reconstruction_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                            int use_double, size_t l, size_t m, const double *Rt,
                                            sac_opencl_dense **out)
{
    return dense_create(cl, a, msg, use_double, 1, m, l, Rt, out);
}

/* Enqueues one application on the input buffer X (op->X or another of 9 x cols REAL) and the
 * blocking read of the result into op->hY. Caller holds the lock. */
static cl_int dense_enqueue(sac_opencl_dense *op, cl_mem X)
{
    const size_t rs = op->dbl ? sizeof(double) : sizeof(float);
    cl_command_queue queue = sac__opencl_queue(op->cl);
    size_t local[2] = {LOCAL_SIZE, 1};
    cl_int err = clSetKernelArg(op->k1, op->tall ? 3 : 4, sizeof(cl_mem), &X);
    if (op->tall) {
        size_t global = (op->rows + LOCAL_SIZE - 1) / LOCAL_SIZE * LOCAL_SIZE;
        if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, op->k1, 1, NULL, &global, local, 0, NULL, NULL);
    } else {
        size_t global[2] = {LOCAL_SIZE * op->nchunks, (op->rows + PROJ_ROWS - 1) / PROJ_ROWS};
        if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, op->k1, 2, NULL, global, local, 0, NULL, NULL);
        size_t g2 = (9 * op->rows + LOCAL_SIZE - 1) / LOCAL_SIZE * LOCAL_SIZE;
        if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, op->k2, 1, NULL, &g2, local, 0, NULL, NULL);
    }
    if (err == CL_SUCCESS) err = clEnqueueReadBuffer(queue, op->Y, CL_TRUE, 0, 9 * op->rows * rs, op->hY, 0, NULL, NULL);
    return err;
}

static sac_error dense_apply(sac_opencl_dense *op, sac_message *msg, const double *in, double *out)
{
    const size_t rs = op->dbl ? sizeof(double) : sizeof(float);
    if (op->dbl) memcpy(op->hX, in, 9 * op->cols * rs);
    else
        for (size_t i = 0; i < 9 * op->cols; i++) ((float *)op->hX)[i] = (float)in[i];
    sac__opencl_lock(op->cl);
    cl_int err = clEnqueueWriteBuffer(sac__opencl_queue(op->cl), op->X, CL_FALSE, 0, 9 * op->cols * rs, op->hX, 0,
                                      NULL, NULL);
    if (err == CL_SUCCESS) err = dense_enqueue(op, op->X);
    sac__opencl_unlock(op->cl);
    if (err != CL_SUCCESS)
        return sac__fail(msg, SAC_ERROR_OPENCL, "running the %s kernel failed (%d)", op->tall ? "reconstruct" : "project",
                         (int)err);
    from_real(op->hY, 9 * op->rows, op->dbl, out);
    return SAC_OK;
}

sac_error sac__opencl_reconstruct(sac_opencl_dense *op, sac_message *msg, const double *desc, double *fields)
{
    if (!op->tall)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "sac__opencl_reconstruct needs a reconstruction operator");
    return dense_apply(op, msg, desc, fields);
}

/* ---- the encoder's frame: gradients -> fields -> descriptors, resident on the device ---- */

struct sac_opencl_frame {
    sac_opencl *cl;
    const sac_allocator *alloc;
    int dbl;
    size_t nverts, ntris;
    sac_opencl_dense *project;  /* not owned */
    cl_mem faces, pos[6], J, fields, flags;
    cl_kernel grad, pack;
    void *hpos;                 /* 6 planes of nverts REAL: prev x y z, target x y z */
    unsigned char *hflags;
};

void sac__opencl_frame_destroy(sac_opencl_frame *fr)
{
    if (!fr) return;
    if (fr->grad) clReleaseKernel(fr->grad);
    if (fr->pack) clReleaseKernel(fr->pack);
    cl_mem mems[4] = {fr->faces, fr->J, fr->fields, fr->flags};
    for (int i = 0; i < 4; i++)
        if (mems[i]) clReleaseMemObject(mems[i]);
    for (int i = 0; i < 6; i++)
        if (fr->pos[i]) clReleaseMemObject(fr->pos[i]);
    sac__free(fr->alloc, fr->hpos);
    sac__free(fr->alloc, fr->hflags);
    sac__free(fr->alloc, fr);
}

sac_error sac__opencl_frame_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg, size_t nverts,
                                   size_t ntris, const uint32_t *faces, sac_opencl_dense *project,
                                   sac_opencl_frame **out)
{
    *out = NULL;
    if (!project || project->tall || project->cols != ntris)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "sac__opencl_frame_create needs this mesh's projection operator");
    if (nverts == 0 || ntris == 0 || nverts > UINT32_MAX || ntris > UINT32_MAX / 9)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mesh too large for the OpenCL path");
    sac_opencl_frame *fr = sac__calloc(a, 1, sizeof *fr);
    if (!fr) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    fr->cl = cl;
    fr->alloc = a;
    fr->dbl = project->dbl;
    fr->nverts = nverts;
    fr->ntris = ntris;
    fr->project = project;
    const size_t rs = fr->dbl ? sizeof(double) : sizeof(float);
    fr->hpos = sac__alloc(a, 6 * nverts, rs);
    fr->hflags = sac__alloc(a, ntris, 1);
    if (!fr->hpos || !fr->hflags) {
        sac__opencl_frame_destroy(fr);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    cl_context context = sac__opencl_context(cl);
    cl_int err = CL_SUCCESS;
    sac_error status = SAC_OK;
    cl_program pg, pf;
    sac__opencl_lock(cl);
    status = sac__opencl_program(cl, msg, "gradient", fr->dbl, &pg);
    if (status == SAC_OK) status = sac__opencl_program(cl, msg, "fields", fr->dbl, &pf);
    if (status == SAC_OK) {
        fr->grad = clCreateKernel(pg, "sac_gradient", &err);
        if (err == CL_SUCCESS) fr->pack = clCreateKernel(pf, "sac_fields_from_gradients", &err);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateKernel failed (%d)", (int)err);
    }
    if (status == SAC_OK) {
        fr->faces = clCreateBuffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, 3 * ntris * sizeof(cl_uint),
                                   (void *)faces, &err);
        for (int k = 0; k < 6 && err == CL_SUCCESS; k++)
            fr->pos[k] = clCreateBuffer(context, CL_MEM_READ_ONLY, nverts * rs, NULL, &err);
        if (err == CL_SUCCESS) fr->J = clCreateBuffer(context, CL_MEM_READ_WRITE, 9 * ntris * rs, NULL, &err);
        if (err == CL_SUCCESS) fr->fields = clCreateBuffer(context, CL_MEM_READ_WRITE, 9 * ntris * rs, NULL, &err);
        if (err == CL_SUCCESS) fr->flags = clCreateBuffer(context, CL_MEM_WRITE_ONLY, ntris, NULL, &err);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d)", (int)err);
    }
    if (status == SAC_OK) {
        cl_uint m = (cl_uint)ntris;
        err = clSetKernelArg(fr->grad, 0, sizeof m, &m);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->grad, 1, sizeof(cl_mem), &fr->faces);
        for (int k = 0; k < 6 && err == CL_SUCCESS; k++)
            err = clSetKernelArg(fr->grad, (cl_uint)(2 + k), sizeof(cl_mem), &fr->pos[k]);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->grad, 8, sizeof(cl_mem), &fr->J);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->pack, 0, sizeof m, &m);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->pack, 1, sizeof(cl_mem), &fr->J);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->pack, 2, sizeof(cl_mem), &fr->fields);
        if (err == CL_SUCCESS) err = clSetKernelArg(fr->pack, 3, sizeof(cl_mem), &fr->flags);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clSetKernelArg failed (%d)", (int)err);
    }
    sac__opencl_unlock(cl);
    if (status != SAC_OK) {
        sac__opencl_frame_destroy(fr);
        return status;
    }
    *out = fr;
    return SAC_OK;
}

sac_error sac__opencl_frame_descriptors(sac_opencl_frame *fr, sac_message *msg, const double *prev,
                                        const double *target, int polar, double *desc, size_t *flipped,
                                        size_t *singular)
{
    const size_t n = fr->nverts, m = fr->ntris, rs = fr->dbl ? sizeof(double) : sizeof(float);
    for (int k = 0; k < 6; k++) {
        const double *src = k < 3 ? prev : target;
        if (fr->dbl) {
            double *d = (double *)fr->hpos + (size_t)k * n;
            for (size_t i = 0; i < n; i++) d[i] = src[3 * i + (size_t)(k % 3)];
        } else {
            float *f = (float *)fr->hpos + (size_t)k * n;
            for (size_t i = 0; i < n; i++) f[i] = (float)src[3 * i + (size_t)(k % 3)];
        }
    }
    cl_command_queue queue = sac__opencl_queue(fr->cl);
    size_t lg = item_local_size(fr->cl, fr->grad), gg = (m + lg - 1) / lg * lg;
    size_t lp = item_local_size(fr->cl, fr->pack), gp = (m + lp - 1) / lp * lp;
    sac__opencl_lock(fr->cl);
    cl_int err = CL_SUCCESS;
    for (int k = 0; k < 6 && err == CL_SUCCESS; k++)
        err = clEnqueueWriteBuffer(queue, fr->pos[k], CL_FALSE, 0, n * rs, (char *)fr->hpos + (size_t)k * n * rs, 0,
                                   NULL, NULL);
    if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, fr->grad, 1, NULL, &gg, &lg, 0, NULL, NULL);
    if (polar && err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, fr->pack, 1, NULL, &gp, &lp, 0, NULL, NULL);
    if (polar && err == CL_SUCCESS)
        err = clEnqueueReadBuffer(queue, fr->flags, CL_FALSE, 0, m, fr->hflags, 0, NULL, NULL);
    /* the raw-J ablation projects the J planes themselves: plane k of J is field k */
    if (err == CL_SUCCESS) err = dense_enqueue(fr->project, polar ? fr->fields : fr->J);
    sac__opencl_unlock(fr->cl);
    if (err != CL_SUCCESS) return sac__fail(msg, SAC_ERROR_OPENCL, "the OpenCL frame pipeline failed (%d)", (int)err);
    from_real(fr->project->hY, 9 * fr->project->rows, fr->dbl, desc);
    if (polar) count_flags(fr->hflags, m, flipped, singular, NULL);
    else count_flags(NULL, 0, flipped, singular, NULL);
    return SAC_OK;
}

#endif /* SAC_HAVE_OPENCL */
