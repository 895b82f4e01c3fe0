/* encode_pass.c - one pass of the predictive encoder at a fixed step (encode_pass.h): the
 * header and GRID, frame 0, the predictor and post-filter, then every frame in coding order
 * (encode_frames.c). */
#include "predictive/encode_pass.h"

#include <math.h>
#include <string.h>

#include "backend/context.h"
#include "codec/format.h"
#include "common/alloc.h"
#include "paper/session.h"
#include "predictive/encode_frames.h"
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
    h.version_minor = sac__speed_fit_families(o) & SAC_FAMILY_IDENTITY ? 1 : 0; /* 2.1: the fits toward the identity */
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
              (sac__speed_distance_weight(o, tu->distance_weight) ? SAC_PRED_PLAN_DIST : 0u) |
              (o->component_links ? SAC_PRED_PLAN_LINKS : 0u) | (o->vertex_steps == 1 ? SAC_PRED_PLAN_VSTEP : 0u);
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
    /* the estimates on the C table and the context's threads, whatever its own table (the
     * same bits; a device's is slower at these sizes: bench/README.md, "Threads") */
    if (ps->pf && j->ctx && (err = sac__postfilter_bind_table(ps->pf, j->ctx, &sac__backend_cpu, msg)) != SAC_OK)
        return err;
    ps->plan = sac__alloc(a, t, sizeof *ps->plan);
    ps->plan_pos = sac__alloc(a, t, sizeof *ps->plan_pos);
    ps->rabs = sac__alloc(a, t * n, sizeof *ps->rabs);
    ps->alt = sac__alloc(a, 3 * n, sizeof(double));
    if (!ps->plan || !ps->plan_pos || !ps->rabs || !ps->alt)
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
    sac_error err = pass_head(&ps, step, gop, res);
    if (err == SAC_OK) err = pass_setup(&ps);
    const double t0 = sac__now();
    if (err == SAC_OK) err = sac__pass_frames(&ps, res);
    j->t_code += sac__now() - t0;
    const size_t sec = sac__section_begin(&ps.w, SAC_SECTION_END);
    sac__put_u32(&ps.w, (uint32_t)j->t);
    sac__section_end(&ps.w, sec);
    if (err == SAC_OK && (err = sac__writer_error(&ps.w)) != SAC_OK) sac__fail(j->msg, err, "out of memory");
    if (err == SAC_OK) res->data = sac__writer_release(&ps.w, &res->size);
    pass_free(&ps);
    return err;
}
