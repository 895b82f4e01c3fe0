/* encode_pass.c - one pass of the predictive encoder at a fixed step (encode_pass.h): the
 * header and GRID, frame 0, then every frame in coding order (predictive/gop.h), each
 * inter-coded frame with the local fit (and mix) that codes it smallest, each segment's
 * post-filter strengths after it. */
#include "predictive/encode_pass.h"

#include <math.h>
#include <string.h>

#include "codec/format.h"
#include "common/alloc.h"
#include "paper/session.h"
#include "predictive/gop.h"
#include "predictive/grid.h"
#include "predictive/postfilter.h"
#include "predictive/predictive.h"
#include "predictive/speed.h"

/* gop 0: the encoder chooses the group size by the step (mean edge lengths): longer groups
 * spend fewer bits on anchors and more error between them, which pays at loose targets. */
#define SAC_AUTO_GOP_STEP 0.2
#define SAC_AUTO_GOP_FINE 8
#define SAC_AUTO_GOP_COARSE 16

unsigned sac__pass_gop(const sac_encode_options *o, double s)
{
    return o->gop ? o->gop : s >= SAC_AUTO_GOP_STEP ? SAC_AUTO_GOP_COARSE : SAC_AUTO_GOP_FINE;
}

/* Scratch for choosing a frame's fit: the best candidate so far, and the models' state
 * (format 1.4) before the frame and after the best candidate. */
typedef struct fit_trial {
    sac_writer w;
    double *out;
    uint32_t *rabs;
    void *models_before, *models_best;
} fit_trial;


/* Codes one inter-coded frame's fit byte and residuals into w: with choose, with each fit in
 * turn, with and (format 1.6, where r has further references) without mixing them in, keeping
 * the smallest (fit records the byte: the fit, and SAC_PRED_FIT_MIX), else with *fit. out and
 * rabs receive the decoded frame and its residual sizes. */
static sac_error code_inter(sac_pred *p, sac_message *msg, sac_pred_refs *r, const double *target, double dz_scale,
                            unsigned choices, int choose, uint8_t *fit, fit_trial *best, size_t n, sac_writer *w,
                            double *out, uint32_t *rabs)
{
    sac_error err = SAC_OK;
    const unsigned nmore = r->nmore, mixes = nmore ? 2 : 1;
    if (choose && choices * mixes > 1) {
        size_t best_size = SIZE_MAX;
        const int bframe = r->b != NULL;
        sac__pred_models_save(p, bframe, best->models_before);
        for (unsigned c = 0; c < choices * mixes && err == SAC_OK; c++) {
            sac_writer *tw = best_size == SIZE_MAX ? &best->w : w; /* w is scratch until the end */
            size_t start = tw->size;
            r->fit = c % choices;
            r->nmore = c < choices ? nmore : 0; /* mixing first */
            sac__pred_models_load(p, bframe, best->models_before);
            err = sac__pred_inter_encode(p, msg, r, target, dz_scale, tw, out, rabs);
            if (err == SAC_ERROR_NUMERICAL && c > 0) { /* a fit that cannot code this frame is no candidate */
                err = SAC_OK;
                if (tw == w) w->size = start;
                continue;
            }
            if (err != SAC_OK) break;
            size_t size = tw->size - start;
            if (size < best_size) {
                if (tw == w) { /* the new best moves into best's buffers */
                    best->w.size = 0;
                    sac__put_bytes(&best->w, w->data + start, size);
                }
                best_size = size;
                *fit = (uint8_t)(r->fit | (r->nmore ? SAC_PRED_FIT_MIX : 0));
                memcpy(best->out, out, 3 * n * sizeof(double));
                memcpy(best->rabs, rabs, n * sizeof(uint32_t));
                sac__pred_models_save(p, bframe, best->models_best);
            }
            if (tw == w) w->size = start;
        }
        r->nmore = nmore;
        if (err == SAC_OK) {
            sac__put_u8(w, *fit);
            sac__put_bytes(w, best->w.data, best->w.size);
            memcpy(out, best->out, 3 * n * sizeof(double));
            memcpy(rabs, best->rabs, n * sizeof(uint32_t));
            sac__pred_models_load(p, bframe, best->models_best);
        }
        best->w.size = 0;
        if (err == SAC_OK && sac__writer_error(&best->w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        return err;
    }
    if (choose || (*fit & 0x0F) >= choices) *fit = (uint8_t)(nmore ? SAC_PRED_FIT_MIX : 0);
    if (!nmore) *fit &= 0x0F;
    r->fit = *fit & 0x0F;
    r->nmore = *fit & SAC_PRED_FIT_MIX ? nmore : 0;
    sac__put_u8(w, *fit);
    err = sac__pred_inter_encode(p, msg, r, target, dz_scale, w, out, rabs);
    r->nmore = nmore;
    return err;
}


/* Format 1.8: segment (a, b]'s FILTER section (postfilter.h). recon holds the segment's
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


/* One pass's state: the job, the options of this pass, the stream being written (w), the
 * predictor and post-filter, the frame plan, every frame's residual sizes (rabs, the
 * contexts), a fit trial's scratch, and the post-filter's filtered anchors and segment. */
typedef struct pass_state {
    pass_job *j;
    const sac_encode_options *o;
    sac_writer w;
    sac_pred_grid g;
    double intra_step;
    int choose;
    sac_pred *p;
    sac_postfilter *pf;
    sac_gop_entry *plan;
    uint32_t *plan_pos, *rabs;
    double *alt; /* a random-access frame coded from frame 0 */
    fit_trial trial;
    double *fanchor, *fseg;
    size_t anchors_done;
} pass_state;

static void pass_free(pass_state *ps)
{
    const sac_allocator *a = ps->j->a;
    sac__free(a, ps->fanchor);
    sac__free(a, ps->fseg);
    sac__postfilter_destroy(ps->pf);
    sac__free(a, ps->plan);
    sac__free(a, ps->plan_pos);
    sac__free(a, ps->rabs);
    sac__free(a, ps->alt);
    sac__writer_free(&ps->trial.w);
    sac__free(a, ps->trial.out);
    sac__free(a, ps->trial.rabs);
    sac__free(a, ps->trial.models_before);
    sac__free(a, ps->trial.models_best);
    sac__pred_destroy(ps->p);
    sac__writer_free(&ps->w);
}

/* The header, GRID and MESH (frame 0, decoded into recon) of the pass at step; the GRID
 * section's choices from the options and constants. */
static sac_error pass_head(pass_state *ps, double step, unsigned gop, pass_result *res)
{
    pass_job *j = ps->j;
    const sac_encode_options *o = ps->o;
    const sac_tuning *tu = j->tu;
    const size_t n = j->n;
    sac_pred_grid *g = &ps->g;
    *g = (sac_pred_grid){.origin = {INFINITY, INFINITY, INFINITY}, .step = step, .gop = gop, .fits = 1};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            if (j->frames[3 * i + (size_t)k] < g->origin[k]) g->origin[k] = j->frames[3 * i + (size_t)k];
    sac_header h;
    memset(&h, 0, sizeof h);
    h.nverts = (uint32_t)n;
    h.ntris = (uint32_t)j->m;
    h.nframes = (uint32_t)j->t;
    h.mode = SAC_MODE_PREDICTIVE;
    h.iframe_period = o->iframe_period;
    h.ncomponents = (uint32_t)j->ncomp;
    sac__header_write(&ps->w, &h);
    res->bytes_header = ps->w.size;
    g->intra_shift = tu->intra_shift;
    g->conn = j->trav ? SAC_PRED_CONN_TRAVERSAL_ORDER
              : j->ids  ? SAC_PRED_CONN_TRAVERSAL_IDS
              : o->reorder ? SAC_PRED_CONN_TRAVERSAL
                           : SAC_PRED_CONN_LIST;
    g->coder = tu->residual_coder;
    g->more = sac__speed_mixed_refs(o);
    g->plan = (tu->most_decoded_order ? SAC_PRED_PLAN_ORDER : 0u) | (tu->near_weight ? SAC_PRED_PLAN_NEAR : 0u) |
              (tu->distance_weight ? SAC_PRED_PLAN_DIST : 0u) | (o->component_links ? SAC_PRED_PLAN_LINKS : 0u) |
              (o->vertex_steps == 1 ? SAC_PRED_PLAN_VSTEP : 0u);
    g->filter = sac__speed_filter_passes(o);
    size_t sec = sac__section_begin(&ps->w, SAC_SECTION_GRID);
    sac__pred_grid_write(&ps->w, g);
    sac__section_end(&ps->w, sec);
    ps->intra_step = ldexp(step, -(int)g->intra_shift);
    res->bytes_grid = ps->w.size - sec;
    double t0 = sac__now();
    sec = sac__section_begin(&ps->w, SAC_SECTION_MESH);
    sac_error err = sac__pred_intra_encode(j->a, j->msg, n, j->m, j->faces, g->origin, ps->intra_step, j->frames,
                                           (sac_pred_conn)g->conn, j->ids, j->trav, &ps->w, j->recon);
    sac__section_end(&ps->w, sec);
    res->bytes_mesh = ps->w.size - sec;
    j->t_frame0 += sac__now() - t0;
    if (err == SAC_OK && o->progress && o->progress(o->progress_user, 1, j->t) != 0)
        err = sac__fail(j->msg, SAC_ERROR_CANCELLED, "sac_encode: cancelled by the progress callback at frame 0");
    return err;
}

/* The predictor (from decoded frame 0), the post-filter, the plan and the scratch. */
static sac_error pass_setup(pass_state *ps)
{
    pass_job *j = ps->j;
    const sac_allocator *a = j->a;
    sac_message *msg = j->msg;
    const sac_tuning *tu = j->tu;
    const size_t n = j->n, t = j->t;
    const unsigned plan = ps->g.plan;
    sac_error err = sac__pred_create(a, msg, n, j->m, j->faces, ps->g.origin, ps->g.step, plan, &ps->p);
    if (err == SAC_OK && (plan & SAC_PRED_PLAN_LINKS)) err = sac__pred_link(ps->p, msg, j->recon);
    if (err == SAC_OK && (plan & SAC_PRED_PLAN_VSTEP)) err = sac__pred_scale(ps->p, msg, j->recon);
    if (err != SAC_OK) return err;
    sac__pred_set_encoder(ps->p, ps->o->drift_max >= 0 ? ps->o->drift_max : tu->drift_max, tu->drift_follow, tu->dead_zone,
                          tu->dead_zone_normal);
    sac__pred_set_coder(ps->p, (int)tu->residual_coder);
    sac__pred_set_arith(ps->p, SAC_FORMAT_MAJOR);
    if (ps->g.filter && (err = sac__postfilter_create(a, msg, n, j->m, j->faces, ps->g.gop, &ps->pf)) != SAC_OK) return err;
    ps->plan = sac__alloc(a, t, sizeof *ps->plan);
    ps->plan_pos = sac__alloc(a, t, sizeof *ps->plan_pos);
    ps->rabs = sac__alloc(a, t * n, sizeof *ps->rabs);
    ps->alt = sac__alloc(a, 3 * n, sizeof(double));
    ps->trial.out = sac__alloc(a, 3 * n, sizeof(double));
    ps->trial.rabs = sac__alloc(a, n, sizeof(uint32_t));
    ps->trial.models_before = sac__alloc(a, 1, sac__pred_models_bytes());
    ps->trial.models_best = sac__alloc(a, 1, sac__pred_models_bytes());
    if (!ps->plan || !ps->plan_pos || !ps->rabs || !ps->alt || !ps->trial.out || !ps->trial.rabs ||
        !ps->trial.models_before || !ps->trial.models_best)
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac__gop_plan(t, ps->g.gop, ps->o->iframe_period, ps->plan, ps->plan_pos);
    if (ps->pf) { /* the filtered anchors (after the pass, into recon) and one segment's frames */
        size_t nanchors = 0;
        for (size_t i = 1; i < t; i++) nanchors += ps->plan[i].kind != SAC_GOP_B;
        ps->fanchor = sac__alloc(a, nanchors * 3 * n, sizeof(double));
        ps->fseg = sac__alloc(a, (size_t)ps->g.gop * 3 * n, sizeof(double));
        if (!ps->fanchor || !ps->fseg) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the post-filter");
    }
    return SAC_OK;
}

/* A random-access frame f: coded on its own, or predicted from frame 0 (which a decoder
 * always holds), whichever is smaller. */
static sac_error code_random_access(pass_state *ps, size_t f, pass_result *res)
{
    pass_job *j = ps->j;
    const sac_allocator *a = j->a;
    const size_t n = j->n;
    double *out = j->recon + f * 3 * n;
    sac_writer wi, wr;
    sac__writer_init(&wi, a);
    sac__writer_init(&wr, a);
    sac__put_u32(&wi, (uint32_t)f);
    sac__put_u32(&wr, (uint32_t)f);
    sac_error err = sac__pred_intra_encode(a, j->msg, n, j->m, j->faces, ps->g.origin, ps->intra_step, j->frames + f * 3 * n,
                                           SAC_PRED_CONN_NONE, NULL, NULL, &wi, out);
    sac_pred_refs r0 = {.a = j->recon, .fresh = 1};
    if (err == SAC_OK)
        err = code_inter(ps->p, j->msg, &r0, j->frames + f * 3 * n, 1.0, ps->o->fits, ps->choose, j->fits + f, &ps->trial, n,
                         &wr, ps->alt, ps->rabs + f * n);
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

/* A P- or B-frame, from its references in recon. */
static sac_error code_predicted(pass_state *ps, const sac_gop_entry *e, pass_result *res)
{
    pass_job *j = ps->j;
    const sac_tuning *tu = j->tu;
    const size_t n = j->n, f = e->frame;
    double *recon = j->recon;
    const unsigned period = ps->o->iframe_period;
    const size_t sec = sac__section_begin(&ps->w, e->kind == SAC_GOP_B ? SAC_SECTION_BFRAME : SAC_SECTION_PFRAME);
    sac__put_u32(&ps->w, (uint32_t)f);
    sac_pred_refs r = {.a = recon + (size_t)e->ref_a * 3 * n,
                       .rabs_a = sac__gop_is_intra(period, e->ref_a) ? NULL : ps->rabs + (size_t)e->ref_a * n,
                       .a2 = e->ref_a2 == SAC_GOP_NONE ? NULL : recon + (size_t)e->ref_a2 * 3 * n,
                       .b = e->kind == SAC_GOP_B ? recon + (size_t)e->ref_b * 3 * n : NULL,
                       .alpha = e->kind == SAC_GOP_B ? (double)(f - e->ref_a) / (double)(e->ref_b - e->ref_a) : 0.0,
                       .fresh = sac__gop_fresh_models(e, period)};
    uint32_t more[SAC_PRED_MORE_MAX];
    r.nmore = (unsigned)sac__gop_more_refs(ps->plan, ps->plan_pos, e, ps->g.more, more);
    for (unsigned k = 0; k < r.nmore; k++) r.more[k] = recon + (size_t)more[k] * 3 * n;
    const double dz = e->kind != SAC_GOP_B ? 1.0 : sac__gop_is_leaf(e) ? tu->leaf_dead_zone_scale : tu->b_dead_zone_scale;
    sac_error err = code_inter(ps->p, j->msg, &r, j->frames + f * 3 * n, dz, ps->o->fits, ps->choose, j->fits + f,
                               &ps->trial, n, &ps->w, recon + f * 3 * n, ps->rabs + f * n);
    sac__section_end(&ps->w, sec);
    res->bytes_pframes += ps->w.size - sec;
    return err;
}

/* Every frame after frame 0 in coding order, each segment's FILTER section after its last
 * frame, then the filtered anchors into recon (no frame refers to them any more). */
static sac_error pass_frames(pass_state *ps, pass_result *res)
{
    pass_job *j = ps->j;
    const sac_encode_options *o = ps->o;
    const size_t n = j->n, t = j->t;
    sac_error err = SAC_OK;
    for (size_t i = 1; i < t && err == SAC_OK; i++) {
        const sac_gop_entry *e = &ps->plan[i];
        err = e->kind == SAC_GOP_INTRA ? code_random_access(ps, e->frame, res) : code_predicted(ps, e, res);
        if (err == SAC_OK && ps->pf && (i + 1 == t || ps->plan[i + 1].seg_b != e->seg_b)) {
            const size_t before = ps->w.size;
            filter_segment(ps->pf, &ps->w, ps->g.filter, e->seg_a, e->seg_b, sac__gop_is_intra(o->iframe_period, e->seg_b), n, j->frames,
                           j->recon, ps->fseg, ps->fanchor + ps->anchors_done++ * 3 * n);
            res->bytes_pframes += ps->w.size - before;
        }
        if (err == SAC_OK && o->progress && o->progress(o->progress_user, i + 1, t) != 0)
            err = sac__fail(j->msg, SAC_ERROR_CANCELLED, "sac_encode: cancelled by the progress callback at frame %zu",
                            (size_t)e->frame);
    }
    for (size_t i = 1, k = 0; err == SAC_OK && ps->pf && i < t; i++)
        if (ps->plan[i].kind != SAC_GOP_B)
            memcpy(j->recon + (size_t)ps->plan[i].frame * 3 * n, ps->fanchor + k++ * 3 * n, 3 * n * sizeof(double));
    return err;
}

sac_error sac__encode_pass(pass_job *j, const sac_encode_options *o, double step, unsigned gop, int choose,
                           pass_result *res)
{
    memset(res, 0, sizeof *res);
    pass_state ps;
    memset(&ps, 0, sizeof ps);
    ps.j = j;
    ps.o = o;
    ps.choose = choose;
    sac__writer_init(&ps.w, j->a);
    sac__writer_init(&ps.trial.w, j->a);
    sac_error err = pass_head(&ps, step, gop, res);
    if (err == SAC_OK) err = pass_setup(&ps);
    const double t0 = sac__now();
    if (err == SAC_OK) err = pass_frames(&ps, res);
    j->t_code += sac__now() - t0;
    const size_t sec = sac__section_begin(&ps.w, SAC_SECTION_END);
    sac__put_u32(&ps.w, (uint32_t)j->t);
    sac__section_end(&ps.w, sec);
    if (err == SAC_OK && (err = sac__writer_error(&ps.w)) != SAC_OK) sac__fail(j->msg, err, "out of memory");
    if (err == SAC_OK) res->data = sac__writer_release(&ps.w, &res->size);
    pass_free(&ps);
    return err;
}
