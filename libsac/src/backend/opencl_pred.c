/* opencl_pred.c - the predictive mode's decoder, pass 2, on the device (backend.h,
 * pred_create / pred_reconstruct / pred_destroy of the OpenCL table): kernels/predict.cl in
 * double, bit-identical to sac__pred_reconstruct.
 *
 * The plan and its schedule are uploaded once: the order positions grouped by dependency
 * level (a vertex's level is one more than the highest of the vertices its prediction reads
 * in the same frame), which one work-group per frame walks with a barrier between levels.
 * Per call the distinct reference frames go up once each, with each frame's residuals, sizes
 * and reference normals (computed here, as sac__pred_reconstruct does), and the frames come
 * back. Device buffers grow with the calls' needs and are kept. */
#include "backend/opencl_pred.h"

#ifdef SAC_HAVE_OPENCL

#include <string.h>

#include "backend/context.h"
#include "common/alloc.h"
#include "geometry/normals.h"

#define TASK_UINTS (6 + SAC_BACKEND_PRED_MORE) /* SAC_PR_TASK of predict.cl */
#define NONE 0xffffffffu
#define GROUP 32 /* work-items per frame: a dependency level is narrow (bench/README.md) */

enum { PLAN_ORDER, PLAN_CAND_START, PLAN_CAND, PLAN_NB_START, PLAN_NB, PLAN_RING_START, PLAN_RING, PLAN_FACES, PLAN_VSCALE,
       PLAN_LSTART, PLAN_SCHED, PLAN_BUFFERS };
enum { CALL_REFS, CALL_TASK, CALL_ALPHA, CALL_NORMAL, CALL_Q, CALL_RABS, CALL_OUT, CALL_BAD, CALL_BUFFERS };

struct sac_backend_pred {
    const sac_allocator *a;
    sac_opencl *cl;
    sac_backend_pred_plan plan;
    cl_uint nlevels;
    size_t local;
    cl_kernel kernel;
    cl_mem plan_mem[PLAN_BUFFERS];
    cl_mem call_mem[CALL_BUFFERS];
    size_t frames_cap, refs_cap; /* what call_mem holds room for */
    double *normal;              /* host scratch: one frame's reference normals (n x 3) */
    uint32_t *task;              /* frames_cap x TASK_UINTS */
    double *alpha;               /* frames_cap */
    cl_uint *bad;                /* frames_cap */
};

void sac__opencl_pred_destroy(sac_backend_pred *st)
{
    if (!st) return;
    if (st->kernel) clReleaseKernel(st->kernel);
    for (int i = 0; i < PLAN_BUFFERS; i++)
        if (st->plan_mem[i]) clReleaseMemObject(st->plan_mem[i]);
    for (int i = 0; i < CALL_BUFFERS; i++)
        if (st->call_mem[i]) clReleaseMemObject(st->call_mem[i]);
    sac__free(st->a, st->normal);
    sac__free(st->a, st->task);
    sac__free(st->a, st->alpha);
    sac__free(st->a, st->bad);
    sac__free(st->a, st);
}

/* The dependency levels of plan's order positions: lstart (levels + 1) and sched (n, the
 * positions level by level, ascending within one), both allocated here. */
static sac_error schedule(const sac_allocator *a, sac_message *msg, const sac_backend_pred_plan *pl, cl_uint **lstart_out,
                          cl_uint **sched_out, cl_uint *nlevels)
{
    const size_t n = pl->n;
    cl_uint *rank = sac__alloc(a, n, sizeof *rank), *level = sac__alloc(a, n, sizeof *level);
    cl_uint *sched = sac__alloc(a, n ? n : 1, sizeof *sched), *lstart = NULL;
    sac_error err = SAC_OK;
    if (!rank || !level || !sched) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the decoding schedule");
        goto done;
    }
    for (size_t k = 0; k < n; k++) rank[pl->order[k]] = (cl_uint)k;
    cl_uint top = 0;
    for (size_t k = 0; k < n; k++) {
        cl_uint l = 0;
#define DEP(u) do { const cl_uint r_ = rank[(u)]; if (r_ < k && level[r_] + 1 > l) l = level[r_] + 1; } while (0)
        for (uint32_t i = pl->ring_start[k]; i < pl->ring_start[k + 1]; i++) DEP(pl->ring[i]);
        for (uint32_t i = pl->nb_start[k]; i < pl->nb_start[k + 1]; i++) DEP(pl->nb[i]);
        for (uint32_t i = pl->cand_start[k]; i < pl->cand_start[k + 1]; i++)
            for (int c = 0; c < 3; c++) DEP(pl->faces[3 * (size_t)pl->cand[i] + (size_t)c]);
#undef DEP
        level[k] = l;
        if (l + 1 > top) top = l + 1;
    }
    lstart = sac__calloc(a, (size_t)top + 1, sizeof *lstart);
    if (!lstart) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the decoding schedule");
        goto done;
    }
    for (size_t k = 0; k < n; k++) lstart[level[k] + 1]++;
    for (cl_uint l = 0; l < top; l++) lstart[l + 1] += lstart[l];
    for (size_t k = 0; k < n; k++) sched[rank[k] = lstart[level[k]]++] = (cl_uint)k; /* rank: reused as a cursor */
    for (cl_uint l = top; l > 0; l--) lstart[l] = lstart[l - 1];
    lstart[0] = 0;
    *nlevels = top;
done:
    sac__free(a, rank);
    sac__free(a, level);
    if (err != SAC_OK) {
        sac__free(a, sched);
        sac__free(a, lstart);
        sched = lstart = NULL;
    }
    *sched_out = sched;
    *lstart_out = lstart;
    return err;
}

sac_error sac__opencl_pred_create(sac_context *ctx, sac_message *msg, const sac_backend_pred_plan *plan, sac_backend_pred **out)
{
    *out = NULL;
    if (!sac__opencl_has_fp64(ctx->cl))
        return sac__fail(msg, SAC_ERROR_UNSUPPORTED, "the OpenCL device has no cl_khr_fp64: the predictive decoder runs on the C path");
    const size_t n = plan->n;
    if (n == 0 || n > UINT32_MAX / 4 || plan->m > UINT32_MAX / 3)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "%zu vertices: too many for the OpenCL decoder", n);
    sac_backend_pred *st = sac__calloc(ctx->alloc, 1, sizeof *st);
    if (!st) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    st->a = ctx->alloc;
    st->cl = ctx->cl;
    st->plan = *plan;
    cl_uint *lstart = NULL, *sched = NULL;
    sac_error status = schedule(st->a, msg, plan, &lstart, &sched, &st->nlevels);
    cl_int err = CL_SUCCESS;
    if (status == SAC_OK) {
        cl_program prog;
        sac__opencl_lock(st->cl);
        status = sac__opencl_program(st->cl, msg, "predict", 1, &prog);
        if (status == SAC_OK) {
            st->kernel = clCreateKernel(prog, "sac_pred_reconstruct", &err);
            if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateKernel(sac_pred_reconstruct) failed (%d)", (int)err);
        }
        size_t most = 0;
        if (status == SAC_OK) {
            cl_device_id dev;
            clGetCommandQueueInfo(sac__opencl_queue(st->cl), CL_QUEUE_DEVICE, sizeof dev, &dev, NULL);
            err = clGetKernelWorkGroupInfo(st->kernel, dev, CL_KERNEL_WORK_GROUP_SIZE, sizeof most, &most, NULL);
            if (err != CL_SUCCESS || most == 0) most = 1;
        }
        sac__opencl_unlock(st->cl);
        st->local = most < GROUP ? most : GROUP;
    }
    if (status == SAC_OK) {
        cl_context context = sac__opencl_context(st->cl);
        const void *host[PLAN_BUFFERS] = {plan->order, plan->cand_start, plan->cand, plan->nb_start, plan->nb,
                                          plan->ring_start, plan->ring, plan->faces, plan->vscale, lstart, sched};
        const size_t count[PLAN_BUFFERS] = {n, n + 1, plan->cand_start[n], n + 1, plan->nb_start[n], n + 1,
                                            plan->ring_start[n], 3 * plan->m, plan->vscale ? n : 0, (size_t)st->nlevels + 1, n};
        for (int i = 0; i < PLAN_BUFFERS && err == CL_SUCCESS; i++) {
            const size_t size = (i == PLAN_VSCALE ? sizeof(double) : sizeof(cl_uint)) * (count[i] ? count[i] : 1);
            const double one = 1.0;
            const void *src = count[i] ? host[i] : (i == PLAN_VSCALE ? (const void *)&one : (const void *)&one);
            st->plan_mem[i] = clCreateBuffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, size, (void *)src, &err);
        }
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for the decoder's plan", (int)err);
    }
    sac__free(st->a, lstart);
    sac__free(st->a, sched);
    if (status == SAC_OK) {
        const cl_uint nn = (cl_uint)n, dist = plan->dist_weight != 0, arith = plan->arith, hv = plan->vscale != NULL;
        err = clSetKernelArg(st->kernel, 0, sizeof nn, &nn);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 1, sizeof st->nlevels, &st->nlevels);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 2, sizeof plan->step, &plan->step);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 3, sizeof plan->near_weight, &plan->near_weight);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 4, sizeof dist, &dist);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 5, sizeof arith, &arith);
        if (err == CL_SUCCESS) err = clSetKernelArg(st->kernel, 6, sizeof hv, &hv);
        for (cl_uint i = 0; i < PLAN_BUFFERS && err == CL_SUCCESS; i++)
            err = clSetKernelArg(st->kernel, 7 + i, sizeof(cl_mem), &st->plan_mem[i]);
        if (err != CL_SUCCESS) status = sac__fail(msg, SAC_ERROR_OPENCL, "clSetKernelArg failed (%d)", (int)err);
    }
    if (status != SAC_OK) {
        sac__opencl_pred_destroy(st);
        return status;
    }
    *out = st;
    return SAC_OK;
}

/* Room for frames frames, host and device (contents not kept). The caller holds the queue's
 * lock. */
static sac_error reserve_frames(sac_backend_pred *st, sac_message *msg, size_t frames)
{
    const size_t n3 = 3 * st->plan.n;
    if (frames > st->frames_cap) {
        sac__free(st->a, st->task);
        sac__free(st->a, st->alpha);
        sac__free(st->a, st->bad);
        if (!st->normal) st->normal = sac__alloc(st->a, n3, sizeof *st->normal);
        st->task = sac__alloc(st->a, frames * TASK_UINTS, sizeof *st->task);
        st->alpha = sac__alloc(st->a, frames, sizeof *st->alpha);
        st->bad = sac__alloc(st->a, frames, sizeof *st->bad);
        for (int i = CALL_TASK; i < CALL_BUFFERS; i++)
            if (st->call_mem[i]) clReleaseMemObject(st->call_mem[i]), st->call_mem[i] = NULL;
        st->frames_cap = 0;
        if (!st->normal || !st->task || !st->alpha || !st->bad)
            return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for decoding %zu frames on the device", frames);
        const size_t size[CALL_BUFFERS] = {0, frames * TASK_UINTS * sizeof(cl_uint), frames * sizeof(double),
                                           frames * n3 * sizeof(double), frames * n3 * sizeof(cl_long),
                                           frames * st->plan.n * sizeof(cl_uint), frames * n3 * sizeof(double),
                                           frames * sizeof(cl_uint)};
        cl_int err = CL_SUCCESS;
        for (int i = CALL_TASK; i < CALL_BUFFERS && err == CL_SUCCESS; i++)
            st->call_mem[i] = clCreateBuffer(sac__opencl_context(st->cl), i == CALL_OUT || i == CALL_BAD ? CL_MEM_READ_WRITE : CL_MEM_READ_ONLY,
                                             size[i], NULL, &err);
        if (err == CL_SUCCESS) { /* positions no frame has built yet read back as zeros, never as stale device memory */
            const double zero = 0;
            err = clEnqueueFillBuffer(sac__opencl_queue(st->cl), st->call_mem[CALL_OUT], &zero, sizeof zero, 0, size[CALL_OUT], 0,
                                      NULL, NULL);
        }
        if (err != CL_SUCCESS) return sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for the decoder's frames", (int)err);
        st->frames_cap = frames;
    }
    return SAC_OK;
}

/* Room for refs reference frames on the device (contents not kept); the queue's lock held. */
static sac_error reserve_refs(sac_backend_pred *st, sac_message *msg, size_t refs)
{
    const size_t n3 = 3 * st->plan.n;
    if (refs > st->refs_cap) {
        if (st->call_mem[CALL_REFS]) clReleaseMemObject(st->call_mem[CALL_REFS]), st->call_mem[CALL_REFS] = NULL;
        st->refs_cap = 0;
        cl_int err;
        st->call_mem[CALL_REFS] = clCreateBuffer(sac__opencl_context(st->cl), CL_MEM_READ_ONLY, refs * n3 * sizeof(double), NULL, &err);
        if (err != CL_SUCCESS) return sac__fail(msg, SAC_ERROR_OPENCL, "clCreateBuffer failed (%d) for the reference frames", (int)err);
        st->refs_cap = refs;
    }
    return SAC_OK;
}

/* The index of frame x in list (appended where it is new; x NULL: NONE). */
static uint32_t ref_index(const double **list, size_t *len, const double *x)
{
    if (!x) return NONE;
    for (size_t i = 0; i < *len; i++)
        if (list[i] == x) return (uint32_t)i;
    list[*len] = x;
    return (uint32_t)(*len)++;
}

sac_error sac__opencl_pred_reconstruct(sac_backend_pred *st, sac_message *msg, size_t count, sac_backend_pred_frame *frames)
{
    if (count == 0) return SAC_OK;
    const size_t n = st->plan.n, n3 = 3 * n;
    const size_t most_refs = count * (3 + SAC_BACKEND_PRED_MORE);
    const double **list = sac__alloc(st->a, most_refs, sizeof *list);
    if (!list) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    size_t nrefs = 0; /* the distinct frames the call reads, each uploaded once */
    sac__opencl_lock(st->cl); /* from here on the queue is used (the reserves' fill too) */
    sac_error status = reserve_frames(st, msg, count);
    for (size_t t = 0; t < count && status == SAC_OK; t++) {
        const sac_backend_pred_frame *f = &frames[t];
        uint32_t *tp = st->task + t * TASK_UINTS;
        tp[0] = ref_index(list, &nrefs, f->a);
        tp[1] = ref_index(list, &nrefs, f->b);
        tp[2] = ref_index(list, &nrefs, f->a2);
        tp[3] = f->fit;
        tp[4] = f->nmore < SAC_BACKEND_PRED_MORE ? f->nmore : SAC_BACKEND_PRED_MORE;
        tp[5] = (uint32_t)(f->count < n ? f->count : n);
        for (unsigned j = 0; j < SAC_BACKEND_PRED_MORE; j++) tp[6 + j] = j < tp[4] ? ref_index(list, &nrefs, f->more[j]) : 0;
        st->alpha[t] = f->alpha;
        st->bad[t] = tp[5];
        frames[t].built = 0;
    }
    if (status == SAC_OK) status = reserve_refs(st, msg, nrefs);
    if (status != SAC_OK) {
        sac__opencl_unlock(st->cl);
        sac__free(st->a, list);
        return status;
    }
    cl_command_queue queue = sac__opencl_queue(st->cl);
    cl_int err = CL_SUCCESS;
    for (size_t i = 0; i < nrefs && err == CL_SUCCESS; i++)
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_REFS], CL_FALSE, i * n3 * sizeof(double), n3 * sizeof(double), list[i], 0,
                                   NULL, NULL);
    if (err == CL_SUCCESS)
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_TASK], CL_FALSE, 0, count * TASK_UINTS * sizeof(cl_uint), st->task, 0, NULL, NULL);
    if (err == CL_SUCCESS)
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_ALPHA], CL_FALSE, 0, count * sizeof(double), st->alpha, 0, NULL, NULL);
    for (size_t t = 0; t < count && err == CL_SUCCESS; t++) { /* as sac__pred_reconstruct computes them; one scratch, so blocking */
        sac__vertex_normals(n, st->plan.m, st->plan.faces, frames[t].a, st->normal);
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_NORMAL], CL_TRUE, t * n3 * sizeof(double), n3 * sizeof(double), st->normal, 0,
                                   NULL, NULL);
    }
    for (size_t t = 0; t < count && err == CL_SUCCESS; t++) {
        const size_t built = st->task[t * TASK_UINTS + 5];
        if (built == 0) continue;
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_Q], CL_FALSE, t * n3 * sizeof(cl_long), 3 * built * sizeof(cl_long), frames[t].q,
                                   0, NULL, NULL);
        if (err == CL_SUCCESS)
            err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_RABS], CL_FALSE, t * n * sizeof(cl_uint), n * sizeof(cl_uint), frames[t].rabs,
                                       0, NULL, NULL);
    }
    if (err == CL_SUCCESS)
        err = clEnqueueWriteBuffer(queue, st->call_mem[CALL_BAD], CL_FALSE, 0, count * sizeof(cl_uint), st->bad, 0, NULL, NULL);
    for (cl_uint i = 0; i < CALL_BUFFERS && err == CL_SUCCESS; i++)
        err = clSetKernelArg(st->kernel, 7 + PLAN_BUFFERS + i, sizeof(cl_mem), &st->call_mem[i]);
    size_t global = count * st->local;
    if (err == CL_SUCCESS) err = clEnqueueNDRangeKernel(queue, st->kernel, 1, NULL, &global, &st->local, 0, NULL, NULL);
    for (size_t t = 0; t < count && err == CL_SUCCESS; t++)
        err = clEnqueueReadBuffer(queue, st->call_mem[CALL_OUT], CL_FALSE, t * n3 * sizeof(double), n3 * sizeof(double), frames[t].pos, 0,
                                  NULL, NULL);
    if (err == CL_SUCCESS) err = clEnqueueReadBuffer(queue, st->call_mem[CALL_BAD], CL_TRUE, 0, count * sizeof(cl_uint), st->bad, 0, NULL, NULL);
    if (err != CL_SUCCESS) clFinish(queue); /* no transfer may still touch the caller's arrays */
    sac__opencl_unlock(st->cl);
    sac__free(st->a, list);
    if (err != CL_SUCCESS) return sac__fail(msg, SAC_ERROR_OPENCL, "running the decoder's kernel failed (%d)", (int)err);
    for (size_t t = 0; t < count; t++) {
        const size_t c = st->task[t * TASK_UINTS + 5];
        frames[t].built = st->bad[t] < c ? st->bad[t] : c;
    }
    return SAC_OK;
}

#endif /* SAC_HAVE_OPENCL */
