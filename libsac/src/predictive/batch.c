/* batch.c - inter-coded frames decoded side by side (batch.h): the frames of one level (those
 * whose references were built at lower levels) share the pool; the B-frames of a bisection
 * level and the next segment's anchor are such frames. */
#include "predictive/batch.h"
#include "predictive/state.h"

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

size_t sac__pred_decode_batch(sac_pred *p, sac_pool *pool, sac_pred_task *t, size_t count, size_t n, double *normal)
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
        sac__pool_for(pool, c, build_one, &L);
    }
    return ran;
}

size_t sac__pred_bytes(size_t n, size_t m)
{
    return sizeof(sac_pred) + 12 * m + n * (24 + 24 + 4 + 3 + 4 * 4 + 4 * (MAX_CAND + MAX_NB + MAX_RING) + 8) + 64;
}
