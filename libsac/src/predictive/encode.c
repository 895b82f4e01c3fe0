/* encode.c - sac_encode in the predictive mode: the options checked, then one pass at the
 * step (encode_pass.c) or the rate control's searches (rate_control.c). */
#include "predictive/encode.h"

#include <math.h>
#include <string.h>

#include "backend/context.h"
#include "common/alloc.h"
#include "mesh/topology.h"
#include "predictive/encode_pass.h"
#include "predictive/gop.h"
#include "predictive/predictive.h"
#include "predictive/speed.h"

/* The tighter drift cap tried where KG binds. */
#define SAC_RATE_KG_CAP 1.5

static sac_error check_options(sac_message *msg, const sac_encode_options *o, const sac_tuning *tu)
{
    const int targets = (o->target_kg > 0) + (o->target_sted > 0) + (o->target_bpvf > 0);
    if (o->target_bpvf > 0 && targets > 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "target_bpvf cannot be combined with target_kg or target_sted");
    if (o->target_kg < 0 || o->target_sted < 0 || o->target_bpvf < 0 || !isfinite(o->target_kg) ||
        !isfinite(o->target_sted) || !isfinite(o->target_bpvf))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "rate targets must be finite and non-negative");
    if (o->step < 0 || !isfinite(o->step)) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "step must be finite and >= 0");
    if (!(o->drift_max >= 0) && o->drift_max != SAC_AUTO) /* infinity is allowed: no cap */
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "drift_max %g is not >= 0 or SAC_AUTO", o->drift_max);
    if (o->gop > SAC_GOP_MAX) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "gop %u is above %d", o->gop, SAC_GOP_MAX);
    if (o->mixed_refs > SAC_PRED_MORE_MAX)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mixed_refs %u is above %d", o->mixed_refs, SAC_PRED_MORE_MAX);
    if (o->temporal_filter != 0 && o->temporal_filter != 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "temporal_filter %d is not 1 (on) or 0 (off)", o->temporal_filter);
    if (o->vertex_steps != SAC_AUTO && o->vertex_steps != 0 && o->vertex_steps != 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "vertex_steps %d is not 1 (on), 0 (off) or SAC_AUTO", o->vertex_steps);
    if (o->component_links != 0 && o->component_links != 1)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "component_links %d is not 1 (linked) or 0 (not)", o->component_links);
    if (o->decode_speed > SAC_DECODE_SPEED_MAX)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "decode_speed %u is not in 0..%d", o->decode_speed, SAC_DECODE_SPEED_MAX);
    if (o->fits < 1 || o->fits > SAC_PRED_FITS)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "fits %u is not in 1..%d", o->fits, SAC_PRED_FITS);
    if (tu->struct_size < sizeof(size_t) || tu->struct_size > sizeof *tu)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "tuning.struct_size is not set (sac_tuning_init)");
    if (tu->intra_shift > SAC_PRED_INTRA_SHIFT_MAX || tu->residual_coder > SAC_PRED_CODER_MAX ||
        !(tu->dead_zone >= 0) || !(tu->dead_zone_normal >= 0) || !(tu->b_dead_zone_scale > 0) ||
        !(tu->leaf_dead_zone_scale > 0) || !(tu->drift_follow >= 0) || !(tu->drift_max >= 0))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "a tuning constant is out of range");
    return SAC_OK;
}

/* The sections' sizes and times of the pass kept. */
static void pass_stats(const pass_job *j, const pass_result *r, sac_encode_stats *st)
{
    st->bytes_header = r->bytes_header;
    st->bytes_grid = r->bytes_grid;
    st->bytes_mesh = r->bytes_mesh;
    st->bytes_pframes = r->bytes_pframes;
    st->bytes_iframes = r->bytes_iframes;
    st->t_frame0 = j->t_frame0;
    st->t_code = j->t_code;
    st->rate_iterations = j->passes;
}

sac_error sac__encode_predictive(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t n, size_t m,
                                 size_t t, const uint32_t *faces, const float *frames_f, const uint32_t *newid,
                                 const uint32_t *trav,
                                 void **out_data, size_t *out_size, float *reconstruction, sac_encode_stats *st)
{
    const sac_allocator *a = ctx->alloc;
    sac_tuning defaults;
    sac_tuning_init(&defaults);
    const sac_tuning *tu = o->tuning ? o->tuning : &defaults;
    sac_error err = check_options(msg, o, tu);
    if (err != SAC_OK) return err;
    const int targets = (o->target_kg > 0) + (o->target_sted > 0) + (o->target_bpvf > 0);
    double *frames = sac__alloc(a, t * 3 * n, sizeof(double)), *recon = sac__alloc(a, t * 3 * n, sizeof(double));
    double *best_recon = targets ? sac__alloc(a, t * 3 * n, sizeof(double)) : NULL;
    uint8_t *fits = sac__calloc(a, t, 1);
    /* reorder 2: the stream carries each coded vertex's input index */
    uint32_t *ids = newid ? sac__alloc(a, n + 1, sizeof *ids) : NULL;
    sac_topology *topo = NULL;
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
    double s = o->step > 0 ? o->step : SAC_PRED_DEFAULT_STEP;
    pass_job job = {.ctx = ctx, .pool = ctx->pool, .a = a, .msg = msg, .o = o, .tu = tu, .n = n, .m = m, .t = t, .ncomp = topo->ncomponents,
                    .faces = faces, .ids = ids, .trav = trav, .frames = frames, .unit = unit, .recon = recon, .fits = fits};
    if (!targets) {
        err = sac__encode_pass(&job, o, s * unit, sac__pass_gop(o, s), SAC_CHOOSE_ALL, &best);
        job.passes = 1;
    } else {
        /* With both error targets and the default cap the encoder also searches with no cap
         * where STED binds in the first search's stream, then, where KG binds in the smaller
         * stream, with a tighter cap, and keeps the smallest: no cap wins where STED binds and
         * KG has room (where KG binds it costs KG), a tighter cap trades STED room for KG. */
        const int auto_cap = o->target_kg > 0 && o->target_sted > 0 && o->drift_max == SAC_AUTO;
        /* Where STED binds (always, with a STED target alone), the vertex steps move error
         * from STED to KG; where KG binds they cost more. */
        const int auto_vsteps = o->vertex_steps == SAC_AUTO && o->target_sted > 0 && o->target_bpvf <= 0;
        double best_s = 0;
        /* SAC_AUTO's first search: the default cap and a uniform step */
        rate_alt best_alt = {o->drift_max, o->vertex_steps == SAC_AUTO ? 0 : o->vertex_steps};
        sac_encode_options first = *o;
        first.vertex_steps = best_alt.vertex_steps;
        err = sac__rate_search(&job, &first, 0, best_recon, &best, &best_s);
        if (err == SAC_OK && auto_cap && !(best.data && sac__rate_kg_binds(o, &best)))
            err = sac__rate_search_alt(&job, (rate_alt){INFINITY, best_alt.vertex_steps}, &best_recon, &best, &best_s,
                                       &best_alt);
        if (err == SAC_OK && auto_vsteps && best.data && !(o->target_kg > 0 && sac__rate_kg_binds(o, &best)))
            err = sac__rate_search_alt(&job, (rate_alt){best_alt.cap, 1}, &best_recon, &best, &best_s, &best_alt);
        if (err == SAC_OK && auto_cap && best.data && sac__rate_kg_binds(o, &best))
            err = sac__rate_search_alt(&job, (rate_alt){SAC_RATE_KG_CAP, best_alt.vertex_steps}, &best_recon, &best,
                                       &best_s, &best_alt);
        /* The kept pass may reuse fit choices made at another step (within a factor 2); a last
         * pass choosing them afresh at its step gained too little for its time (bench/README.md,
         * "Fewer passes"). */
        if (err == SAC_OK && !best.data)
            err = sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "rate control: no grid step meets the target");
        if (err == SAC_OK) {
            memcpy(recon, best_recon, t * 3 * n * sizeof(double));
            s = best_s;
            st->kg = best.kg;
            st->sted = best.sted;
        }
    }
    if (err != SAC_OK) {
        sac__free(a, best.data);
        goto done;
    }
    pass_stats(&job, &best, st);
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
