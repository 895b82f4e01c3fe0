/* iframe.c - I-frames after frame 0 (random access, section 3.1): the frame's positions
 * on the position grid of M'_0, each coordinate coded as its delta from the previous
 * vertex's (adaptive Exp-Golomb, one context set per axis). Lossy by at most half a grid
 * step; the P-frames after it chain from the decoded positions, as after frame 0. */
#include <math.h>

#include "paper/session.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"

void sac__session_reset_anchors(sac_session *s, const double *pos)
{
    for (size_t c = 0; c < s->topo->ncomponents; c++)
        for (int k = 0; k < 3; k++)
            s->anchor_q[3 * c + (size_t)k] =
                (int64_t)llround((pos[3 * (size_t)s->topo->anchor[c] + (size_t)k] - s->grid_min[k]) / s->grid_step);
}

sac_error sac__iframe_encode(sac_session *s, sac_message *msg, uint32_t frame, const double *target,
                             sac_writer *w, double *out)
{
    sac__put_u32(w, frame);
    sac_rc_encoder rc;
    sac__rc_enc_init(&rc, w);
    sac_eg_model axis[3];
    int64_t last[3] = {0, 0, 0};
    for (int k = 0; k < 3; k++) sac__eg_model_init(&axis[k]);
    for (size_t i = 0; i < s->h.nverts; i++)
        for (int k = 0; k < 3; k++) {
            int64_t q = (int64_t)llround((target[3 * i + (size_t)k] - s->grid_min[k]) / s->grid_step);
            sac__eg_encode_signed(&rc, &axis[k], q - last[k]);
            last[k] = q;
            out[3 * i + (size_t)k] = s->grid_min[k] + (double)q * s->grid_step;
        }
    sac__rc_enc_finish(&rc);
    if (sac__writer_error(w) != SAC_OK) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac__session_reset_anchors(s, out);
    return SAC_OK;
}

sac_error sac__iframe_decode(sac_session *s, sac_message *msg, uint32_t frame, sac_reader *r, double *out)
{
    uint32_t stored = sac__get_u32(r);
    if (sac__reader_failed(r) || stored != frame)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "expected I-frame %u, the stream holds frame %u", frame, stored);
    sac_rc_decoder rc;
    sac__rc_dec_init(&rc, r);
    sac_eg_model axis[3];
    int64_t last[3] = {0, 0, 0};
    const int64_t limit = (int64_t)1 << 40;
    for (int k = 0; k < 3; k++) sac__eg_model_init(&axis[k]);
    for (size_t i = 0; i < s->h.nverts; i++)
        for (int k = 0; k < 3; k++) {
            int64_t d = sac__eg_decode_signed(&rc, &axis[k]);
            if (d > limit || d < -limit || last[k] + d > limit || last[k] + d < -limit)
                return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "I-frame %u: vertex %zu out of range", frame, i);
            last[k] += d;
            out[3 * i + (size_t)k] = s->grid_min[k] + (double)last[k] * s->grid_step;
        }
    sac_error err = sac__rc_dec_status(&rc);
    if (err != SAC_OK) return sac__fail(msg, err, "I-frame %u is %s", frame, err == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    if (sac__reader_left(r) != 0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "I-frame %u: %zu unexpected trailing bytes", frame, sac__reader_left(r));
    sac__session_reset_anchors(s, out);
    return SAC_OK;
}
