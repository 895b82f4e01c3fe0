/* encode.c - sac_encode in the predictive mode, with rate control.
 *
 * One pass codes every frame on a grid of the given step (predictive.c). With a target
 * (KG, STED or bpvf) the encoder searches the step: the error grows and the rate falls
 * monotonically with the step (up to quantization noise), about as a power of it, so a secant
 * search on log(step) against log(error) reaches a pass within 1.5 % below the target in a
 * few passes; the smallest stream of the passes within 10 % is kept (better_pass). */
#include <math.h>
#include <string.h>
#include <stdlib.h>

#include "backend/context.h"
#include "predictive/encode.h"
#include "codec/format.h"
#include "predictive/gop.h"
#include "predictive/postfilter.h"
#include "predictive/predictive.h"
#include "paper/session.h"
#include "common/alloc.h"
#include "mesh/topology.h"

#define DEFAULT_STEP 0.02 /* in mean edge lengths: STED about 0.01 on the shared animations */
/* B-frames are predicted from both sides and few frames refer to them, so their error feeds
 * back little: a wider dead zone there costs less error per bit saved. */
/* Measured at STED 0.02 (gop 8, P dead zone 0.75): pdance 2.15 bpvf with 1.5, 2.00 with 2,
 * 2.01 with 2.5, 2.05 with 3; horse_collapse 2.69, 2.61, 2.58, 2.58; KG grows with it. With
 * the P dead zone at 0.6 (predictive.c), 2.5 keeps the B-frames' at 1.5 steps. */
#ifndef SAC_PRED_B_DEADZONE_SCALE /* bench/ablations_predictive.py builds with -DSAC_PRED_B_DEADZONE_SCALE=... */
#define SAC_PRED_B_DEADZONE_SCALE 2.5
#endif
/* libsac 0.6.1: a B-frame that no frame refers to (both its references next to it: half the
 * frames at gop 8 and 16) affords a wider dead zone still, its error reaching no other frame.
 * Measured at STED 0.02 (fixed-step sweeps, log-log interpolated; the order kept), bpvf with
 * 2.5 / 3.5 / 4.5 (the referenced B-frames at 2.5): pjump 1.617 / 1.592 / 1.602, samba 1.334 /
 * 1.323 / 1.327, horse_collapse 2.317 / 2.276 / 2.278, pdance 1.062 / 1.064 / 1.079,
 * chickencrossing 1.208 / 1.180 / 1.176; the referenced B-frames at 3.0 and the leaves at 3.5:
 * 1.651, 1.355, 2.306, 1.081, 1.181. bench/README.md has the rate-controlled ladder. */
#ifndef SAC_PRED_B_LEAF_DEADZONE_SCALE /* bench/ablations_predictive.py builds with -DSAC_PRED_B_LEAF_DEADZONE_SCALE=... */
#define SAC_PRED_B_LEAF_DEADZONE_SCALE 3.5
#endif
/* gop 0: the encoder chooses the group size by the step (in mean edge lengths). Longer groups
 * spend fewer bits on anchors and more error in the B-frames between them: at loose targets
 * the bits win, at tight ones the error. Measured under rate control with reorder (bpvf, gop 8
 * against 16): at STED 0.02 pjump 1.659 / 1.756, samba 1.294 / 1.345, horse_collapse 2.046 /
 * 2.166, chickencrossing 1.384 / 1.422; at STED 0.05 (gop 8's step 0.10-0.11) pjump 0.718 /
 * 0.727, samba 0.606 / 0.609, horse_collapse 1.048 / 1.151; at STED 0.1 (no drift cap) pjump
 * 0.384 / 0.342 (steps 0.24 / 0.22), samba 0.333 / 0.302 (0.25 / 0.24), pdance 0.325 / 0.284
 * (0.22 / 0.21), chickencrossing 0.613 / 0.614 (0.16), horse_collapse 0.601 / 0.616 (0.20 /
 * 0.18). gop 32 gains nothing more (pjump at STED 0.1: 0.345). */
#define SAC_AUTO_GOP_STEP 0.2
#define SAC_AUTO_GOP_FINE 8
#define SAC_AUTO_GOP_COARSE 16

/* Format 1.7: the vertex order the encoder writes (predictive/order.h); 0 builds an encoder
 * that keeps formats 1.0 to 1.6's breadth-first order (the ablation of bench/README.md,
 * libsac 0.8.0). */
#ifndef SAC_PRED_ORDER_MOST_DECODED_DEFAULT /* bench/ablations_predictive.py builds with -DSAC_PRED_ORDER_MOST_DECODED_DEFAULT=0 */
#define SAC_PRED_ORDER_MOST_DECODED_DEFAULT 1
#endif
/* Format 1.7: whether the encoder weighs a ring's decoded neighbours more (SAC_PRED_PLAN_NEAR);
 * 0 builds one that does not (the ablation). */
#ifndef SAC_PRED_NEAR_DEFAULT /* bench/ablations_predictive.py builds with -DSAC_PRED_NEAR_DEFAULT=0 */
#define SAC_PRED_NEAR_DEFAULT 1
#endif
/* Format 1.7: whether the encoder lets the ring weights fall with the distance
 * (SAC_PRED_PLAN_DIST); 0 builds one that does not (the ablation). */
#ifndef SAC_PRED_DIST_DEFAULT /* bench/ablations_predictive.py builds with -DSAC_PRED_DIST_DEFAULT=0 */
#define SAC_PRED_DIST_DEFAULT 1
#endif
/* Format 1.7: whether component_links 0 (the default) links the components; 0 builds an
 * encoder whose default does not (the ablation; component_links -1 does the same at run time). */
#ifndef SAC_PRED_LINKS_DEFAULT /* bench/ablations_predictive.py builds with -DSAC_PRED_LINKS_DEFAULT=0 */
#define SAC_PRED_LINKS_DEFAULT 1
#endif

/* Format 1.8: whether temporal_filter 0 (the default) filters the output (predictive/postfilter.h);
 * 0 builds an encoder whose default does not (the ablation; temporal_filter -1 does the same
 * at run time). */
#ifndef SAC_POSTFILTER_DEFAULT /* bench/ablations_predictive.py builds with -DSAC_POSTFILTER_DEFAULT=0 */
#define SAC_POSTFILTER_DEFAULT 1
#endif

static unsigned pass_gop(const sac_encode_options *o, double s)
{
    return o->gop ? o->gop : s >= SAC_AUTO_GOP_STEP ? SAC_AUTO_GOP_COARSE : SAC_AUTO_GOP_FINE;
}

#define MAX_PASSES 24
/* Rate control stops at a pass within 1.5 % below the target, or after SAC_RATE_PASSES passes
 * at one within 10 %: closer to the target is fewer bits for the same promise (at STED 0.02 a
 * 10 % window left up to 5 % of the rate on the table; 0.8.0's 3 % window landed pjump at
 * 0.985 of its STED target, 2.5 % of its bits). */
#define SAC_RATE_TIGHT 0.985
#define SAC_RATE_PASSES 10
/* The next step is the one the last two passes' power law (error or rate against step, a line
 * in log-log) puts at SAC_RATE_AIM of the target, the middle of the window: a secant in
 * log-log, kept inside the bracket once there is one. Before two passes it assumes
 * SAC_RATE_SLOPE_ERROR (the errors grow about like the step: STED as step^0.76 and KG as
 * step^1.06 on pjump near STED 0.02) or SAC_RATE_SLOPE_BPVF. */
#define SAC_RATE_AIM 0.993
#define SAC_RATE_SLOPE_ERROR 1.0
#define SAC_RATE_SLOPE_BPVF (-1.5)
/* A search moves by at most a factor 4 per pass until it brackets the target; one that starts
 * from a nearby search's step (another drift cap) by at most this factor. */
#define SAC_RATE_WARM_SPREAD 1.25
/* The tighter drift cap tried where KG binds (see sac__encode_predictive). */
#define SAC_RATE_KG_CAP 1.5

typedef struct pass_result {
    uint8_t *data;
    size_t size;
    double kg, sted;
} pass_result;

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
static void filter_segment(sac_postfilter *pf, sac_writer *w, size_t a, size_t b, int b_intra, size_t n,
                           const double *frames, double *recon, double *seg, double *anchor_out)
{
    const size_t n3 = 3 * n, len = b - a;
    const double *in[SAC_GOP_MAX + 1], *target[SAC_GOP_MAX];
    double *out[SAC_GOP_MAX];
    uint8_t kappa[SAC_POSTFILTER_PASSES * SAC_GOP_MAX];
    for (size_t i = 0; i <= len; i++) in[i] = recon + (a + i) * n3;
    for (size_t i = 0; i < len; i++) target[i] = frames + (a + 1 + i) * n3, out[i] = seg + i * n3;
    sac__postfilter_segment(pf, a, b, b_intra, SAC_POSTFILTER_PASSES, in, target, kappa, out);
    const size_t sec = sac__section_begin(w, SAC_SECTION_FILTER);
    sac__put_u32(w, (uint32_t)b);
    sac__put_bytes(w, kappa, SAC_POSTFILTER_PASSES * len);
    sac__section_end(w, sec);
    for (size_t f = a + 1; f < b; f++) memcpy(recon + f * n3, seg + (f - a - 1) * n3, n3 * sizeof(double));
    memcpy(anchor_out, seg + (len - 1) * n3, n3 * sizeof(double));
}

/* One encode at absolute step; recon (t x n x 3 doubles) receives the decoded frames; fits
 * (t) each inter-coded frame's fit, chosen in this pass if choose, else read. */
static sac_error encode_pass(const sac_allocator *a, sac_message *msg, const sac_encode_options *o, size_t n, size_t m,
                             size_t t, const uint32_t *faces, const double *frames, size_t ncomponents, double step,
                             unsigned gop, uint8_t *fits, int choose, const uint32_t *ids, const uint32_t *trav,
                             double *recon, pass_result *res, sac_encode_stats *st)
{
    memset(res, 0, sizeof *res);
    double origin[3] = {INFINITY, INFINITY, INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            if (frames[3 * i + (size_t)k] < origin[k]) origin[k] = frames[3 * i + (size_t)k];
    sac_writer w;
    sac__writer_init(&w, a);
    sac_pred *p = NULL;
    sac_header h;
    memset(&h, 0, sizeof h);
    h.nverts = (uint32_t)n;
    h.ntris = (uint32_t)m;
    h.nframes = (uint32_t)t;
    h.mode = SAC_MODE_PREDICTIVE;
    h.iframe_period = o->iframe_period;
    h.ncomponents = (uint32_t)ncomponents;
    sac__header_write(&w, &h);
    st->bytes_header = w.size;
    size_t sec = sac__section_begin(&w, SAC_SECTION_GRID);
    for (int k = 0; k < 3; k++) sac__put_f64(&w, origin[k]);
    sac__put_f64(&w, step);
    const unsigned choices = o->fits ? o->fits : SAC_PRED_FITS;
    sac__put_u8(&w, (uint8_t)gop);
    sac__put_u8(&w, 1); /* format 1.2: every inter-coded frame names its local fit */
    sac__put_u8(&w, SAC_PRED_INTRA_SHIFT); /* format 1.3: frame 0 and I-frames on a finer grid */
    const sac_pred_conn conn = trav ? SAC_PRED_CONN_TRAVERSAL_ORDER
                               : ids    ? SAC_PRED_CONN_TRAVERSAL_IDS
                               : o->reorder ? SAC_PRED_CONN_TRAVERSAL
                                            : SAC_PRED_CONN_LIST;
    sac__put_u8(&w, (uint8_t)conn); /* format 1.3: how MESH holds the faces */
    sac__put_u8(&w, SAC_PRED_CODER); /* format 1.4: the residual coder */
    const size_t nmore_max = o->mixed_refs < 0 ? 0 : o->mixed_refs == 0 ? SAC_PRED_MORE : (size_t)o->mixed_refs;
    sac__put_u8(&w, (uint8_t)nmore_max); /* format 1.6: the further references frames may mix in */
    const unsigned pred_plan = (SAC_PRED_ORDER_MOST_DECODED_DEFAULT ? SAC_PRED_PLAN_ORDER : 0u) |
                               (SAC_PRED_NEAR_DEFAULT ? SAC_PRED_PLAN_NEAR : 0u) |
                               (SAC_PRED_DIST_DEFAULT ? SAC_PRED_PLAN_DIST : 0u) |
                               (o->component_links < 0 || !SAC_PRED_LINKS_DEFAULT ? 0u : SAC_PRED_PLAN_LINKS) |
                               (o->vertex_steps > 0 ? SAC_PRED_PLAN_VSTEP : 0u);
    sac__put_u8(&w, (uint8_t)pred_plan); /* format 1.7: the vertex order, the ring weights, the links */
    const unsigned filter = o->temporal_filter >= 0 && SAC_POSTFILTER_DEFAULT ? SAC_POSTFILTER_PASSES : 0;
    sac__put_u8(&w, (uint8_t)filter); /* format 1.8: the temporal post-filter's passes */
    sac__section_end(&w, sec);
    const double intra_step = ldexp(step, -SAC_PRED_INTRA_SHIFT);
    st->bytes_basis = w.size - sec; /* the GRID section stands where paper mode's BASIS is */
    double t0 = sac__now();
    sec = sac__section_begin(&w, SAC_SECTION_MESH);
    sac_error err = sac__pred_intra_encode(a, msg, n, m, faces, origin, intra_step, frames, conn, ids, trav, &w, recon);
    sac__section_end(&w, sec);
    st->bytes_mesh = w.size - sec;
    st->t_frame0 = sac__now() - t0;
    if (err == SAC_OK) err = sac__pred_create(a, msg, n, m, faces, origin, step, pred_plan, &p);
    if (err == SAC_OK && (pred_plan & SAC_PRED_PLAN_LINKS)) err = sac__pred_link(p, msg, recon);
    if (err == SAC_OK && (pred_plan & SAC_PRED_PLAN_VSTEP)) err = sac__pred_scale(p, msg, recon);
    if (err == SAC_OK) sac__pred_set_drift_max(p, o->drift_max > 0 ? o->drift_max : SAC_PRED_DRIFT_MAX_DEFAULT);
    if (err == SAC_OK) sac__pred_set_coder(p, SAC_PRED_CODER);
    sac_postfilter *pf = NULL;
    if (err == SAC_OK && filter) err = sac__postfilter_create(a, msg, n, m, faces, gop, &pf);
    sac_gop_entry *plan = sac__alloc(a, t, sizeof *plan);
    uint32_t *plan_pos = sac__alloc(a, t, sizeof *plan_pos);
    uint32_t *rabs = sac__alloc(a, t * n, sizeof *rabs); /* every frame's residual sizes (contexts) */
    double *alt = sac__alloc(a, 3 * n, sizeof(double));  /* a random-access frame coded from frame 0 */
    fit_trial trial;
    sac__writer_init(&trial.w, a);
    trial.out = sac__alloc(a, 3 * n, sizeof(double));
    trial.rabs = sac__alloc(a, n, sizeof(uint32_t));
    trial.models_before = sac__alloc(a, 1, sac__pred_models_bytes());
    trial.models_best = sac__alloc(a, 1, sac__pred_models_bytes());
    if (err == SAC_OK && (!plan || !plan_pos || !rabs || !alt || !trial.out || !trial.rabs || !trial.models_before || !trial.models_best))
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) sac__gop_plan(t, gop, o->iframe_period, plan, plan_pos);
    /* format 1.8: the filtered anchors (after the pass, into recon) and one segment's frames */
    size_t nanchors = 0;
    for (size_t i = 1; err == SAC_OK && i < t; i++) nanchors += plan[i].kind != SAC_GOP_B;
    double *fanchor = NULL, *fseg = NULL;
    if (err == SAC_OK && pf) {
        fanchor = sac__alloc(a, nanchors * 3 * n, sizeof(double));
        fseg = sac__alloc(a, (size_t)gop * 3 * n, sizeof(double));
        if (!fanchor || !fseg) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the post-filter");
    }
    size_t anchors_done = 0;
    st->bytes_pframes = st->bytes_iframes = 0;
    t0 = sac__now();
    for (size_t i = 1; i < t && err == SAC_OK; i++) {
        const sac_gop_entry *e = &plan[i];
        const size_t f = e->frame;
        const int intra = e->kind == SAC_GOP_INTRA;
        double *out = recon + f * 3 * n;
        if (intra) {
            /* a random-access frame: coded on its own, or predicted from frame 0 (which a
             * decoder always holds), whichever is smaller */
            sac_writer wi, wr;
            sac__writer_init(&wi, a);
            sac__writer_init(&wr, a);
            sac__put_u32(&wi, (uint32_t)f);
            sac__put_u32(&wr, (uint32_t)f);
            err = sac__pred_intra_encode(a, msg, n, m, faces, origin, intra_step, frames + f * 3 * n, SAC_PRED_CONN_NONE, NULL, NULL,
                                         &wi, out);
            sac_pred_refs r0 = {.a = recon, .fresh = 1};
            if (err == SAC_OK)
                err = code_inter(p, msg, &r0, frames + f * 3 * n, 1.0, choices, choose, fits + f, &trial, n, &wr, alt,
                                 rabs + f * n);
            if (err == SAC_OK && (sac__writer_error(&wi) != SAC_OK || sac__writer_error(&wr) != SAC_OK))
                err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
            if (err == SAC_OK) {
                const int from0 = wr.size < wi.size;
                if (from0) memcpy(out, alt, 3 * n * sizeof(double));
                sec = sac__section_begin(&w, from0 ? SAC_SECTION_RFRAME : SAC_SECTION_IFRAME);
                sac__put_bytes(&w, from0 ? wr.data : wi.data, from0 ? wr.size : wi.size);
                sac__section_end(&w, sec);
                st->bytes_iframes += w.size - sec;
            }
            memset(rabs + f * n, 0, n * sizeof *rabs);
            sac__writer_free(&wi);
            sac__writer_free(&wr);
        } else {
            sec = sac__section_begin(&w, e->kind == SAC_GOP_B ? SAC_SECTION_BFRAME : SAC_SECTION_PFRAME);
            sac__put_u32(&w, (uint32_t)f);
            sac_pred_refs r = {.a = recon + (size_t)e->ref_a * 3 * n,
                               .rabs_a = sac__gop_is_intra(o->iframe_period, e->ref_a) ? NULL : rabs + (size_t)e->ref_a * n,
                               .a2 = e->ref_a2 == SAC_GOP_NONE ? NULL : recon + (size_t)e->ref_a2 * 3 * n,
                               .b = e->kind == SAC_GOP_B ? recon + (size_t)e->ref_b * 3 * n : NULL,
                               .alpha = e->kind == SAC_GOP_B ? (double)(f - e->ref_a) / (double)(e->ref_b - e->ref_a) : 0.0,
                               .fresh = sac__gop_fresh_models(e, o->iframe_period)};
            uint32_t more[SAC_PRED_MORE_MAX];
            r.nmore = (unsigned)sac__gop_more_refs(plan, plan_pos, e, nmore_max, more);
            for (unsigned j = 0; j < r.nmore; j++) r.more[j] = recon + (size_t)more[j] * 3 * n;
            const double dz = e->kind != SAC_GOP_B  ? 1.0
                              : sac__gop_is_leaf(e) ? SAC_PRED_B_LEAF_DEADZONE_SCALE
                                                    : SAC_PRED_B_DEADZONE_SCALE;
            err = code_inter(p, msg, &r, frames + f * 3 * n, dz, choices,
                             choose, fits + f, &trial, n, &w, out, rabs + f * n);
            sac__section_end(&w, sec);
            st->bytes_pframes += w.size - sec;
        }
        if (err == SAC_OK && pf && (i + 1 == t || plan[i + 1].seg_b != e->seg_b)) {
            const size_t before = w.size;
            filter_segment(pf, &w, e->seg_a, e->seg_b, sac__gop_is_intra(o->iframe_period, e->seg_b), n, frames, recon,
                           fseg, fanchor + anchors_done++ * 3 * n);
            st->bytes_pframes += w.size - before;
        }
        if (o->progress) o->progress(o->progress_user, i + 1, t);
    }
    /* the filtered anchors, now that no frame refers to them */
    for (size_t i = 1, k = 0; err == SAC_OK && pf && i < t; i++)
        if (plan[i].kind != SAC_GOP_B)
            memcpy(recon + (size_t)plan[i].frame * 3 * n, fanchor + k++ * 3 * n, 3 * n * sizeof(double));
    sac__free(a, fanchor);
    sac__free(a, fseg);
    sac__postfilter_destroy(pf);
    sac__free(a, plan);
    sac__free(a, plan_pos);
    sac__free(a, rabs);
    sac__free(a, alt);
    sac__writer_free(&trial.w);
    sac__free(a, trial.out);
    sac__free(a, trial.rabs);
    sac__free(a, trial.models_before);
    sac__free(a, trial.models_best);
    st->t_code = sac__now() - t0;
    sec = sac__section_begin(&w, SAC_SECTION_END);
    sac__put_u32(&w, (uint32_t)t);
    sac__section_end(&w, sec);
    sac__pred_destroy(p);
    if (err == SAC_OK && (err = sac__writer_error(&w)) != SAC_OK) sac__fail(msg, err, "out of memory");
    if (err == SAC_OK) res->data = sac__writer_release(&w, &res->size);
    sac__writer_free(&w);
    return err;
}

static sac_error measure(sac_message *msg, const sac_encode_options *o, size_t n, size_t m, size_t t, const uint32_t *faces,
                         const double *frames, const double *recon, pass_result *r)
{
    sac_error err = SAC_OK;
    r->kg = r->sted = 0;
    if (o->target_kg > 0) err = sac_kg_error(t, n, frames, recon, &r->kg);
    if (err == SAC_OK && o->target_sted > 0) err = sac_sted(t, n, m, faces, frames, recon, &r->sted, NULL, NULL);
    if (err != SAC_OK) return sac__fail(msg, err, "rate control: the error metric failed (%s)", sac_error_name(err));
    return SAC_OK;
}

/* How the pass compares with the target: value / target, where <= 1 meets it; with both
 * error targets the worse of the two (both errors grow with the step, so their maximum does,
 * and the search finds the largest step that meets both). */
static double ratio(const sac_encode_options *o, const pass_result *r, size_t n, size_t t)
{
    if (o->target_bpvf > 0) return 8.0 * (double)r->size / ((double)n * (double)t) / o->target_bpvf;
    const double kg = o->target_kg > 0 ? r->kg / o->target_kg : 0, sted = o->target_sted > 0 ? r->sted / o->target_sted : 0;
    return kg > sted ? kg : sted;
}

/* Rate control promises a pass within 10 % of the target (SAC_RATE_WINDOW): of two passes that
 * meet it, one inside the window beats one below it; else, for an error target the smaller
 * stream wins (the error is not quite monotonic in the step: dead zones, fit choices), for a
 * bpvf target the smaller step. */
#define SAC_RATE_WINDOW 0.9
static int better_pass(const sac_encode_options *o, const pass_result *cur, double s_cur, const pass_result *best,
                       double s_best, size_t n, size_t t)
{
    if (!best->data) return 1;
    const int in_cur = ratio(o, cur, n, t) >= SAC_RATE_WINDOW, in_best = ratio(o, best, n, t) >= SAC_RATE_WINDOW;
    if (in_cur != in_best) return in_cur;
    return o->target_bpvf <= 0 ? cur->size < best->size : s_cur < s_best;
}

/* What every pass of a rate-controlled encode shares: the input, the scratch (recon, the
 * frames' fit choices fits) and the step and group size of the pass whose fit choices later
 * passes of the same search reuse (chosen_step, chosen_gop; 0: none yet). */
typedef struct rate_job {
    const sac_allocator *a;
    sac_message *msg;
    size_t n, m, t, ncomp;
    const uint32_t *faces, *ids, *trav;
    const double *frames;
    double unit, *recon;
    uint8_t *fits;
    double chosen_step;
    unsigned chosen_gop;
    sac_encode_stats *st;
} rate_job;

/* log(r) against log(step) between two passes; 0 where they do not give a slope of the sign
 * the target's kind has (errors grow with the step, the rate falls). */
static double log_slope(double s0, double r0, double s1, double r1, int err_target)
{
    if (!(s0 > 0 && s1 > 0 && r0 > 0 && r1 > 0) || s0 == s1) return 0.0;
    const double k = log(r1 / r0) / log(s1 / s0);
    return isfinite(k) && (err_target ? k > 0 : k < 0) ? k : 0.0;
}

/* The next step inside the bracket (s_ok meets the target at r_ok, s_bad does not): the secant
 * in log-log toward SAC_RATE_AIM, kept within the bracket's inner 80 % (in log step) so that
 * every pass narrows it; the bracket's middle where the two give no slope. */
static double next_step_bracketed(double s_ok, double r_ok, double s_bad, double r_bad, int err_target)
{
    const double k = log_slope(s_ok, r_ok, s_bad, r_bad, err_target);
    double t = 0.5;
    if (k != 0.0) t = log(SAC_RATE_AIM / r_ok) / k / log(s_bad / s_ok);
    if (!(t >= 0.1)) t = 0.1;
    if (t > 0.9) t = 0.9;
    return s_ok * pow(s_bad / s_ok, t);
}

/* The next step before the target is bracketed: toward SAC_RATE_AIM along the slope of the
 * last two passes (s_prev 0: none yet, or no usable slope: the kind's typical slope), by at
 * least 2 % and at most a factor spread, in the direction that reaches the other side. */
static double next_step_open(double s, double r, double s_prev, double r_prev, int err_target, double spread)
{
    double k = log_slope(s_prev, r_prev, s, r, err_target);
    if (k == 0.0) k = err_target ? SAC_RATE_SLOPE_ERROR : SAC_RATE_SLOPE_BPVF;
    double f = r > 0 ? pow(SAC_RATE_AIM / r, 1.0 / k) : INFINITY; /* r 0: no error at all */
    if (!(f > 0)) f = 1.0;
    const int up = (r <= 1.0) == (err_target != 0); /* meets an error target: a larger step */
    if (up) f = f < 1.02 ? 1.02 : f > spread ? spread : f;
    else f = f > 1 / 1.02 ? 1 / 1.02 : f < 1 / spread ? 1 / spread : f;
    return s * f;
}

/* The rate control's search under o's targets and drift cap: best receives the stream of the
 * pass kept (best->data NULL if none met the target; better_pass), best_recon its
 * reconstruction, *best_s its step, *best_fresh whether that pass chose its own fits; adds its
 * passes to st->rate_iterations. The step moves along the secant (next_step_open, by at most
 * a factor 4) until the target is bracketed, from o->step (a guess) or, warm, by at most
 * SAC_RATE_WARM_SPREAD from a nearby search's step, which then is not kept without a look at
 * the other side (it meets the target, a step on the other side of its last one may too). */
static sac_error rate_search(rate_job *j, const sac_encode_options *o, int warm, double *best_recon,
                             pass_result *best, double *best_s, int *best_fresh)
{
    const double spread = warm ? SAC_RATE_WARM_SPREAD : 4.0;
    sac_error err = SAC_OK;
    const size_t n = j->n, t = j->t;
    /* Errors grow with the step, the rate falls: the side that meets the target is the
     * small steps for an error target and the large ones for a bpvf target. better_pass
     * decides which of the passes that meet it is kept. */
    const int err_target = o->target_bpvf <= 0;
    double s = o->step > 0 ? o->step : DEFAULT_STEP, s_ok = 0, s_bad = 0, r_ok = 0, r_bad = 0, s_last = 0, r_last = 0;
    pass_result cur;
    unsigned passes = 0;
    while (passes < MAX_PASSES) {
        /* Trying every fit costs SAC_PRED_FIT_CHOICES encodes per frame: a pass reuses the
         * choices of an earlier one of the same search within a factor 2 of its step, with the
         * same group size (the best fit depends on the motion far more than on the step). */
        const unsigned gop = pass_gop(o, s);
        const int choose = !(j->chosen_step > 0 && s < 2 * j->chosen_step && s > j->chosen_step / 2 && gop == j->chosen_gop);
        if (choose) j->chosen_step = s, j->chosen_gop = gop;
        err = encode_pass(j->a, j->msg, o, n, j->m, t, j->faces, j->frames, j->ncomp, s * j->unit, gop, j->fits, choose,
                          j->ids, j->trav, j->recon, &cur, j->st);
        if (err == SAC_OK) err = measure(j->msg, o, n, j->m, t, j->faces, j->frames, j->recon, &cur);
        passes++;
        if (err != SAC_OK) {
            sac__free(j->a, cur.data);
            break;
        }
        double r = ratio(o, &cur, n, t);
        int meets = r <= 1.0;
        if (meets && better_pass(o, &cur, s, best, *best_s, n, t)) {
            sac__free(j->a, best->data);
            *best = cur;
            *best_s = s;
            *best_fresh = choose;
            memcpy(best_recon, j->recon, t * 3 * n * sizeof(double));
        } else {
            sac__free(j->a, cur.data);
        }
        if (meets && r >= SAC_RATE_TIGHT && (passes > 1 || !warm)) break; /* a warm start brackets first */
        if (meets && r >= SAC_RATE_WINDOW && passes >= SAC_RATE_PASSES) break; /* enough after that many */
        const double s_prev = s_last, r_prev = r_last;
        s_last = s, r_last = r;
        if (meets) s_ok = s, r_ok = r;
        else s_bad = s, r_bad = r;
        if (s_ok > 0 && s_bad > 0) {
            if (fabs(log(s_bad / s_ok)) < 1e-3) break; /* the bracket is as tight as the error's noise */
            s = next_step_bracketed(s_ok, r_ok, s_bad, r_bad, err_target);
        } else {
            s = next_step_open(s, r, s_prev, r_prev, err_target, spread);
        }
        if (s < 1e-6 || s > 1e4) break;
    }
    j->st->rate_iterations += passes;
    return err;
}

/* What a search varies besides the step: the drift cap and (format 1.9) the vertex steps. */
typedef struct rate_alt {
    double cap;
    int vertex_steps;
} rate_alt;

/* The rate control's search again with the alternative alt, its fits chosen afresh, starting
 * from the step best_s of the search that made best (if any); the better pass (better_pass)
 * ends in best, best_s, best_fresh, best_alt and best_recon (*best_recon swapped with scratch,
 * not copied). */
static sac_error rate_search_alt(rate_job *j, const sac_encode_options *o, rate_alt alt_choice, double **best_recon,
                                 pass_result *best, double *best_s, int *best_fresh, rate_alt *best_alt)
{
    sac_encode_options alt_o = *o;
    alt_o.drift_max = alt_choice.cap;
    alt_o.vertex_steps = alt_choice.vertex_steps;
    /* the fits are chosen afresh under this cap: choices shared with the default cap's search
     * cost samba (order-free, KG 0.5 %, STED 0.02) 1.017 bpvf against 0.998 */
    j->chosen_step = 0;
    if (best->data) alt_o.step = *best_s; /* a nearby cap's step is close: bracket it finely */
    pass_result alt = {0};
    double alt_s = 0, *alt_recon = sac__alloc(j->a, j->t * 3 * j->n, sizeof(double));
    int alt_fresh = 0;
    if (!alt_recon) return sac__fail(j->msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_error err = rate_search(j, &alt_o, best->data != NULL, alt_recon, &alt, &alt_s, &alt_fresh);
    if (err == SAC_OK && alt.data && better_pass(o, &alt, alt_s, best, *best_s, j->n, j->t)) {
        sac__free(j->a, best->data);
        *best = alt;
        alt.data = NULL;
        *best_s = alt_s;
        *best_fresh = alt_fresh;
        *best_alt = alt_choice;
        double *swap = *best_recon;
        *best_recon = alt_recon;
        alt_recon = swap;
    }
    sac__free(j->a, alt.data);
    sac__free(j->a, alt_recon);
    return err;
}

/* Which of the two error targets binds in r: 1 if KG (its share of its target is the larger). */
static int kg_binds(const sac_encode_options *o, const pass_result *r)
{
    return r->kg / o->target_kg > r->sted / o->target_sted;
}

sac_error sac__encode_predictive(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t n, size_t m,
                                 size_t t, const uint32_t *faces, const float *frames_f, const uint32_t *newid,
                                 const uint32_t *trav,
                                 void **out_data, size_t *out_size, float *reconstruction, sac_encode_stats *st)
{
    const sac_allocator *a = ctx->alloc;
    const int targets = (o->target_kg > 0) + (o->target_sted > 0) + (o->target_bpvf > 0);
    if (o->target_bpvf > 0 && targets > 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "target_bpvf cannot be combined with target_kg or target_sted");
    if (o->target_kg < 0 || o->target_sted < 0 || o->target_bpvf < 0 || !isfinite(o->target_kg) ||
        !isfinite(o->target_sted) || !isfinite(o->target_bpvf))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "rate targets must be finite and non-negative");
    if (o->step < 0 || !isfinite(o->step)) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "step must be finite and >= 0");
    if (!(o->drift_max >= 0)) /* infinity is allowed: no cap */
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "drift_max must be >= 0 (0: the default, %g steps)", SAC_PRED_DRIFT_MAX_DEFAULT);
    if (o->gop > SAC_GOP_MAX) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "gop %u is above %d", o->gop, SAC_GOP_MAX);
    if (o->mixed_refs < -1 || o->mixed_refs > SAC_PRED_MORE_MAX)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mixed_refs %d is not -1 (none), 0 (the default, %d) or 1..%d",
                         o->mixed_refs, SAC_PRED_MORE, SAC_PRED_MORE_MAX);
    if (o->temporal_filter < -1 || o->temporal_filter > 0)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "temporal_filter %d is not 0 (the default: on) or -1 (off)",
                         o->temporal_filter);
    if (o->vertex_steps < -1 || o->vertex_steps > 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT,
                         "vertex_steps %d is not 0 (the default: the encoder's choice), 1 (on) or -1 (off)", o->vertex_steps);
    if (o->component_links < -1 || o->component_links > 0)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "component_links %d is not 0 (the default: linked) or -1 (not)",
                         o->component_links);
    if (o->fits > SAC_PRED_FITS)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "fits %u is above %d (the local fits format 1.2 defines)", o->fits, SAC_PRED_FITS);
    double *frames = sac__alloc(a, t * 3 * n, sizeof(double)), *recon = sac__alloc(a, t * 3 * n, sizeof(double));
    double *best_recon = targets ? sac__alloc(a, t * 3 * n, sizeof(double)) : NULL;
    uint8_t *fits = sac__calloc(a, t, 1);
    /* reorder 2 (format 1.4): the stream carries each coded vertex's input index */
    uint32_t *ids = newid ? sac__alloc(a, n + 1, sizeof *ids) : NULL;
    sac_topology *topo = NULL;
    sac_error err = SAC_OK;
    if (ids)
        for (size_t j = 0; j < n; j++) ids[newid[j]] = (uint32_t)j;
    if (!frames || !recon || !fits || (targets && !best_recon) || (newid && !ids)) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < t * 3 * n; i++) frames[i] = frames_f[i];
    if ((err = sac__topology_create(a, msg, n, m, faces, &topo)) != SAC_OK) goto done;
    double unit = sac__mean_edge_length(m, faces, frames);
    if (!(unit > 0)) {
        err = sac__fail(msg, SAC_ERROR_BAD_MESH, "frame 0 has no extent (every edge has length 0)");
        goto done;
    }
    pass_result best = {0};
    double s = o->step > 0 ? o->step : DEFAULT_STEP;
    if (!targets) {
        err = encode_pass(a, msg, o, n, m, t, faces, frames, topo->ncomponents, s * unit, pass_gop(o, s), fits, 1, ids,
                          trav, recon, &best, st);
        st->rate_iterations = 1;
    } else {
        /* With both error targets and the default cap the encoder also searches with no cap,
         * then, where KG binds in the smaller stream, with a tighter cap, and keeps the
         * smallest. No cap wins where STED binds and KG has room: measured under rate control
         * (libsac 0.6.1, bench/README.md) at KG <= 1 %, STED <= 0.03 by 4 to 7 % on four of the
         * five shared animations. A tighter cap (SAC_RATE_KG_CAP) trades STED room for KG: on
         * chickencrossing at KG 0.5 %, STED 0.02 (order-free, libsac 0.7.0; KG binding under 3
         * steps, 1.085 bpvf) 2 gives 1.058, 1.5 1.046 (both targets nearly binding), 1.25
         * 1.052 and 1 1.083 (STED binding). */
        const int auto_cap = o->target_kg > 0 && o->target_sted > 0 && o->drift_max == 0;
        /* Format 1.9: where STED binds (always, with a STED target alone), the vertex steps
         * move error from STED to KG: horse_collapse (order-free, KG 0.5 %, STED 0.02) 1.572
         * bpvf against 1.622 (1.559 with them in every search). Where KG binds they cost more
         * (pdance with them in every search: 0.585 against 0.568). */
        const int auto_vsteps = o->vertex_steps == 0 && o->target_sted > 0 && o->target_bpvf <= 0;
        double best_s = 0;
        rate_alt best_alt = {o->drift_max, o->vertex_steps};
        int best_fresh = 0;
        st->rate_iterations = 0;
        rate_job job = {.a = a, .msg = msg, .n = n, .m = m, .t = t, .ncomp = topo->ncomponents, .faces = faces,
                        .ids = ids, .trav = trav, .frames = frames, .unit = unit, .recon = recon, .fits = fits, .st = st};
        err = rate_search(&job, o, 0, best_recon, &best, &best_s, &best_fresh);
        if (err == SAC_OK && auto_cap)
            err = rate_search_alt(&job, o, (rate_alt){INFINITY, best_alt.vertex_steps}, &best_recon, &best, &best_s,
                                  &best_fresh, &best_alt);
        if (err == SAC_OK && auto_vsteps && best.data && !(o->target_kg > 0 && kg_binds(o, &best)))
            err = rate_search_alt(&job, o, (rate_alt){best_alt.cap, 1}, &best_recon, &best, &best_s, &best_fresh, &best_alt);
        if (err == SAC_OK && auto_cap && best.data && kg_binds(o, &best))
            err = rate_search_alt(&job, o, (rate_alt){SAC_RATE_KG_CAP, best_alt.vertex_steps}, &best_recon, &best, &best_s,
                                  &best_fresh, &best_alt);
        /* The kept pass may reuse fit choices made at another step (within a factor 2): a
         * last search under its cap chooses them afresh at its step and searches on from
         * there (error targets only: with a bpvf target fewer bytes is not the aim).
         * Measured on samba (order-free, KG 0.5 %, STED 0.02, mixed_refs 8): 0.7864 bpvf at
         * STED 0.0198 against 0.8039 at 0.01975 without it (its first pass alone: 0.7930 at
         * 0.0194). */
        if (err == SAC_OK && best.data && !best_fresh && o->target_bpvf <= 0)
            err = rate_search_alt(&job, o, best_alt, &best_recon, &best, &best_s, &best_fresh, &best_alt);
        if (err == SAC_OK && !best.data)
            err = sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "rate control: no grid step meets the target");
        if (err == SAC_OK) {
            memcpy(recon, best_recon, t * 3 * n * sizeof(double));
            s = best_s;
            st->kg = best.kg;
            st->sted = best.sted;
            /* the stats of the last pass may be another step's: recount the sections */
            sac_stream_info info;
            info.struct_size = sizeof info;
            if (sac_stream_info_get(best.data, best.size, &info, NULL, 0) == SAC_OK) {
                st->bytes_header = info.bytes_header;
                st->bytes_mesh = info.bytes_mesh;
                st->bytes_basis = info.bytes_basis;
                st->bytes_pframes = info.bytes_pframes;
                st->bytes_iframes = info.bytes_iframes;
            }
        }
    }
    if (err != SAC_OK) {
        sac__free(a, best.data);
        goto done;
    }
    st->step = s;
    st->flipped = st->degenerate = 0;
    st->bases = 0;
    if (reconstruction)
        for (size_t f = 0; f < t; f++) /* in the input's vertex order where the stream keeps it */
            for (size_t i = 0; i < n; i++)
                for (int k = 0; k < 3; k++)
                    reconstruction[(f * n + (ids && !trav ? ids[i] : i)) * 3 + (size_t)k] = (float)recon[(f * n + i) * 3 + (size_t)k];
    *out_data = best.data;
    *out_size = best.size;
done:
    sac__topology_free(topo);
    sac__free(a, fits);
    sac__free(a, ids);
    sac__free(a, frames);
    sac__free(a, recon);
    sac__free(a, best_recon);
    return err;
}
