/* batch.c - inter-coded frames decoded side by side (batch.h): the frames of one level (those
 * whose references were built at lower levels) share the pool; the B-frames of a bisection
 * level and the next segment's anchor are such frames. */
#include "predictive/batch.h"
#include "predictive/state.h"

#include <string.h>

#include "backend/context.h"

typedef struct level_run {
    const sac_pred *p;
    sac_pred_task *t;
    const size_t *idx;   /* the tasks of this level */
    size_t n;
    double *normal;
} level_run;

static void build_one(void *arg, size_t i, unsigned worker)
{
    const level_run *L = arg;
    sac_pred_task *t = &L->t[L->idx[i]];
    t->built = sac__pred_reconstruct(L->p, &t->refs, &t->fr, L->normal + (size_t)worker * 3 * L->n);
}

/* Whether task t is predicted from the frame decoded at pos. */
static int uses(const sac_pred_task *t, const double *pos)
{
    const sac_pred_refs *r = &t->refs;
    if (r->a == pos || r->a2 == pos || r->b == pos) return 1;
    for (unsigned j = 0; j < r->nmore; j++)
        if (r->more[j] == pos) return 1;
    return 0;
}

#if SAC_PRED_MORE_MAX != SAC_BACKEND_PRED_MORE || MAX_RING != 16
#error "the device's frames and kernels/predict.cl hold SAC_BACKEND_PRED_MORE further references and rings of 16"
#endif

sac_error sac__pred_device_open(sac_pred_device *dev, const sac_pred *p, sac_context *ctx, sac_message *msg)
{
    memset(dev, 0, sizeof *dev);
    dev->be = ctx->be;
    if (!ctx->be->pred_create) return SAC_OK;
    const sac_backend_pred_plan plan = {p->n, p->m, p->order, p->cand_start, p->cand, p->nb_start, p->nb, p->ring_start, p->ring,
                                        p->faces, p->vscale, p->step, p->near_weight, p->dist_weight, (unsigned)p->arith};
    return ctx->be->pred_create(ctx, msg, &plan, &dev->st);
}

void sac__pred_device_close(sac_pred_device *dev)
{
    if (dev && dev->st) dev->be->pred_destroy(dev->st);
    if (dev) dev->st = NULL;
}

/* Pass 2 of the tasks idx[0..c) on the device; 0 (the device given up) where it fails. */
static int build_on_device(sac_pred_device *dev, sac_pred_task *t, const size_t *idx, size_t c)
{
    sac_backend_pred_frame fr[SAC_PRED_BATCH_MAX];
    for (size_t i = 0; i < c; i++) {
        const sac_pred_task *x = &t[idx[i]];
        sac_backend_pred_frame *f = &fr[i];
        memset(f, 0, sizeof *f);
        f->a = x->refs.a, f->b = x->refs.b, f->a2 = x->refs.a2;
        f->nmore = x->refs.nmore;
        for (unsigned j = 0; j < x->refs.nmore; j++) f->more[j] = x->refs.more[j];
        f->fit = x->refs.fit, f->alpha = x->refs.alpha;
        f->count = x->fr.count, f->q = x->fr.q, f->rabs = x->fr.rabs, f->pos = x->fr.pos;
    }
    if (dev->be->pred_reconstruct(dev->st, &dev->fallback, c, fr) != SAC_OK) {
        sac__pred_device_close(dev);
        return 0;
    }
    for (size_t i = 0; i < c; i++) t[idx[i]].built = fr[i].built;
    return 1;
}

size_t sac__pred_decode_batch(sac_pred *p, sac_pool *pool, sac_pred_device *dev, sac_pred_task *t, size_t count, size_t n,
                              double *normal)
{
    size_t ran = 0;
    unsigned levels = 0;
    while (ran < count) {
        sac_pred_task *x = &t[ran++];
        if (x->models) sac__pred_models_save(p, x->refs.b != NULL, x->models);
        sac__pred_residuals_decode(p, &x->refs, &x->payload, &x->fr);
        x->level = 0;
        x->built = 0;
        for (size_t j = 0; j + 1 < ran; j++)
            if (uses(x, t[j].fr.pos) && t[j].level + 1 > x->level) x->level = t[j].level + 1;
        if (x->level + 1 > levels) levels = x->level + 1;
        if (x->fr.err != SAC_OK || x->fr.rc != SAC_OK || sac__reader_left(&x->payload) != 0) break;
    }
    size_t idx[SAC_PRED_BATCH_MAX];
    for (unsigned l = 0; l < levels; l++) {
        level_run L = {p, t, idx, n, normal};
        size_t c = 0;
        for (size_t i = 0; i < ran && c < SAC_PRED_BATCH_MAX; i++)
            if (t[i].level == l) idx[c++] = i;
        if (!(dev && dev->st && build_on_device(dev, t, idx, c))) sac__pool_for(pool, c, build_one, &L);
    }
    return ran;
}

size_t sac__pred_bytes(size_t n, size_t m)
{
    return sizeof(sac_pred) + 12 * m + n * (24 + 24 + 4 + 3 + 4 * 4 + 4 * (MAX_CAND + MAX_NB + MAX_RING) + 8) + 64;
}
