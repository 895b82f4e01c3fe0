/* opencl_backend.c - the OpenCL table of the backend interface (backend.h): the stage
 * launchers of opencl.c and opencl_stages.c, and the C reference (backend/cpu.c) for what
 * stays on the host or what the device cannot compute bit-identically (no cl_khr_fp64). */
#include "backend/backend.h"

#ifdef SAC_HAVE_OPENCL

#include <time.h>

#include "backend/context.h"
#include "backend/opencl_pred.h"
#include "backend/opencl_stages.h"
#include "common/alloc.h"
#include "geometry/gradient.h"
#include "paper/basis.h"
#include "predictive/postfilter.h"

static sac_error cl_gradients(sac_context *ctx, sac_message *msg, int use_double, size_t nverts, size_t ntris,
                              const uint32_t *faces, const double *src, const double *dst, double *J)
{
    return sac__opencl_gradients(ctx->cl, msg, use_double, nverts, ntris, faces, src, dst, J);
}

static sac_error cl_polar(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *J, double *U,
                          double *P)
{
    return sac__opencl_polar(ctx->cl, ctx->alloc, msg, use_double, count, J, U, P, NULL, NULL, NULL);
}

static sac_error cl_rotation_log(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *U,
                                 double *a)
{
    return sac__opencl_rotation_log(ctx->cl, ctx->alloc, msg, use_double, count, U, a);
}

static sac_error cl_rotation_exp(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *a,
                                 double *U)
{
    return sac__opencl_rotation_exp(ctx->cl, ctx->alloc, msg, use_double, count, a, U);
}

/* ---- the paper mode: the encoder's steps 3a-3c on the device, with J and the fields
 * resident there; the reconstruction of 3e on the device where it has fp64 (then bit-identical
 * to C, so the closed loop is the same on every backend); the rest on the C reference. */

struct sac_backend_paper {
    const sac_allocator *a;
    sac_backend_paper *cpu;                       /* the C reference's state, for the rest */
    const uint32_t *faces;
    size_t ntris;
    sac_opencl_dense *project, *reconstruct;      /* NULL where not used */
    sac_opencl_frame *frame;                      /* encoder only */
};

static void cl_paper_destroy(sac_backend_paper *st)
{
    if (!st) return;
    sac__opencl_frame_destroy(st->frame);
    sac__opencl_dense_destroy(st->project);
    sac__opencl_dense_destroy(st->reconstruct);
    sac__backend_cpu.paper_destroy(st->cpu);
    sac__free(st->a, st);
}

static sac_error cl_paper_create(sac_context *ctx, sac_message *msg, const sac_backend_paper_mesh *mesh, int encoder,
                                 sac_backend_paper **out)
{
    *out = NULL;
    sac_backend_paper *st = sac__calloc(ctx->alloc, 1, sizeof *st);
    if (!st) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    st->a = ctx->alloc;
    st->faces = mesh->faces;
    st->ntris = mesh->ntris;
    sac_error err = sac__backend_cpu.paper_create(ctx, msg, mesh, encoder, &st->cpu);
    const double *PmT, *Rt;
    sac__codec_basis_operators(mesh->basis, &PmT, &Rt);
    if (err == SAC_OK && encoder) {
        err = sac__opencl_projection_create(ctx->cl, ctx->alloc, msg, 1, mesh->l, mesh->ntris, PmT, &st->project);
        if (err == SAC_OK)
            err = sac__opencl_frame_create(ctx->cl, ctx->alloc, msg, mesh->nverts, mesh->ntris, mesh->faces, st->project,
                                           &st->frame);
    }
    if (err == SAC_OK && sac__opencl_has_fp64(ctx->cl))
        err = sac__opencl_reconstruction_create(ctx->cl, ctx->alloc, msg, 1, mesh->l, mesh->ntris, Rt, &st->reconstruct);
    if (err != SAC_OK) {
        cl_paper_destroy(st);
        return err;
    }
    *out = st;
    return SAC_OK;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static sac_error cl_paper_descriptors(sac_backend_paper *st, sac_message *msg, const double *prev,
                                      const double *target, int polar, double *desc, sac_backend_paper_stats *stats)
{
    if (!st->frame) return sac__backend_cpu.paper_descriptors(st->cpu, msg, prev, target, polar, desc, stats);
    double t = now();
    /* the gradient kernel does not count degenerate triangles: a host pass does */
    for (size_t j = 0; j < st->ntris; j++) {
        const uint32_t *f = st->faces + 3 * j;
        stats->degenerate += (size_t)sac__triangle_is_degenerate(prev + 3 * (size_t)f[0], prev + 3 * (size_t)f[1],
                                                                 prev + 3 * (size_t)f[2]);
    }
    size_t flipped = 0, singular = 0;
    sac_error err = sac__opencl_frame_descriptors(st->frame, msg, prev, target, polar, desc, &flipped, &singular);
    stats->flipped += flipped;
    stats->t_gradient += now() - t; /* one fused step: the encoder's stats report it as 3a */
    return err;
}

static sac_error cl_paper_reconstruct(sac_backend_paper *st, sac_message *msg, const double *desc, double *fields)
{
    if (!st->reconstruct) return sac__backend_cpu.paper_reconstruct(st->cpu, msg, desc, fields);
    return sac__opencl_reconstruct(st->reconstruct, msg, desc, fields);
}

/* ---- the post-filter: kernels/postfilter.cl in double, bit-identical to the C reference
 * (which runs instead on a device without cl_khr_fp64). The ring is uploaded once; per
 * estimate the frames go up (staged into one refs and one nrefs buffer) and est comes back. */

struct sac_backend_filter {
    const sac_allocator *a;
    sac_opencl *cl;
    sac_backend_filter *cpu;   /* the C reference's state where the device has no fp64, else NULL */
    size_t n;
    cl_kernel kernel;
    cl_mem start, ring, cur, ncur, refs, nrefs, est;
};

static void cl_filter_destroy(sac_backend_filter *st)
{
    if (!st) return;
    if (st->cpu) sac__backend_cpu.filter_destroy(st->cpu);
    if (st->kernel) clReleaseKernel(st->kernel);
    cl_mem mems[7] = {st->start, st->ring, st->cur, st->ncur, st->refs, st->nrefs, st->est};
    for (int i = 0; i < 7; i++)
        if (mems[i]) clReleaseMemObject(mems[i]);
    sac__free(st->a, st);
}

static sac_error cl_filter_create(sac_context *ctx, sac_message *msg, const sac_backend_filter_mesh *mesh,
                                  sac_backend_filter **out)
{
    *out = NULL;
    sac_backend_filter *st = sac__calloc(ctx->alloc, 1, sizeof *st);
    if (!st) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    st->a = ctx->alloc;
    st->cl = ctx->cl;
    st->n = mesh->n;
    if (!sac__opencl_has_fp64(ctx->cl)) { /* the context's backend string says so */
        sac_error err = sac__backend_cpu.filter_create(ctx, msg, mesh, &st->cpu);
        if (err != SAC_OK) {
            cl_filter_destroy(st);
            return err;
        }
        *out = st;
        return SAC_OK;
    }
    const size_t n = mesh->n, nring = mesh->start[n], rs = 3 * n * sizeof(double);
    if (n == 0 || n > UINT32_MAX / 3) {
        cl_filter_destroy(st);
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "%zu vertices: too many for the OpenCL post-filter", n);
    }
    cl_context context = sac__opencl_context(ctx->cl);
    cl_int err = CL_SUCCESS;
    cl_program prog;
    sac__opencl_lock(ctx->cl);
    sac_error status = sac__opencl_program(ctx->cl, msg, "postfilter", 1, &prog);
    if (status == SAC_OK) {
        st->kernel = clCreateKernel(prog, "sac_postfilter_estimate", &err);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateKernel(sac_postfilter_estimate) failed (%d)", (int)err);
    }
    sac__opencl_unlock(ctx->cl);
    if (status == SAC_OK) {
        const cl_mem_flags in = CL_MEM_READ_ONLY;
        st->start = clCreateBuffer(context, in | CL_MEM_COPY_HOST_PTR, (n + 1) * sizeof(cl_uint), (void *)mesh->start, &err);
        if (err == CL_SUCCESS)
            st->ring = clCreateBuffer(context, in | CL_MEM_COPY_HOST_PTR, (nring ? nring : 1) * sizeof(cl_uint),
                                      (void *)mesh->ring, &err);
        if (err == CL_SUCCESS) st->cur = clCreateBuffer(context, in, rs, NULL, &err);
        if (err == CL_SUCCESS) st->ncur = clCreateBuffer(context, in, rs, NULL, &err);
        if (err == CL_SUCCESS) st->refs = clCreateBuffer(context, in, SAC_POSTFILTER_WINDOW * rs, NULL, &err);
        if (err == CL_SUCCESS) st->nrefs = clCreateBuffer(context, in, SAC_POSTFILTER_WINDOW * rs, NULL, &err);
        if (err == CL_SUCCESS) st->est = clCreateBuffer(context, CL_MEM_WRITE_ONLY, rs, NULL, &err);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for the post-filter", (int)err);
    }
    if (status == SAC_OK) {
        cl_uint nn = (cl_uint)n;
        cl_mem args[7] = {st->start, st->ring, st->cur, st->ncur, st->refs, st->nrefs, st->est};
        err = clSetKernelArg(st->kernel, 0, sizeof nn, &nn);
        for (cl_uint i = 0; i < 7 && err == CL_SUCCESS; i++) err = clSetKernelArg(st->kernel, 2 + i, sizeof(cl_mem), &args[i]);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clSetKernelArg failed (%d)", (int)err);
    }
    if (status != SAC_OK) {
        cl_filter_destroy(st);
        return status;
    }
    *out = st;
    return SAC_OK;
}

static sac_error cl_postfilter_estimate(sac_backend_filter *st, sac_message *msg, const double *cur,
                                        const double *ncur, const double *const *refs, const double *const *nrefs,
                                        size_t k, double *est)
{
    if (st->cpu) return sac__backend_cpu.postfilter_estimate(st->cpu, msg, cur, ncur, refs, nrefs, k, est);
    if (k > SAC_POSTFILTER_WINDOW)
        return sac__fail(msg, SAC_ERROR_INTERNAL, "%zu reference frames for the post-filter (at most %d)", k,
                         SAC_POSTFILTER_WINDOW);
    const size_t rs = 3 * st->n * sizeof(double);
    cl_command_queue queue = sac__opencl_queue(st->cl);
    size_t global = st->n; /* the implementation picks the group size: the kernel is heavy in registers */
    cl_uint kk = (cl_uint)k;
    sac__opencl_lock(st->cl);
    cl_int err = clEnqueueWriteBuffer(queue, st->cur, CL_FALSE, 0, rs, cur, 0, NULL, NULL);
    if (err == CL_SUCCESS) err = clEnqueueWriteBuffer(queue, st->ncur, CL_FALSE, 0, rs, ncur, 0, NULL, NULL);
    for (size_t j = 0; j < k && err == CL_SUCCESS; j++) {
        err = clEnqueueWriteBuffer(queue, st->refs, CL_FALSE, j * rs, rs, refs[j], 0, NULL, NULL);
        if (err == CL_SUCCESS) err = clEnqueueWriteBuffer(queue, st->nrefs, CL_FALSE, j * rs, rs, nrefs[j], 0, NULL, NULL);
    }
    if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 1, sizeof kk, &kk);
    if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, st->kernel, 1, NULL, &global, NULL, 0, NULL, NULL);
    if (err == CL_SUCCESS) err = clEnqueueReadBuffer(queue, st->est, CL_TRUE, 0, rs, est, 0, NULL, NULL);
    if (err != CL_SUCCESS) clFinish(queue); /* no write may still read the caller's arrays */
    sac__opencl_unlock(st->cl);
    if (err != CL_SUCCESS) return sac__fail(msg, SAC_ERROR_OPENCL, "running the post-filter kernel failed (%d)", (int)err);
    return SAC_OK;
}

const sac_backend sac__backend_opencl = {
    .name = "opencl",
    .gradients = cl_gradients,
    .polar = cl_polar,
    .rotation_log = cl_rotation_log,
    .rotation_exp = cl_rotation_exp,
    .paper_create = cl_paper_create,
    .paper_descriptors = cl_paper_descriptors,
    .paper_reconstruct = cl_paper_reconstruct,
    .paper_destroy = cl_paper_destroy,
    .filter_create = cl_filter_create,
    .postfilter_estimate = cl_postfilter_estimate,
    .filter_destroy = cl_filter_destroy,
    .pred_create = sac__opencl_pred_create,
    .pred_reconstruct = sac__opencl_pred_reconstruct,
    .pred_destroy = sac__opencl_pred_destroy,
};

#endif /* SAC_HAVE_OPENCL */
