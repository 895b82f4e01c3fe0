/* encode_frames.c - the frames of one pass after frame 0 (encode_frames.h). Each inter-coded
 * frame is coded in two phases (encode_frame.h). Phase 1, the prediction and quantization,
 * runs on the context's pool for every candidate of a frame at once (with its fits chosen:
 * each fit, with and without the mix) and, ahead of the frame being coded, for frames whose
 * references are final: with the fits reused, a frame is final once quantized, so the
 * B-frames of a bisection level and the anchor chain run side by side. Phase 2, the range
 * coding, which carries the models from frame to frame, the choice of the smallest
 * candidate, the post-filter's section and the progress callback, runs on the caller's
 * thread in coding order. Phase 1 reads only final frames and writes only its own arrays,
 * so the stream does not depend on the pool's size or on the order its tasks run in. */
#include "predictive/encode_frames.h"

#include <stdint.h>
#include <string.h>

#include "codec/format.h"
#include "common/alloc.h"
#include "common/pool.h"
#include "predictive/encode_frame.h"
#include "predictive/speed.h"
#include "predictive/state.h"

/* The most candidates of one frame: every fit of both families, with and without its mix. */
#define MAX_TRIALS SAC_FIT_CANDIDATES_MAX
/* How far ahead of the frame being coded (in coding order) phase 1 may run: past the next
 * segment's frames. */
#define LOOKAHEAD (2 * (size_t)SAC_GOP_MAX + 2)
/* The phase-1 tasks frames ahead of the one being coded may hold, per thread of the pool
 * beyond the caller's (none on one thread: nothing is computed early), and at most: each
 * holds about 55 bytes per vertex. */
#define AHEAD_PER_THREAD 16
#define AHEAD_MAX 56
/* frame_state's slot indices are bytes */
typedef char sac__slot_index_fits[MAX_TRIALS + AHEAD_MAX <= 255 ? 1 : -1];

/* One phase-1 task: a frame's candidate, on a view of the pass's predictor. */
typedef struct slot {
    sac_pred view;      /* a copy of the predictor, its frame arrays these */
    double *cur;        /* n x 3: the candidate's own decoded frame */
    uint32_t *own_rabs; /* n */
    int8_t *qs;         /* n x 3 */
    int64_t *q;         /* n x 3, by order position */
    double *out;        /* where phase 1 writes the frame: cur, or its place in recon */
    uint32_t *rabs;     /* own_rabs, or the frame's in the pass's rabs */
    sac_pred_refs refs; /* the candidate's (its fit and mix) */
    const double *target;
    double dz;
    sac_error err;
    sac_message msg;
    int used;
} slot;

/* An entry of the plan: waiting, queued for phase 1 (this round), quantized, coded. */
enum { F_WAIT = 0, F_QUEUED, F_QUANTIZED, F_DONE };

typedef struct frame_state {
    uint8_t state;
    uint8_t inplace; /* one candidate, written into recon and rabs: final once quantized */
    uint8_t nslots;
    uint8_t slot[MAX_TRIALS];
} frame_state;

typedef struct frames_run {
    pass_state *ps;
    slot *slots;
    unsigned nslot, held, ahead; /* slots, those in use, the most frames ahead may hold */
    unsigned *tasks;             /* this round's slots */
    size_t ntasks;
    frame_state *fs;             /* t, by plan position */
    double *normal;              /* threads x n x 3: each worker's reference normals */
    void *models_before, *models_best;
    sac_writer best_w, try_w;    /* phase 2's candidates' residual blocks */
} frames_run;

static void quantize_task(void *arg, size_t i, unsigned worker)
{
    frames_run *R = arg;
    slot *s = &R->slots[R->tasks[i]];
    const size_t n = R->ps->j->n;
    s->view = *R->ps->p;
    s->view.cur = s->out;
    s->view.rabs = s->rabs;
    s->view.qs = s->qs;
    s->view.normal = R->normal + (size_t)worker * 3 * n;
    s->err = sac__pred_inter_quantize(&s->view, &s->msg, &s->refs, s->target, s->dz, s->q);
}

/* Entry e's references (as a decoder forms them) into r, the frames they are into frames;
 * returns how many frames. */
static size_t entry_refs(const pass_state *ps, const sac_gop_entry *e, sac_pred_refs *r,
                         uint32_t frames[SAC_PRED_MORE_MAX + 3])
{
    const pass_job *j = ps->j;
    const size_t n = j->n;
    double *recon = j->recon;
    const unsigned period = ps->o->iframe_period;
    if (e->kind == SAC_GOP_INTRA) { /* from frame 0, which a decoder always holds */
        *r = (sac_pred_refs){.a = recon, .fresh = 1};
        frames[0] = 0;
        return 1;
    }
    *r = (sac_pred_refs){.a = recon + (size_t)e->ref_a * 3 * n,
                         .rabs_a = sac__gop_is_intra(period, e->ref_a) ? NULL : ps->rabs + (size_t)e->ref_a * n,
                         .a2 = e->ref_a2 == SAC_GOP_NONE ? NULL : recon + (size_t)e->ref_a2 * 3 * n,
                         .b = e->kind == SAC_GOP_B ? recon + (size_t)e->ref_b * 3 * n : NULL,
                         .alpha = e->kind == SAC_GOP_B ? (double)(e->frame - e->ref_a) / (double)(e->ref_b - e->ref_a) : 0.0,
                         .fresh = sac__gop_fresh_models(e, period)};
    uint32_t more[SAC_PRED_MORE_MAX];
    r->nmore = (unsigned)sac__gop_more_refs(ps->plan, ps->plan_pos, e, ps->g.more, more);
    size_t c = 0;
    frames[c++] = e->ref_a;
    if (e->ref_a2 != SAC_GOP_NONE) frames[c++] = e->ref_a2;
    if (e->kind == SAC_GOP_B) frames[c++] = e->ref_b;
    for (unsigned k = 0; k < r->nmore; k++) r->more[k] = recon + (size_t)more[k] * 3 * n, frames[c++] = more[k];
    return c;
}

/* Whether frame f's decoded positions (and residual sizes) are final. */
static int frame_final(const frames_run *R, uint32_t f)
{
    const frame_state *F = &R->fs[R->ps->plan_pos[f]];
    return F->state == F_DONE || (F->state == F_QUANTIZED && F->inplace);
}

uint64_t sac__candidate_cost(size_t size, int mixes)
{
    const uint64_t x = (uint64_t)size * 100;
    return mixes ? x + (uint64_t)size * SAC_PRED_MIX_HANDICAP : x;
}

unsigned sac__fit_candidates(int choose, unsigned choices, unsigned families, unsigned nmore, uint8_t recorded,
                             uint8_t out[SAC_FIT_CANDIDATES_MAX])
{
    const unsigned f = recorded & 0x0F, mix = nmore ? recorded & SAC_PRED_FIT_MIX : 0;
    const unsigned base = f >= SAC_PRED_FIT_IDENTITY ? SAC_PRED_FIT_IDENTITY : 0, k = f - base; /* its family, its fit there */
    const unsigned own = base ? SAC_FAMILY_IDENTITY : SAC_FAMILY_ROTATION, other = own ^ (SAC_FAMILY_ROTATION | SAC_FAMILY_IDENTITY);
    unsigned c = 0;
    if (choose == SAC_CHOOSE_NEAR && k < choices && (families & own) && f < 2 * SAC_PRED_FITS) {
        out[c++] = (uint8_t)(f | mix);
        if (nmore) out[c++] = (uint8_t)(f | (mix ^ SAC_PRED_FIT_MIX));
        if (k > 0) out[c++] = (uint8_t)((f - 1) | mix);
        if (k + 1 < choices) out[c++] = (uint8_t)((f + 1) | mix);
        if (families & other) out[c++] = (uint8_t)((f ^ SAC_PRED_FIT_IDENTITY) | mix);
        return c;
    }
    for (int m = nmore ? 1 : 0; m >= 0; m--)
        for (unsigned fam = 0; fam < 2; fam++)
            /* the identity's mixes: left to the NEAR passes, which reach them from its fits and the mixed rotation's */
            if ((families & (1u << fam)) && !(m && fam))
                for (unsigned j = 0; j < choices; j++) out[c++] = (uint8_t)((fam * SAC_PRED_FIT_IDENTITY + j) | (m ? SAC_PRED_FIT_MIX : 0));
    return c;
}

/* Queues plan entry i's phase 1 if its references are final and, for an entry ahead of the
 * cursor, the slots allow. The candidates: with the fits chosen, sac__fit_candidates;
 * else the frame's recorded fit (j->fits, reset where it does not apply). */
static void queue_entry(frames_run *R, size_t i, size_t cursor)
{
    pass_state *ps = R->ps;
    pass_job *j = ps->j;
    const size_t n = j->n;
    const sac_gop_entry *e = &ps->plan[i];
    sac_pred_refs r;
    uint32_t frames[SAC_PRED_MORE_MAX + 3];
    const size_t nf = entry_refs(ps, e, &r, frames);
    for (size_t k = 0; k < nf; k++)
        if (!frame_final(R, frames[k])) return;
    const unsigned nmore = r.nmore;
    uint8_t *fit = j->fits + e->frame, cand[SAC_FIT_CANDIDATES_MAX];
    const unsigned families = sac__speed_fit_families(ps->o);
    const unsigned count = ps->choose ? sac__fit_candidates(ps->choose, ps->o->fits, families, nmore, *fit, cand) : 1;
    const int multi = count > 1;
    const unsigned at_cursor = R->fs[cursor].nslots;
    if (i != cursor && R->held - at_cursor + count > R->ahead) return;
    if (!multi) {
        const unsigned f = *fit & 0x0F, fam = f >= SAC_PRED_FIT_IDENTITY ? SAC_FAMILY_IDENTITY : SAC_FAMILY_ROTATION;
        if (ps->choose) *fit = cand[0];
        else if (f % SAC_PRED_FIT_IDENTITY >= ps->o->fits || f >= 2 * SAC_PRED_FIT_IDENTITY || !(families & fam)) /* the first fit allowed */
            *fit = families & SAC_FAMILY_ROTATION ? (uint8_t)(nmore ? SAC_PRED_FIT_MIX : 0) : (uint8_t)SAC_PRED_FIT_IDENTITY;
        if (!nmore) *fit &= 0x0F;
    }
    frame_state *F = &R->fs[i];
    F->inplace = !multi && e->kind != SAC_GOP_INTRA;
    F->nslots = 0;
    const double *target = j->frames + (size_t)e->frame * 3 * n;
    const double dz = e->kind != SAC_GOP_B ? 1.0
                      : sac__gop_is_leaf(e) ? j->tu->leaf_dead_zone_scale
                                            : j->tu->b_dead_zone_scale;
    unsigned next = 0;
    for (unsigned c = 0; c < count; c++) {
        while (R->slots[next].used) next++; /* free slots exist: see sac__pass_frames */
        slot *s = &R->slots[next];
        s->used = 1;
        s->refs = r;
        if (multi) {
            s->refs.fit = cand[c] & 0x0F;
            s->refs.nmore = cand[c] & SAC_PRED_FIT_MIX ? nmore : 0;
        } else {
            s->refs.fit = *fit & 0x0F;
            s->refs.nmore = *fit & SAC_PRED_FIT_MIX ? nmore : 0;
        }
        s->out = F->inplace ? j->recon + (size_t)e->frame * 3 * n : s->cur;
        s->rabs = F->inplace ? ps->rabs + (size_t)e->frame * n : s->own_rabs;
        s->target = target;
        s->dz = e->kind == SAC_GOP_INTRA ? 1.0 : dz;
        s->err = SAC_OK;
        F->slot[F->nslots++] = (uint8_t)next;
        R->tasks[R->ntasks++] = next;
    }
    R->held += count;
    F->state = F_QUEUED;
}

/* A failed candidate's error, its message into msg. */
static sac_error take(sac_message *msg, const slot *s)
{
    if (msg) memcpy(msg->text, s->msg.text, sizeof msg->text);
    return s->err;
}

/* Phase 2 of plan entry i: its fit byte and residual block into w (with several candidates,
 * the cheapest by sac__candidate_cost, the first of equals; one that cannot code the frame,
 * SAC_ERROR_NUMERICAL, is no candidate unless it is the first), its decoded frame into out
 * and residual sizes into rabs, p's models as after it. */
static sac_error finish_inter(frames_run *R, size_t i, sac_writer *w, double *out, uint32_t *rabs)
{
    pass_state *ps = R->ps;
    pass_job *j = ps->j;
    const size_t n = j->n;
    const frame_state *F = &R->fs[i];
    uint8_t *fit = j->fits + ps->plan[i].frame;
    if (F->nslots == 1) {
        const slot *s = &R->slots[F->slot[0]];
        if (s->err != SAC_OK) return take(j->msg, s);
        sac__put_u8(w, *fit);
        sac_error err = sac__pred_inter_code(ps->p, j->msg, &s->refs, s->rabs, s->qs, s->q, w);
        if (err == SAC_OK && s->out != out) {
            memcpy(out, s->out, 3 * n * sizeof(double));
            memcpy(rabs, s->rabs, n * sizeof(uint32_t));
        }
        return err;
    }
    const int bframe = R->slots[F->slot[0]].refs.b != NULL;
    sac__pred_models_save(ps->p, bframe, R->models_before);
    uint64_t best_cost = UINT64_MAX;
    const slot *best = NULL;
    sac_error err = SAC_OK;
    for (unsigned c = 0; c < F->nslots && err == SAC_OK; c++) {
        const slot *s = &R->slots[F->slot[c]];
        if (s->err == SAC_ERROR_NUMERICAL && c > 0) continue;
        if (s->err != SAC_OK) {
            err = take(j->msg, s);
            break;
        }
        R->try_w.size = 0;
        sac__pred_models_load(ps->p, bframe, R->models_before);
        err = sac__pred_inter_code(ps->p, j->msg, &s->refs, s->rabs, s->qs, s->q, &R->try_w);
        const uint64_t cost = sac__candidate_cost(R->try_w.size, s->refs.nmore != 0);
        if (err == SAC_OK && cost < best_cost) {
            const sac_writer swap = R->best_w;
            R->best_w = R->try_w;
            R->try_w = swap;
            best_cost = cost;
            best = s;
            sac__pred_models_save(ps->p, bframe, R->models_best);
        }
    }
    if (err != SAC_OK) return err;
    *fit = (uint8_t)(best->refs.fit | (best->refs.nmore ? SAC_PRED_FIT_MIX : 0));
    sac__put_u8(w, *fit);
    sac__put_bytes(w, R->best_w.data, R->best_w.size);
    memcpy(out, best->out, 3 * n * sizeof(double));
    memcpy(rabs, best->rabs, n * sizeof(uint32_t));
    sac__pred_models_load(ps->p, bframe, R->models_best);
    return SAC_OK;
}

/* A random-access frame f (plan entry i): coded on its own, or predicted from frame 0,
 * whichever is smaller. */
static sac_error code_random_access(frames_run *R, size_t i, pass_result *res)
{
    pass_state *ps = R->ps;
    pass_job *j = ps->j;
    const sac_allocator *a = j->a;
    const size_t n = j->n, f = ps->plan[i].frame;
    double *out = j->recon + f * 3 * n;
    sac_writer wi, wr;
    sac__writer_init(&wi, a);
    sac__writer_init(&wr, a);
    sac__put_u32(&wi, (uint32_t)f);
    sac__put_u32(&wr, (uint32_t)f);
    sac_error err = sac__pred_intra_encode(a, j->msg, n, j->m, j->faces, ps->g.origin, ps->intra_step, j->frames + f * 3 * n,
                                           SAC_PRED_CONN_NONE, NULL, NULL, &wi, out);
    if (err == SAC_OK) err = finish_inter(R, i, &wr, ps->alt, ps->rabs + f * n);
    if (err == SAC_OK && (sac__writer_error(&wi) != SAC_OK || sac__writer_error(&wr) != SAC_OK))
        err = sac__fail(j->msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) {
        const int from0 = wr.size < wi.size;
        if (from0) memcpy(out, ps->alt, 3 * n * sizeof(double));
        const size_t sec = sac__section_begin(&ps->w, from0 ? SAC_SECTION_RFRAME : SAC_SECTION_IFRAME);
        sac__put_bytes(&ps->w, from0 ? wr.data : wi.data, from0 ? wr.size : wi.size);
        sac__section_end(&ps->w, sec);
        res->bytes_iframes += ps->w.size - sec;
    }
    memset(ps->rabs + f * n, 0, n * sizeof *ps->rabs);
    sac__writer_free(&wi);
    sac__writer_free(&wr);
    return err;
}

/* Segment (a, b]'s FILTER section (postfilter.h). recon holds the segment's
 * unfiltered frames; their outputs (the strengths chosen against the input) go to seg (b - a
 * frames): then the B-frames, which no later frame refers to, are filtered in recon, and
 * anchor b, which later frames refer to unfiltered, into anchor_out. */
static void filter_segment(sac_postfilter *pf, sac_writer *w, unsigned passes, size_t a, size_t b, int b_intra, size_t n,
                           const double *frames, double *recon, double *seg, double *anchor_out)
{
    const size_t n3 = 3 * n, len = b - a;
    const double *in[SAC_GOP_MAX + 1], *target[SAC_GOP_MAX];
    double *out[SAC_GOP_MAX];
    uint8_t kappa[SAC_POSTFILTER_PASSES_MAX * SAC_GOP_MAX];
    for (size_t i = 0; i <= len; i++) in[i] = recon + (a + i) * n3;
    for (size_t i = 0; i < len; i++) target[i] = frames + (a + 1 + i) * n3, out[i] = seg + i * n3;
    sac__postfilter_segment(pf, a, b, b_intra, passes, in, target, kappa, out);
    const size_t sec = sac__section_begin(w, SAC_SECTION_FILTER);
    sac__put_u32(w, (uint32_t)b);
    sac__put_bytes(w, kappa, passes * len);
    sac__section_end(w, sec);
    for (size_t f = a + 1; f < b; f++) memcpy(recon + f * n3, seg + (f - a - 1) * n3, n3 * sizeof(double));
    memcpy(anchor_out, seg + (len - 1) * n3, n3 * sizeof(double));
}

/* Phase 2 of plan entry i, then its segment's FILTER section if it is the segment's last
 * frame, then the progress callback. */
static sac_error code_entry(frames_run *R, size_t i, pass_result *res)
{
    pass_state *ps = R->ps;
    pass_job *j = ps->j;
    const sac_encode_options *o = ps->o;
    const size_t n = j->n, t = j->t;
    const sac_gop_entry *e = &ps->plan[i];
    sac_error err;
    if (e->kind == SAC_GOP_INTRA) {
        err = code_random_access(R, i, res);
    } else {
        const size_t sec = sac__section_begin(&ps->w, e->kind == SAC_GOP_B ? SAC_SECTION_BFRAME : SAC_SECTION_PFRAME);
        sac__put_u32(&ps->w, e->frame);
        err = finish_inter(R, i, &ps->w, j->recon + (size_t)e->frame * 3 * n, ps->rabs + (size_t)e->frame * n);
        sac__section_end(&ps->w, sec);
        res->bytes_pframes += ps->w.size - sec;
    }
    if (err == SAC_OK && ps->pf && (i + 1 == t || ps->plan[i + 1].seg_b != e->seg_b)) {
        const size_t before = ps->w.size;
        filter_segment(ps->pf, &ps->w, ps->g.filter, e->seg_a, e->seg_b, sac__gop_is_intra(o->iframe_period, e->seg_b), n,
                       j->frames, j->recon, ps->fseg, ps->fanchor + ps->anchors_done++ * 3 * n);
        res->bytes_pframes += ps->w.size - before;
    }
    if (err == SAC_OK && o->progress && o->progress(o->progress_user, i + 1, t) != 0)
        err = sac__fail(j->msg, SAC_ERROR_CANCELLED, "sac_encode: cancelled by the progress callback at frame %zu",
                        (size_t)e->frame);
    return err;
}

static void run_free(frames_run *R)
{
    const sac_allocator *a = R->ps->j->a;
    for (unsigned s = 0; R->slots && s < R->nslot; s++) {
        sac__free(a, R->slots[s].cur);
        sac__free(a, R->slots[s].own_rabs);
        sac__free(a, R->slots[s].qs);
        sac__free(a, R->slots[s].q);
    }
    sac__free(a, R->slots);
    sac__free(a, R->tasks);
    sac__free(a, R->fs);
    sac__free(a, R->normal);
    sac__free(a, R->models_before);
    sac__free(a, R->models_best);
    sac__writer_free(&R->best_w);
    sac__writer_free(&R->try_w);
}

static sac_error run_alloc(frames_run *R)
{
    pass_job *j = R->ps->j;
    const sac_allocator *a = j->a;
    const size_t n = j->n;
    const unsigned threads = sac__pool_threads(j->pool);
    R->ahead = threads > 1 ? AHEAD_PER_THREAD * (threads - 1) : 0;
    if (R->ahead > AHEAD_MAX) R->ahead = AHEAD_MAX;
    /* the entry at the cursor always finds its slots: the others hold at most ahead */
    R->nslot = MAX_TRIALS + R->ahead;
    R->slots = sac__calloc(a, R->nslot, sizeof *R->slots);
    R->tasks = sac__alloc(a, R->nslot, sizeof *R->tasks);
    R->fs = sac__calloc(a, j->t, sizeof *R->fs);
    R->normal = sac__alloc(a, (size_t)threads * 3 * n, sizeof(double));
    R->models_before = sac__alloc(a, 1, sac__pred_models_bytes());
    R->models_best = sac__alloc(a, 1, sac__pred_models_bytes());
    sac__writer_init(&R->best_w, a);
    sac__writer_init(&R->try_w, a);
    if (!R->slots || !R->tasks || !R->fs || !R->normal || !R->models_before || !R->models_best)
        return sac__fail(j->msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    for (unsigned s = 0; s < R->nslot; s++) {
        slot *x = &R->slots[s];
        x->cur = sac__alloc(a, 3 * n, sizeof *x->cur);
        x->own_rabs = sac__alloc(a, n, sizeof *x->own_rabs);
        x->qs = sac__alloc(a, 3 * n, sizeof *x->qs);
        x->q = sac__alloc(a, 3 * n, sizeof *x->q);
        if (!x->cur || !x->own_rabs || !x->qs || !x->q) return sac__fail(j->msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    return SAC_OK;
}

sac_error sac__pass_frames(pass_state *ps, pass_result *res)
{
    pass_job *j = ps->j;
    const size_t n = j->n, t = j->t;
    frames_run R;
    memset(&R, 0, sizeof R);
    R.ps = ps;
    sac_error err = t > 1 ? run_alloc(&R) : SAC_OK;
    if (t > 1 && err == SAC_OK) R.fs[0].state = F_DONE;
    for (size_t cursor = 1; cursor < t && err == SAC_OK;) {
        R.ntasks = 0;
        for (size_t i = cursor; i < t && i < cursor + LOOKAHEAD; i++)
            if (R.fs[i].state == F_WAIT) queue_entry(&R, i, cursor);
        if (R.fs[cursor].state == F_WAIT) { /* its references come before it in coding order */
            err = sac__fail(j->msg, SAC_ERROR_INTERNAL, "encoder: frame %u has no final references", ps->plan[cursor].frame);
            break;
        }
        sac__pool_for(j->pool, R.ntasks, quantize_task, &R);
        for (size_t i = cursor; i < t && i < cursor + LOOKAHEAD; i++)
            if (R.fs[i].state == F_QUEUED) R.fs[i].state = F_QUANTIZED;
        while (cursor < t && err == SAC_OK && R.fs[cursor].state == F_QUANTIZED) {
            err = code_entry(&R, cursor, res);
            frame_state *F = &R.fs[cursor];
            for (unsigned s = 0; s < F->nslots; s++) R.slots[F->slot[s]].used = 0;
            R.held -= F->nslots;
            F->nslots = 0;
            F->state = F_DONE;
            cursor++;
        }
    }
    for (size_t i = 1, k = 0; err == SAC_OK && ps->pf && i < t; i++)
        if (ps->plan[i].kind != SAC_GOP_B)
            memcpy(j->recon + (size_t)ps->plan[i].frame * 3 * n, ps->fanchor + k++ * 3 * n, 3 * n * sizeof(double));
    if (t > 1) run_free(&R);
    return err;
}
