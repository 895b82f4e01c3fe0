/* encode_frame.c - the encoder's side of an inter-coded frame of the predictive mode (the
 * decoder's is residual.c, whose steps it shares): what each vertex aims at, and its residual
 * quantized with a dead zone. Encoder only. */
#include "predictive/state.h"

#include <math.h>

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
/* Encodes target from p->refs, the dead zone scaled by dz_scale. */
static sac_error encode_frame(sac_pred *p, sac_message *msg, sac_rc_encoder *enc, const double *target, double dz_scale)
{
    const int set = sac__pred_frame_begin(p);
    /* the dead zone per local axis (tangent, tangent, normal) */
    const double dz[3] = {p->dead_zone * dz_scale, p->dead_zone * dz_scale, p->dead_zone_normal * dz_scale};
    for (size_t k = 0; k < p->n; k++) {
        const uint32_t v = p->order[k];
        double pred[3], B[9], goal[3], d[3];
        sac__pred_predict(p, k, pred);
        sac__pred_local_frame(p, v, B);
        const double vstep = p->step * sac__pred_vertex_scale(p, v);
        sac_eg_model *model;
        sac_rc_bit *sg[3];
        sac__pred_contexts(p, set, k, v, &model, sg);
        aim(p, k, target, goal);
        for (int r = 0; r < 3; r++) d[r] = (goal[r] - pred[r]) / vstep;
        int64_t q[3];
        for (int c = 0; c < 3; c++) {
            /* DPCM in the local frame: |error| <= dz[c] steps per local axis */
            double dd = B[c] * d[0] + B[3 + c] * d[1] + B[6 + c] * d[2];
            double rq = fabs(dd) < dz[c] ? 0.0 : floor(dd + 0.5);
            if (!(rq > -(double)Q_LIMIT && rq < (double)Q_LIMIT))
                return sac__fail(msg, SAC_ERROR_NUMERICAL, "vertex %u: prediction left the position grid", (unsigned)v);
            q[c] = (int64_t)rq;
            sac__eg_encode_signed_ctx(enc, &model[c], sg[c], q[c]);
        }
        sac_error err = sac__pred_store(p, msg, v, pred, B, vstep, q);
        if (err != SAC_OK) return err;
    }
    return SAC_OK;
}

sac_error sac__pred_inter_encode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                 double dz_scale, sac_writer *w, double *out, uint32_t *rabs_out)
{
    sac_rc_encoder e;
    sac__rc_enc_init(&e, w);
    p->refs = refs;
    sac_error err = encode_frame(p, msg, &e, target, dz_scale);
    if (err == SAC_OK) sac__pred_frame_end(p, out, rabs_out);
    p->refs = NULL;
    sac__rc_enc_finish(&e);
    if (err == SAC_OK && sac__writer_error(w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return err;
}
