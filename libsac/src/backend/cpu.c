/* cpu.c - the C reference behind the backend interface (backend.h): every stage as the
 * codec's own C functions compute it. The decoder-only build has the post-filter's stage
 * only (it has neither the stage API nor the paper mode). */
#include "backend/backend.h"

#include <time.h>

#include "backend/context.h"
#include "common/alloc.h"
#include "common/pool.h"
#include "predictive/postfilter.h"

#ifndef SAC_DECODER_ONLY
#include "geometry/fields.h"
#include "geometry/gradient.h"
#include "geometry/polar.h"
#include "geometry/rotation.h"
#include "paper/basis.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The C path computes in double; rounding the result keeps "float" meaning the same output
 * precision on every backend. */
static void round_to_float(int use_double, double *x, size_t n)
{
    if (!use_double)
        for (size_t i = 0; i < n; i++) x[i] = (double)(float)x[i];
}

static sac_error cpu_gradients(sac_context *ctx, sac_message *msg, int use_double, size_t nverts, size_t ntris,
                               const uint32_t *faces, const double *src, const double *dst, double *J)
{
    (void)ctx, (void)msg, (void)nverts;
    sac__gradients(ntris, faces, src, dst, J);
    round_to_float(use_double, J, 9 * ntris);
    return SAC_OK;
}

static sac_error cpu_polar(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *J,
                           double *U, double *P)
{
    (void)ctx, (void)msg;
    size_t flipped = 0, singular = 0;
    sac__polar3_batch(count, J, U, P, &flipped, &singular);
    round_to_float(use_double, U, 9 * count);
    round_to_float(use_double, P, 9 * count);
    return SAC_OK;
}

static sac_error cpu_rotation_log(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *U,
                                  double *a)
{
    (void)ctx, (void)msg;
    sac__rotation_log_batch(count, U, a);
    round_to_float(use_double, a, 3 * count);
    return SAC_OK;
}

static sac_error cpu_rotation_exp(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *a,
                                  double *U)
{
    (void)ctx, (void)msg;
    sac__rotation_exp_batch(count, a, U);
    round_to_float(use_double, U, 9 * count);
    return SAC_OK;
}

/* ---- the paper mode: the state is the mesh itself */

struct sac_backend_paper {
    const sac_allocator *a;
    sac_backend_paper_mesh mesh;
};

static sac_error cpu_paper_create(sac_context *ctx, sac_message *msg, const sac_backend_paper_mesh *mesh, int encoder,
                                  sac_backend_paper **out)
{
    (void)encoder;
    const sac_allocator *a = ctx ? ctx->alloc : NULL;
    sac_backend_paper *st = sac__alloc(a, 1, sizeof *st);
    *out = st;
    if (!st) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    st->a = a;
    st->mesh = *mesh;
    return SAC_OK;
}

static sac_error cpu_paper_descriptors(sac_backend_paper *st, sac_message *msg, const double *prev,
                                       const double *target, int polar, double *desc, sac_backend_paper_stats *stats)
{
    (void)msg;
    const sac_backend_paper_mesh *m = &st->mesh;
    size_t flipped = 0, singular = 0;
    double t0 = now();
    stats->degenerate += sac__gradients(m->ntris, m->faces, prev, target, m->J);  /* 3a */
    double t1 = now();
    sac__fields_from_gradients(m->ntris, m->J, polar, m->fields, &flipped, &singular); /* 3b, log */
    double t2 = now();
    sac__codec_project(m->basis, m->fields, desc);                                  /* 3c */
    stats->flipped += flipped;
    stats->t_gradient += t1 - t0;
    stats->t_polar += t2 - t1;
    stats->t_project += now() - t2;
    return SAC_OK;
}

static sac_error cpu_paper_reconstruct(sac_backend_paper *st, sac_message *msg, const double *desc, double *fields)
{
    (void)msg;
    sac__codec_reconstruct(st->mesh.basis, desc, fields);
    return SAC_OK;
}

static void cpu_paper_destroy(sac_backend_paper *st)
{
    if (st) sac__free(st->a, st);
}
#endif /* SAC_DECODER_ONLY */

/* ---- the post-filter */

struct sac_backend_filter {
    const sac_allocator *a;
    struct sac_pool *pool;
    sac_backend_filter_mesh mesh;
    unsigned char *scratch; /* sac__postfilter_pass_scratch(mesh.frames) bytes per worker of pool */
};

sac_error sac__cpu_filter_create(const sac_allocator *a, sac_message *msg, struct sac_pool *pool,
                                 const sac_backend_filter_mesh *mesh, sac_backend_filter **out)
{
    sac_backend_filter *st = sac__alloc(a, 1, sizeof *st);
    *out = st;
    if (!st) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    st->a = a;
    st->pool = pool;
    st->mesh = *mesh;
    st->scratch = sac__alloc(a, sac__pool_threads(pool), sac__postfilter_pass_scratch(mesh->frames));
    if (!st->scratch) {
        sac__free(a, st);
        *out = NULL;
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    return SAC_OK;
}

static sac_error cpu_filter_create(sac_context *ctx, sac_message *msg, const sac_backend_filter_mesh *mesh,
                                   sac_backend_filter **out)
{
    return sac__cpu_filter_create(ctx ? ctx->alloc : NULL, msg, ctx ? ctx->pool : NULL, mesh, out);
}

/* Vertices per pool task: large enough that a task outweighs its hand-off, small enough that
 * the tasks spread over the threads. Each vertex is independent, so any split gives the same bits. */
#define FILTER_CHUNK 256

typedef struct estimate_job {
    const sac_backend_filter_mesh *mesh;
    const double *cur, *ncur;
    const double *const *refs, *const *nrefs;
    size_t k;
    double *est;
} estimate_job;

static void estimate_chunk(void *arg, size_t i, unsigned worker)
{
    (void)worker;
    const estimate_job *j = arg;
    const size_t v0 = i * FILTER_CHUNK, v1 = v0 + FILTER_CHUNK < j->mesh->n ? v0 + FILTER_CHUNK : j->mesh->n;
    sac__postfilter_estimate_range(j->mesh, v0, v1, j->cur, j->ncur, j->refs, j->nrefs, j->k, j->est);
}

static sac_error cpu_postfilter_estimate(sac_backend_filter *st, sac_message *msg, const double *cur,
                                         const double *ncur, const double *const *refs, const double *const *nrefs,
                                         size_t k, double *est)
{
    (void)msg;
    estimate_job job = {&st->mesh, cur, ncur, refs, nrefs, k, est};
    sac__pool_for(st->pool, (st->mesh.n + FILTER_CHUNK - 1) / FILTER_CHUNK, estimate_chunk, &job);
    return SAC_OK;
}

typedef struct pass_job {
    sac_backend_filter *st;
    const sac_backend_filter_pass *pass;
} pass_job;

static void pass_chunk(void *arg, size_t i, unsigned worker)
{
    const pass_job *j = arg;
    const size_t n = j->st->mesh.n, v0 = i * FILTER_CHUNK, v1 = v0 + FILTER_CHUNK < n ? v0 + FILTER_CHUNK : n;
    sac__postfilter_pass_range(&j->st->mesh, v0, v1, j->pass, j->st->scratch + (size_t)worker * sac__postfilter_pass_scratch(j->st->mesh.frames));
}

static void cpu_postfilter_pass(sac_backend_filter *st, const sac_backend_filter_pass *pass)
{
    pass_job job = {st, pass};
    sac__pool_for(st->pool, (st->mesh.n + FILTER_CHUNK - 1) / FILTER_CHUNK, pass_chunk, &job);
}

static void cpu_filter_destroy(sac_backend_filter *st)
{
    if (!st) return;
    sac__free(st->a, st->scratch);
    sac__free(st->a, st);
}

const sac_backend sac__backend_cpu = {
    .name = "cpu",
#ifndef SAC_DECODER_ONLY
    .gradients = cpu_gradients,
    .polar = cpu_polar,
    .rotation_log = cpu_rotation_log,
    .rotation_exp = cpu_rotation_exp,
    .paper_create = cpu_paper_create,
    .paper_descriptors = cpu_paper_descriptors,
    .paper_reconstruct = cpu_paper_reconstruct,
    .paper_destroy = cpu_paper_destroy,
#endif
    .filter_create = cpu_filter_create,
    .postfilter_estimate = cpu_postfilter_estimate,
    .postfilter_pass = cpu_postfilter_pass,
    .filter_destroy = cpu_filter_destroy,
};
