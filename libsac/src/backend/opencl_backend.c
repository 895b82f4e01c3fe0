/* opencl_backend.c - the OpenCL table of the backend interface (backend.h): the stage
 * launchers of opencl.c and opencl_stages.c, and the C reference (backend/cpu.c) for what
 * stays on the host or what the device cannot compute bit-identically (no cl_khr_fp64). */
#include "backend/backend.h"

#ifdef SAC_HAVE_OPENCL

#include <time.h>

#include "backend/context.h"
#include "backend/opencl_stages.h"
#include "common/alloc.h"
#include "geometry/gradient.h"
#include "paper/basis.h"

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

/* ---- the post-filter: the C reference */

static sac_error cl_filter_create(sac_context *ctx, sac_message *msg, const sac_backend_filter_mesh *mesh,
                                  sac_backend_filter **out)
{
    return sac__backend_cpu.filter_create(ctx, msg, mesh, out);
}

static sac_error cl_postfilter_estimate(sac_backend_filter *st, sac_message *msg, const double *cur,
                                        const double *ncur, const double *const *refs, const double *const *nrefs,
                                        size_t k, double *est)
{
    return sac__backend_cpu.postfilter_estimate(st, msg, cur, ncur, refs, nrefs, k, est);
}

static void cl_filter_destroy(sac_backend_filter *st) { sac__backend_cpu.filter_destroy(st); }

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
};

#endif /* SAC_HAVE_OPENCL */
