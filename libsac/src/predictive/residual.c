/* residual.c - an inter-coded frame of the predictive mode: each vertex's residual against
 * its prediction, in its local frame, on the grid, range-coded with contexts from the decoded
 * neighbours' residuals (predictive.h). */
#include "predictive/state.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/normals.h"

void sac__pred_models_init(sac_pred *p, int set)
{
    for (int c = 0; c < NCTX; c++)
        for (int r = 0; r < 3; r++) sac__eg_model_init(&p->model[set][c][r]);
    sac__rc_bits_init(&p->sign[set][0][0], sizeof p->sign[set] / sizeof(sac_rc_bit));
}

size_t sac__pred_models_bytes(void) { return sizeof ((sac_pred *)0)->model[0] + sizeof ((sac_pred *)0)->sign[0]; }

void sac__pred_models_save(const sac_pred *p, int bframe, void *buf)
{
    memcpy(buf, p->model[bframe != 0], sizeof p->model[0]);
    memcpy((char *)buf + sizeof p->model[0], p->sign[bframe != 0], sizeof p->sign[0]);
}

void sac__pred_models_load(sac_pred *p, int bframe, const void *buf)
{
    memcpy(p->model[bframe != 0], buf, sizeof p->model[0]);
    memcpy(p->sign[bframe != 0], (const char *)buf + sizeof p->model[0], sizeof p->sign[0]);
}

static unsigned bucket_nb(uint32_t sum, uint32_t count)
{
    if (count == 0) return NB_BUCKETS - 1;
    /* mean |r| (summed over axes) of the neighbours, in quarter steps */
    uint32_t q = 4 * sum / count;
    return q == 0 ? 0 : q <= 4 ? 1 : q <= 8 ? 2 : q <= 20 ? 3 : 4;
}

static unsigned bucket_prev(uint32_t r) { return r == 0 ? 0 : r <= 2 ? 1 : 2; }

/* Starts an inter-coded frame from p->refs: the model set (0: P-frames and RFRAMEs, 1:
 * B-frames) afresh where the coder says so, and the reference frame's normals. */
int sac__pred_frame_begin(sac_pred *p)
{
    const int set = p->refs->b != NULL;
    if (p->coder < 1 || p->refs->fresh) sac__pred_models_init(p, set);
    sac__vertex_normals(p->n, p->m, p->faces, p->refs->a, p->normal);
    return set;
}

void sac__pred_contexts(sac_pred *p, int set, size_t k, uint32_t v, sac_eg_model **model, sac_rc_bit *sg[3])
{
    const uint32_t *rabs_ref = p->refs->rabs_a;
    const int coder1 = p->coder >= 1;
    uint32_t sum = 0, cnt = 0;
    for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1]; i++, cnt++) sum += p->rabs[p->nb[i]];
    const unsigned ctx = bucket_nb(sum, cnt) * PREV_BUCKETS + bucket_prev(rabs_ref ? rabs_ref[v] : 0);
    *model = p->model[set][ctx];
    /* coder 1: a residual's sign is coded in the context of the sum of its decoded
     * neighbours' on the same axis (clamped): the prediction's error is smooth over the
     * surface, and the signs of neighbouring residuals agree */
    for (int c = 0; c < 3; c++) {
        int ss = 0;
        for (uint32_t i = p->nb_start[k]; coder1 && i < p->nb_start[k + 1]; i++) ss += p->qs[3 * (size_t)p->nb[i] + (size_t)c];
        sg[c] = coder1 ? &p->sign[set][c][ss <= -2 ? 0 : ss == -1 ? 1 : ss == 0 ? 2 : ss == 1 ? 3 : 4] : &p->model[set][ctx][c].sign;
    }
}

sac_error sac__pred_store(sac_pred *p, sac_message *msg, uint32_t v, const double pred[3], const double B[9], double vstep,
                          const int64_t q[3])
{
    uint32_t rsum = 0;
    for (int r = 0; r < 3; r++) {
        double x = pred[r] + vstep * (B[3 * r] * (double)q[0] + B[3 * r + 1] * (double)q[1] + B[3 * r + 2] * (double)q[2]);
        if (!isfinite(x)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "vertex %u: position not finite", (unsigned)v);
        int64_t ad = q[r] < 0 ? -q[r] : q[r];
        rsum += ad > 1000000 ? 1000000u : (uint32_t)ad;
        p->cur[3 * (size_t)v + (size_t)r] = x;
        p->qs[3 * (size_t)v + (size_t)r] = (int8_t)(q[r] > 1 ? 2 : q[r] < -1 ? -2 : q[r]);
    }
    p->rabs[v] = rsum;
    return SAC_OK;
}

void sac__pred_frame_end(const sac_pred *p, double *out, uint32_t *rabs_out)
{
    memcpy(out, p->cur, 3 * p->n * sizeof(double));
    if (rabs_out) memcpy(rabs_out, p->rabs, p->n * sizeof *rabs_out);
}

void sac__pred_residuals_decode(sac_pred *p, const sac_pred_refs *refs, sac_reader *r, sac_pred_frame *fr)
{
    sac_rc_decoder dec;
    sac__rc_dec_init(&dec, r);
    const int set = refs->b != NULL;
    if (p->coder < 1 || refs->fresh) sac__pred_models_init(p, set);
    /* the contexts read p's frame state: this frame's arrays for the pass */
    uint32_t *rabs = p->rabs;
    int8_t *qs = p->qs;
    p->refs = refs, p->rabs = fr->rabs, p->qs = fr->qs;
    fr->count = p->n;
    fr->err = SAC_OK;
    for (size_t k = 0; k < p->n && fr->err == SAC_OK; k++) {
        const uint32_t v = p->order[k];
        sac_eg_model *model;
        sac_rc_bit *sg[3];
        sac__pred_contexts(p, set, k, v, &model, sg);
        int64_t *q = fr->q + 3 * k;
        uint32_t rsum = 0;
        for (int c = 0; c < 3; c++) {
            q[c] = sac__eg_decode_signed_ctx(&dec, &model[c], sg[c]);
            if (q[c] > Q_LIMIT || q[c] < -Q_LIMIT) {
                fr->count = k;
                fr->err = SAC_ERROR_CORRUPT_STREAM;
                break;
            }
            const int64_t ad = q[c] < 0 ? -q[c] : q[c];
            rsum += ad > 1000000 ? 1000000u : (uint32_t)ad;
            fr->qs[3 * (size_t)v + (size_t)c] = (int8_t)(q[c] > 1 ? 2 : q[c] < -1 ? -2 : q[c]);
        }
        fr->rabs[v] = rsum;
    }
    p->refs = NULL, p->rabs = rabs, p->qs = qs;
    fr->rc = sac__rc_dec_status(&dec);
}

size_t sac__pred_reconstruct(const sac_pred *p, const sac_pred_refs *refs, const sac_pred_frame *fr, double *normal)
{
    /* a view of p: the plan shared (read only), the frame state this frame's */
    sac_pred view = *p;
    view.refs = refs, view.cur = fr->pos, view.rabs = fr->rabs, view.qs = fr->qs, view.normal = normal;
    sac__vertex_normals(p->n, p->m, p->faces, refs->a, normal);
    for (size_t k = 0; k < fr->count; k++) {
        const uint32_t v = p->order[k];
        double pred[3], B[9];
        sac__pred_predict(&view, k, pred);
        const double vstep = p->step * sac__pred_vertex_scale(p, v);
        const int64_t *q = fr->q + 3 * k;
        double x[3];
        if ((q[0] | q[1] | q[2]) == 0 && isfinite(vstep) && pred[0] != 0 && pred[1] != 0 && pred[2] != 0 &&
            sac__pred_local_frame_finite(&view, v)) {
            /* most residuals are zero: the offset below is then a zero of some sign, which
             * leaves a non-zero pred as it is, so the frame need not be built */
            for (int r = 0; r < 3; r++) {
                x[r] = pred[r];
                if (!isfinite(x[r])) return k;
            }
        } else {
            sac__pred_local_frame(&view, v, B);
            for (int r = 0; r < 3; r++) {
                x[r] = pred[r] + vstep * (B[3 * r] * (double)q[0] + B[3 * r + 1] * (double)q[1] + B[3 * r + 2] * (double)q[2]);
                if (!isfinite(x[r])) return k;
            }
        }
        memcpy(fr->pos + 3 * (size_t)v, x, sizeof x);
    }
    return fr->count;
}

sac_error sac__pred_frame_status(const sac_pred *p, sac_message *msg, const sac_pred_frame *fr, size_t built)
{
    if (built < fr->count) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "vertex %u: position not finite", (unsigned)p->order[built]);
    if (fr->err != SAC_OK) return sac__fail(msg, fr->err, "vertex %u: residual out of range", (unsigned)p->order[fr->count]);
    if (fr->rc != SAC_OK)
        return sac__fail(msg, fr->rc, "the residual block is %s", fr->rc == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    return SAC_OK;
}
