/* pframe.c - one P-frame of the paper's mode (section 3.7, steps 3a-3f).
 *
 * Payload: frame index, 9 x (min, max) as f32, then one range-coded block: the anchor
 * deltas on the position grid (adaptive Exp-Golomb, a context set per axis) followed, with
 * entropy coding on, by the 9 x l descriptors as q-bit symbols (one adaptive context set
 * per field); with it off, the descriptors follow the block packed at q bits each.
 * Encoder and decoder restore the frame through the same function (restore_frame), so the
 * encoder's closed loop sees exactly what a decoder will. */
#include <math.h>
#include <string.h>

#include "paper/session.h"
#include "coding/bitpack.h"
#include "coding/quantize.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"
#include "geometry/fields.h"

#define SAC_UINT_TREE_BITS 10

/* min rounded down and max rounded up to f32, so every value stays inside the stored range */
static void f32_range(const double *v, size_t n, float *mn, float *mx)
{
    double lo, hi;
    sac__minmax(v, n, &lo, &hi);
    float flo = (float)lo, fhi = (float)hi;
    if ((double)flo > lo) flo = nextafterf(flo, -INFINITY);
    if ((double)fhi < hi) fhi = nextafterf(fhi, INFINITY);
    *mn = flo;
    *mx = fhi;
}

static void anchor_targets(const sac_session *s, const int64_t *q, double *pos)
{
    for (size_t c = 0; c < s->topo->ncomponents; c++)
        for (int k = 0; k < 3; k++) pos[3 * c + (size_t)k] = s->grid_min[k] + (double)q[3 * c + (size_t)k] * s->grid_step;
}

/* Steps 3e-3f: descriptors -> fields -> J~ -> least squares. */
static sac_error restore_frame(sac_session *s, sac_message *msg, const uint32_t *qk, const float *mn,
                               const float *mx, const int64_t *anchor_q, const double *prev, double *out)
{
    const size_t l = s->basis.l, m = s->h.ntris;
    double t = sac__now();
    for (int f = 0; f < SAC_NFIELDS; f++)
        sac__dequantize_minmax(qk + (size_t)f * l, l, s->h.bits, mn[f], mx[f], s->desc + (size_t)f * l);
    sac_error e = s->be->paper_reconstruct(s->be_state, msg, s->desc, s->fields);
    if (e != SAC_OK) return e;
    sac__gradients_from_fields(m, s->fields, (s->h.flags & SAC_FLAG_POLAR) != 0, s->J);
    anchor_targets(s, anchor_q, s->anchor_pos);
    double t2 = sac__now();
    s->t_restore += t2 - t;
    sac_error err = sac__poisson_solve(s->poisson, msg, prev, s->J, s->anchor_pos, out);
    s->t_solve += sac__now() - t2;
    return err;
}

sac_error sac__pframe_encode(sac_session *s, sac_message *msg, uint32_t frame, const double *prev,
                             const double *target, sac_writer *w, double *out)
{
    const size_t l = s->basis.l, nc = s->topo->ncomponents;
    const int polar = (s->h.flags & SAC_FLAG_POLAR) != 0, entropy = (s->h.flags & SAC_FLAG_ENTROPY) != 0;
    sac_error e = s->be->paper_descriptors(s->be_state, msg, prev, target, polar, s->desc, &s->stats); /* 3a-3c */
    if (e != SAC_OK) return e;
    double t3 = sac__now();

    float mn[SAC_NFIELDS], mx[SAC_NFIELDS];                                  /* 3d */
    for (int f = 0; f < SAC_NFIELDS; f++) {
        f32_range(s->desc + (size_t)f * l, l, &mn[f], &mx[f]);
        /* descriptors grow with the mesh's size (M-inner products): beyond float32 the range
         * cannot be stored, and a decoder would refuse it */
        if (!isfinite(mn[f]) || !isfinite(mx[f]))
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "frame %u: the descriptors of field %d exceed the float32 range "
                             "of the stream (the mesh is too large or has near-degenerate triangles; scale it down)",
                             frame, f);
        sac__quantize_range(s->desc + (size_t)f * l, l, s->h.bits, mn[f], mx[f], s->qk + (size_t)f * l);
    }
    sac__put_u32(w, frame);
    for (int f = 0; f < SAC_NFIELDS; f++) {
        sac__put_f32(w, mn[f]);
        sac__put_f32(w, mx[f]);
    }
    sac_rc_encoder rc;
    sac__rc_enc_init(&rc, w);
    sac_eg_model axis[3];
    for (int k = 0; k < 3; k++) sac__eg_model_init(&axis[k]);
    for (size_t c = 0; c < nc; c++)
        for (int k = 0; k < 3; k++) {
            double x = target[3 * (size_t)s->topo->anchor[c] + (size_t)k];
            int64_t q = (int64_t)llround((x - s->grid_min[k]) / s->grid_step);
            sac__eg_encode_signed(&rc, &axis[k], q - s->anchor_q[3 * c + (size_t)k]);
            s->anchor_q[3 * c + (size_t)k] = q;
        }
    if (entropy) {
        sac_uint_model model;
        for (int f = 0; f < SAC_NFIELDS; f++) {
            sac__uint_model_init(&model, s->h.bits, SAC_UINT_TREE_BITS);
            for (size_t k = 0; k < l; k++) sac__uint_encode(&rc, &model, s->qk[(size_t)f * l + k]);
        }
        sac__rc_enc_finish(&rc);
    } else {
        sac__rc_enc_finish(&rc);
        sac_bitwriter bw;
        sac__bitw_init(&bw, w);
        for (size_t k = 0; k < SAC_NFIELDS * l; k++) sac__bitw_put(&bw, s->qk[k], s->h.bits);
        sac__bitw_flush(&bw);
    }
    s->t_code += sac__now() - t3;
    if (sac__writer_error(w) != SAC_OK) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return restore_frame(s, msg, s->qk, mn, mx, s->anchor_q, prev, out);
}

sac_error sac__pframe_decode(sac_session *s, sac_message *msg, uint32_t frame, const double *prev,
                             sac_reader *r, double *out)
{
    const size_t l = s->basis.l, nc = s->topo->ncomponents;
    double t = sac__now();
    uint32_t stored = sac__get_u32(r);
    if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "frame %u: P-frame payload too short", frame);
    if (stored != frame)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "expected frame %u, the stream holds frame %u", frame, stored);
    float mn[SAC_NFIELDS], mx[SAC_NFIELDS];
    for (int f = 0; f < SAC_NFIELDS; f++) {
        mn[f] = sac__get_f32(r);
        mx[f] = sac__get_f32(r);
        if (!isfinite(mn[f]) || !isfinite(mx[f]) || mn[f] > mx[f])
            return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "frame %u: descriptor range of field %d is invalid", frame, f);
    }
    if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "frame %u: P-frame payload too short", frame);
    sac_rc_decoder rc;
    sac__rc_dec_init(&rc, r);
    sac_eg_model axis[3];
    for (int k = 0; k < 3; k++) sac__eg_model_init(&axis[k]);
    /* The grid holds any real position within 2^40 steps of M'_0's box; beyond is damage. */
    const int64_t limit = (int64_t)1 << 40;
    for (size_t c = 0; c < nc; c++)
        for (int k = 0; k < 3; k++) {
            int64_t d = sac__eg_decode_signed(&rc, &axis[k]);
            int64_t *q = &s->anchor_q[3 * c + (size_t)k];
            if (d > limit || d < -limit || *q + d > limit || *q + d < -limit)
                return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "frame %u: anchor %zu out of range", frame, c);
            *q += d;
        }
    if (s->h.flags & SAC_FLAG_ENTROPY) {
        sac_uint_model model;
        for (int f = 0; f < SAC_NFIELDS; f++) {
            sac__uint_model_init(&model, s->h.bits, SAC_UINT_TREE_BITS);
            for (size_t k = 0; k < l; k++) s->qk[(size_t)f * l + k] = sac__uint_decode(&rc, &model);
        }
    }
    sac_error err = sac__rc_dec_status(&rc);
    if (err != SAC_OK) return sac__fail(msg, err, "frame %u: the range-coded block is %s", frame,
                                        err == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    if (!(s->h.flags & SAC_FLAG_ENTROPY)) {
        sac_bitreader br;
        sac__bitr_init(&br, r);
        for (size_t k = 0; k < SAC_NFIELDS * l; k++) s->qk[k] = sac__bitr_get(&br, s->h.bits);
        if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "frame %u: packed descriptors truncated", frame);
    }
    if (sac__reader_left(r) != 0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "frame %u: %zu unexpected bytes after the descriptors", frame,
                         sac__reader_left(r));
    s->t_code += sac__now() - t;
    return restore_frame(s, msg, s->qk, mn, mx, s->anchor_q, prev, out);
}
