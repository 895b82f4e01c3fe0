/* backend.h - the one interface between the codec and its compute backends: a table of stage
 * functions. A context chooses its table once, when it is created (sac__backend_cpu, or
 * sac__backend_opencl when it opened a device), and the codec calls the stages through
 * ctx->be without asking which backend runs them.
 *
 * Every table computes what the C reference (backend/cpu.c) computes: where a stage is part
 * of a bitstream's arithmetic (the paper mode's descriptor -> field reconstruction, the
 * predictive mode's post-filter estimate and its decoder's pass 2) an OpenCL stage runs in
 * double with the C path's operation order, or the C reference runs it (a device without
 * cl_khr_fp64; the context's backend string then says so). Encoder-only stages (the paper
 * mode's descriptors, the public stage API in float) may differ at rounding level.
 *
 * Per-session state (sac_backend_paper, sac_backend_filter, sac_backend_pred) is opaque: created by the table's
 * *_create with the context, used by one thread at a time, destroyed before the context. */
#ifndef SAC_BACKEND_BACKEND_H
#define SAC_BACKEND_BACKEND_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"

struct sac_codec_basis;
struct sac_pool;

/* The paper mode's mesh, for a session's per-frame stages. All pointers are the session's and
 * outlive the state: basis (its C operators; PmT / Rt of sac__codec_basis_operators are
 * uploaded by a device at create), faces (ntris x 3), and the scratch J (ntris x 9) and
 * fields (9 x ntris) that the C stages may overwrite at any call. */
typedef struct sac_backend_paper_mesh {
    size_t nverts, ntris, l;
    const uint32_t *faces;
    const struct sac_codec_basis *basis;
    double *J, *fields;
} sac_backend_paper_mesh;

/* What the encoder's steps 3a-3c of one frame add to the session's statistics. */
typedef struct sac_backend_paper_stats {
    size_t degenerate, flipped;
    double t_gradient, t_polar, t_project; /* seconds */
} sac_backend_paper_stats;

/* The post-filter's mesh: each vertex's 1-ring as CSR (vertex v's neighbours are
 * ring[start[v] .. start[v + 1]), ascending, at most SAC_POSTFILTER_RING each). The arrays
 * are the post-filter's and outlive the state. */
typedef struct sac_backend_filter_mesh {
    size_t n;
    const uint32_t *start, *ring;
    size_t frames; /* the most frames of a segment (its gop + 1), for a whole pass's scratch */
} sac_backend_filter_mesh;

/* One pass of the post-filter over a segment (predictive/postfilter.c): targets t = 1 .. len
 * (the segment's frame a + t), each from the nw[t - 1] frames src[win[t - 1][j]] of its
 * window; kappa[t - 1] its strength (0: dst[t - 1] = src[t] as it is). estimates (the
 * encoder's pass, which chooses the strengths from them): dst[t - 1] receives the estimate
 * itself, unblended, where kappa[t - 1] is not 0. */
typedef struct sac_backend_filter_pass {
    size_t len;
    const double *const *src, *const *nsrc; /* len + 1 frames (n x 3) and their normals */
    const unsigned *kappa;
    const size_t *nw;
    const uint8_t (*win)[6];
    double *const *dst; /* len outputs, none of them a src */
    int estimates;
} sac_backend_filter_pass;

/* The predictive mode's decoding plan (predictive/plan.c), for its pass 2 on a device: the
 * coding order, the CSR lists by order position (predictor faces, decoded neighbours, decoded
 * 2-ring; every vertex they name comes earlier in the order), the faces, and each vertex's
 * step scale (NULL: 1). The arrays are the plan's and outlive the state. */
typedef struct sac_backend_pred_plan {
    size_t n, m;
    const uint32_t *order, *cand_start, *cand, *nb_start, *nb, *ring_start, *ring, *faces;
    const double *vscale;
    double step, near_weight;
    int dist_weight;
    unsigned arith; /* sac_fit_arith */
} sac_backend_pred_plan;

/* The most further references of one frame (SAC_PRED_MORE_MAX). */
#define SAC_BACKEND_PRED_MORE 16
/* One frame's pass 2 (predictive/predictive.h, sac__pred_reconstruct): its references (n x 3
 * each; b, a2 NULL where absent), fit, further references, alpha, and pass 1's arrays: q (by
 * order position) and rabs for its first count vertices; out: pos (n x 3) and built. */
typedef struct sac_backend_pred_frame {
    const double *a, *b, *a2, *more[SAC_BACKEND_PRED_MORE];
    unsigned nmore, fit;
    double alpha;
    size_t count;
    const int64_t *q;
    const uint32_t *rabs;
    double *pos;
    size_t built;
} sac_backend_pred_frame;

typedef struct sac_backend_paper sac_backend_paper;
typedef struct sac_backend_filter sac_backend_filter;
typedef struct sac_backend_pred sac_backend_pred;

typedef struct sac_backend {
    const char *name; /* "cpu" or "opencl" */

    /* ---- the public stage API (backend/stages.c has checked the arguments): as
     * sac__gradients, sac__polar3_batch, sac__rotation_log_batch and sac__rotation_exp_batch,
     * in double (use_double) or rounded to float. ctx: the context (its device, allocator). */
    sac_error (*gradients)(sac_context *ctx, sac_message *msg, int use_double, size_t nverts, size_t ntris,
                           const uint32_t *faces, const double *src, const double *dst, double *J);
    sac_error (*polar)(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *J, double *U,
                       double *P);
    sac_error (*rotation_log)(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *U,
                              double *a);
    sac_error (*rotation_exp)(sac_context *ctx, sac_message *msg, int use_double, size_t count, const double *a,
                              double *U);

    /* ---- the paper mode (paper/session.c, paper/pframe.c). encoder: the state also runs
     * paper_descriptors (a decoder's never does). */
    sac_error (*paper_create)(sac_context *ctx, sac_message *msg, const sac_backend_paper_mesh *mesh, int encoder,
                              sac_backend_paper **out);
    /* Steps 3a-3c: desc (9 x l) from the frames prev and target (nverts x 3); polar 0 is the
     * raw-J ablation. Adds to *stats. */
    sac_error (*paper_descriptors)(sac_backend_paper *st, sac_message *msg, const double *prev, const double *target,
                                   int polar, double *desc, sac_backend_paper_stats *stats);
    /* Step 3e's reconstruction: fields (9 x ntris) from desc (9 x l), bit-identical on every
     * table (part of the closed loop). */
    sac_error (*paper_reconstruct)(sac_backend_paper *st, sac_message *msg, const double *desc, double *fields);
    void (*paper_destroy)(sac_backend_paper *st);

    /* ---- the predictive mode's post-filter (predictive/postfilter.c) */
    sac_error (*filter_create)(sac_context *ctx, sac_message *msg, const sac_backend_filter_mesh *mesh,
                               sac_backend_filter **out);
    /* est (n x 3) = sac__postfilter_estimate_range over all n vertices, bit-identical on every
     * table: frame cur (its normals ncur) from the k <= SAC_POSTFILTER_WINDOW frames refs
     * (normals nrefs), all n x 3. */
    sac_error (*postfilter_estimate)(sac_backend_filter *st, sac_message *msg, const double *cur, const double *ncur,
                                     const double *const *refs, const double *const *nrefs, size_t k, double *est);
    /* Optional (NULL: postfilter.c runs postfilter_estimate per target): a whole pass, the
     * same bits as postfilter_estimate per target (followed by the strength's blend unless
     * pass->estimates). */
    void (*postfilter_pass)(sac_backend_filter *st, const sac_backend_filter_pass *pass);
    void (*filter_destroy)(sac_backend_filter *st);

    /* ---- the predictive mode's decoder, pass 2 (predictive/batch.c). Optional: NULL on the
     * C table, whose pass 2 is sac__pred_reconstruct on the context's pool. create refuses
     * (SAC_ERROR_UNSUPPORTED) a device that cannot compute it bit-identically. */
    sac_error (*pred_create)(sac_context *ctx, sac_message *msg, const sac_backend_pred_plan *plan, sac_backend_pred **out);
    /* Pass 2 of frames[0 .. count), none predicted from another: each one's pos and built
     * as sac__pred_reconstruct gives them (pos past built: unspecified, as there). */
    sac_error (*pred_reconstruct)(sac_backend_pred *st, sac_message *msg, size_t count, sac_backend_pred_frame *frames);
    void (*pred_destroy)(sac_backend_pred *st);
} sac_backend;

/* The C reference; a NULL ctx is allowed in its *_create (no pool: loops run inline). Its
 * post-filter estimate runs on the context's thread pool (ctx->pool). */
extern const sac_backend sac__backend_cpu;
#ifdef SAC_HAVE_OPENCL
/* The OpenCL table (backend/opencl_backend.c): ctx->cl must be open. */
extern const sac_backend sac__backend_opencl;
#endif

/* The C reference's post-filter state with the threads of pool (may be NULL: inline). */
sac_error sac__cpu_filter_create(const sac_allocator *a, sac_message *msg, struct sac_pool *pool,
                                 const sac_backend_filter_mesh *mesh, sac_backend_filter **out);

#endif
