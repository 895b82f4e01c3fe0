/* encode_frame.c - the encoder's side of an inter-coded frame of the predictive mode (the
 * decoder's is residual.c, whose steps it shares): what each vertex aims at, and its residual
 * quantized with a dead zone, in two phases (encode_frame.h). Encoder only. */
#include "predictive/encode_frame.h"

#include <math.h>
#include <stdint.h>

#include "common/alloc.h"

/* The encoder's aim for vertex v: its input position moved by part of the error its decoded
 * neighbours already carry (p->follow of their mean offset). STED measures the shape of
 * each neighbourhood, not where it lies, so an error the neighbours share costs little, and
 * following it leaves far fewer residuals to code; the part not followed keeps the drift
 * bounded (KG). Encoder only. */
static void aim(const sac_pred *p, size_t k, const double *target, double out[3])
{
    const uint32_t v = p->order[k];
    const uint32_t n0 = p->nb_start[k], n1 = p->nb_start[k + 1];
    double off[3] = {0, 0, 0};
    for (uint32_t i = n0; i < n1; i++)
        for (int r = 0; r < 3; r++) off[r] += p->cur[3 * (size_t)p->nb[i] + (size_t)r] - target[3 * (size_t)p->nb[i] + (size_t)r];
    double f = n1 > n0 ? p->follow / (double)(n1 - n0) : 0.0;
    /* never aim further than drift_max steps from the input: a hard error bound */
    const double len = f * sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]),
                 cap = p->drift_max * p->step * sac__pred_vertex_scale(p, v);
    if (len > cap) f *= cap / len;
    for (int r = 0; r < 3; r++) out[r] = target[3 * (size_t)v + (size_t)r] + f * off[r];
}
/* Phase 1 with p->refs set (encode_frame.h). */
static sac_error quantize_frame(sac_pred *p, sac_message *msg, const double *target, double dz_scale, int64_t *q)
{
    (void)sac__pred_frame_begin(p);
    /* the dead zone per local axis (tangent, tangent, normal) */
    const double dz[3] = {p->dead_zone * dz_scale, p->dead_zone * dz_scale, p->dead_zone_normal * dz_scale};
    for (size_t k = 0; k < p->n; k++) {
        const uint32_t v = p->order[k];
        double pred[3], B[9], goal[3], d[3];
        sac__pred_predict(p, k, pred);
        sac__pred_local_frame(p, v, B);
        const double vstep = p->step * sac__pred_vertex_scale(p, v);
        aim(p, k, target, goal);
        for (int r = 0; r < 3; r++) d[r] = (goal[r] - pred[r]) / vstep;
        int64_t *qk = q + 3 * k;
        for (int c = 0; c < 3; c++) {
            /* DPCM in the local frame: |error| <= dz[c] steps per local axis */
            double dd = B[c] * d[0] + B[3 + c] * d[1] + B[6 + c] * d[2];
            double rq = fabs(dd) < dz[c] ? 0.0 : floor(dd + 0.5);
            if (!(rq > -(double)Q_LIMIT && rq < (double)Q_LIMIT))
                return sac__fail(msg, SAC_ERROR_NUMERICAL, "vertex %u: prediction left the position grid", (unsigned)v);
            qk[c] = (int64_t)rq;
        }
        sac_error err = sac__pred_store(p, msg, v, pred, B, vstep, qk);
        if (err != SAC_OK) return err;
    }
    return SAC_OK;
}

sac_error sac__pred_inter_quantize(sac_pred *view, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                   double dz_scale, int64_t *q)
{
    view->refs = refs;
    sac_error err = quantize_frame(view, msg, target, dz_scale, q);
    view->refs = NULL;
    return err;
}

sac_error sac__pred_inter_code(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const uint32_t *rabs,
                               const int8_t *qs, const int64_t *q, sac_writer *w)
{
    const int set = refs->b != NULL;
    if (p->coder < 1 || refs->fresh) sac__pred_models_init(p, set);
    /* the contexts read the frame's residual sizes through p: this frame's for the call
     * (a vertex's context reads only its decoded neighbours', final once phase 1 is done) */
    uint32_t *own_rabs = p->rabs;
    int8_t *own_qs = p->qs;
    p->refs = refs, p->rabs = (uint32_t *)(uintptr_t)rabs, p->qs = (int8_t *)(uintptr_t)qs;
    sac_rc_encoder e;
    sac__rc_enc_init(&e, w);
    for (size_t k = 0; k < p->n; k++) {
        sac_eg_model *model;
        sac_rc_bit *sg[3];
        sac__pred_contexts(p, set, k, p->order[k], &model, sg);
        for (int c = 0; c < 3; c++) sac__eg_encode_signed_ctx(&e, &model[c], sg[c], q[3 * k + (size_t)c]);
    }
    sac__rc_enc_finish(&e);
    p->refs = NULL, p->rabs = own_rabs, p->qs = own_qs;
    if (sac__writer_error(w) != SAC_OK) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return SAC_OK;
}

sac_error sac__pred_inter_encode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                 double dz_scale, sac_writer *w, double *out, uint32_t *rabs_out)
{
    int64_t *q = sac__alloc(p->a, 3 * p->n + 1, sizeof *q);
    if (!q) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_error err = sac__pred_inter_quantize(p, msg, refs, target, dz_scale, q);
    if (err == SAC_OK) {
        sac__pred_frame_end(p, out, rabs_out);
        err = sac__pred_inter_code(p, msg, refs, p->rabs, p->qs, q, w);
    }
    sac__free(p->a, q);
    return err;
}
