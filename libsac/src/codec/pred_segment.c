/* pred_segment.c - the predictive mode's decoding of segments (predictive/gop.h): the
 * decoded frames of the segment seg_a .. seg_b in slots, the anchors before it in a history,
 * and which frames a request decodes, in batches on the context's pool
 * (predictive/batch.h). With one thread a request decodes the frames it needs one by one;
 * with more, the whole segment and the next segment's anchor at once. Both give the same
 * bits: every frame's residuals are decoded in coding order, each model set in its own. */
#include <string.h>

#include "codec/decoder_state.h"
#include "predictive/batch.h"
#include "common/alloc.h"

static uint32_t *slot_rabs(sac_decoder *d, size_t i) { return d->slot_rabs + i * (size_t)d->h.nverts; }

/* Slot sl's pass-1 arrays and output. */
static sac_pred_frame slot_frame(sac_decoder *d, size_t sl)
{
    const size_t n = d->h.nverts;
    sac_pred_frame fr = {sac__dec_slot_pos(d, sl), slot_rabs(d, sl), d->slot_qs + sl * 3 * n, d->slot_q + sl * 3 * n,
                         0, SAC_OK, SAC_OK};
    return fr;
}

/* Reads frame f's section and sets task t up to decode it from refs (NULL: intra) into slot
 * sl; a frame coded on its own is decoded here (*direct = 1). */
static sac_error pred_prepare(sac_decoder *d, size_t f, const sac_pred_refs *refs, size_t sl, sac_pred_task *t, int *direct)
{
    *direct = 0;
    if (d->plan_pos[f] >= d->intact)
        return sac__fail(&d->msg, d->damage, "decoding stopped at frame %zu: %s", f, d->damage_text);
    sac_reader r, payload;
    uint8_t type;
    sac__reader_init(&r, d->data + d->offset[f], d->size - d->offset[f]);
    sac_error err = sac__section_read(&r, &d->msg, &type, &payload);
    if (err != SAC_OK) return err;
    uint32_t stored = sac__get_u32(&payload);
    if (sac__reader_failed(&payload) || stored != f)
        return sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "expected frame %zu, the stream holds frame %u", f, stored);
    const int inter = refs || type == SAC_SECTION_RFRAME;
    unsigned fit = 0, mix = 0;
    if (inter && d->fits) {
        fit = sac__get_u8(&payload);
        mix = fit & SAC_PRED_FIT_MIX;
        fit &= ~(unsigned)SAC_PRED_FIT_MIX;
        const unsigned values = sac__pred_fit_values(d->h.version_major, d->h.version_minor);
        if (sac__reader_failed(&payload) || fit >= values)
            return sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: local fit %u (0..%u in format %u.%u)", f, fit, values - 1,
                             (unsigned)d->h.version_major, (unsigned)d->h.version_minor);
        if (mix && !(refs && refs->nmore))
            return sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: its fit byte mixes further references it has none of", f);
    }
    if (!inter) {
        *direct = 1;
        memset(slot_rabs(d, sl), 0, d->h.nverts * sizeof(uint32_t));
        err = sac__pred_intra_decode(d->a, &d->msg, &payload, d->h.nverts, d->h.ntris, d->faces, d->grid_origin,
                                     d->intra_step, SAC_PRED_CONN_NONE, NULL, sac__dec_slot_pos(d, sl));
        if (err == SAC_OK && sac__reader_left(&payload) != 0)
            err = sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: %zu unexpected trailing bytes", f, sac__reader_left(&payload));
        return err;
    }
    memset(t, 0, sizeof *t);
    if (!refs) { /* a random-access frame from frame 0 */
        t->refs.a = d->pos0;
        t->refs.fresh = 1;
    } else {
        t->refs = *refs;
        if (!mix) t->refs.nmore = 0;
    }
    t->refs.fit = fit;
    t->payload = payload;
    t->fr = slot_frame(d, sl);
    return SAC_OK;
}

/* After a task of frame f ran: its status (the message in d->msg). */
static sac_error pred_finish(sac_decoder *d, size_t f, sac_pred_task *t)
{
    sac_error err = sac__pred_frame_status(d->pred, &d->msg, &t->fr, t->built);
    if (err == SAC_OK && sac__reader_left(&t->payload) != 0)
        err = sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: %zu unexpected trailing bytes", f, sac__reader_left(&t->payload));
    if (d->plan[d->plan_pos[f]].kind == SAC_GOP_INTRA) /* a random-access frame: no residual sizes to refer to */
        memset(t->fr.rabs, 0, d->h.nverts * sizeof(uint32_t));
    return err;
}

/* Reads and decodes frame f from refs (NULL: intra) into slot sl, on the caller's thread. */
static sac_error pred_decode_frame(sac_decoder *d, size_t f, const sac_pred_refs *refs, size_t sl)
{
    sac_pred_task *t = &d->tasks[0];
    int direct;
    sac_error err = pred_prepare(d, f, refs, sl, t, &direct);
    if (err != SAC_OK || direct) return err;
    sac__pred_decode_batch(d->pred, NULL, &d->dev, t, 1, d->h.nverts, d->normal);
    return pred_finish(d, f, t);
}

/* Predictive mode: where decoded frame x lies, in the segment's slots (done, or pending in
 * the batch being planned) or the anchor history; NULL if the decoder does not hold it. */
static const double *held_frame(sac_decoder *d, uint32_t x)
{
    if (d->seg_valid && x >= d->seg_a && x <= d->seg_b && d->slot_done[x - d->seg_a]) return sac__dec_slot_pos(d, x - d->seg_a);
    for (size_t j = 0; j < d->hist_n; j++) {
        const size_t hs = (d->hist_head + j) % d->hist_cap;
        if (d->hist_frame[hs] == x) return d->hist + hs * 3 * (size_t)d->h.nverts;
    }
    return NULL;
}

/* Predictive mode: anchor slot 0 (frame seg_a) becomes the nearest entry of the history. */
static void hist_push(sac_decoder *d)
{
    d->hist_head = (d->hist_head + d->hist_cap - 1) % d->hist_cap;
    memcpy(d->hist + d->hist_head * 3 * (size_t)d->h.nverts, sac__dec_slot_pos(d, 0), 3 * (size_t)d->h.nverts * sizeof(double));
    d->hist_frame[d->hist_head] = (uint32_t)d->seg_a;
    if (d->hist_n < d->hist_cap) d->hist_n++;
}

/* What inter-coded plan entry e is predicted from (its slots' frames held or pending); ra is
 * the slot of e's reference a. */
static sac_error pred_entry_refs(sac_decoder *d, const sac_gop_entry *e, size_t ra, sac_pred_refs *r)
{
    const size_t a = d->seg_a;
    const double *a2 = e->ref_a2 != SAC_GOP_NONE ? held_frame(d, e->ref_a2) : NULL;
    if (e->ref_a2 != SAC_GOP_NONE && !a2)
        return sac__fail(&d->msg, SAC_ERROR_INTERNAL, "frame %u: its second reference is not decoded", (unsigned)e->frame);
    memset(r, 0, sizeof *r);
    r->a = sac__dec_slot_pos(d, ra);
    r->rabs_a = sac__gop_is_intra(d->h.iframe_period, e->ref_a) ? NULL : slot_rabs(d, ra);
    r->a2 = a2;
    r->fresh = sac__gop_fresh_models(e, d->h.iframe_period);
    if (e->kind == SAC_GOP_B) {
        r->b = sac__dec_slot_pos(d, e->ref_b - a);
        r->alpha = (double)(e->frame - e->ref_a) / (double)(e->ref_b - e->ref_a);
    }
    uint32_t more[SAC_PRED_MORE_MAX];
    r->nmore = (unsigned)sac__gop_more_refs(d->plan, d->plan_pos, e, d->more, more);
    for (unsigned j = 0; j < r->nmore; j++)
        if (!(r->more[j] = held_frame(d, more[j])))
            return sac__fail(&d->msg, SAC_ERROR_INTERNAL, "frame %u: its reference %u is not decoded", (unsigned)e->frame,
                             (unsigned)more[j]);
    return SAC_OK;
}

/* Predictive mode: decodes plan entry e into slot sl of the current segment. */
static sac_error pred_decode_entry(sac_decoder *d, const sac_gop_entry *e, size_t sl)
{
    if (e->kind == SAC_GOP_INTRA) return pred_decode_frame(d, e->frame, NULL, sl);
    sac_pred_refs r;
    sac_error err = pred_entry_refs(d, e, e->ref_a - d->seg_a, &r);
    return err != SAC_OK ? err : pred_decode_frame(d, e->frame, &r, sl);
}

/* Predictive mode: makes anchor a slot 0, with the anchors before it in hist: from the segment
 * held when it ends at a (playback; the segment's own anchor b may have been decoded ahead),
 * else from the I-frame at or before a, anchor by anchor. */
static sac_error pred_enter_segment(sac_decoder *d, size_t a, size_t b)
{
    const size_t n3 = 3 * (size_t)d->h.nverts, n = d->h.nverts;
    sac_error err = SAC_OK;
    if (!(d->seg_valid && d->seg_a == a)) {
        size_t ahead = 0;
        if (d->seg_valid && d->seg_b == a && d->slot_done[a - d->seg_a]) {
            hist_push(d);
            memmove(sac__dec_slot_pos(d, 0), sac__dec_slot_pos(d, a - d->seg_a), n3 * sizeof(double));
            memmove(slot_rabs(d, 0), slot_rabs(d, a - d->seg_a), n * sizeof(uint32_t));
            ahead = d->ahead_frame;
        } else {
            const unsigned K = d->h.iframe_period;
            size_t s = K ? a / K * K : 0;
            d->seg_valid = 0;
            d->hist_n = 0;
            d->ahead_frame = 0;
            if (s == 0) {
                memcpy(sac__dec_slot_pos(d, 0), d->pos0, n3 * sizeof(double));
                memset(slot_rabs(d, 0), 0, n * sizeof(uint32_t));
            } else if ((err = pred_decode_frame(d, s, NULL, 0)) != SAC_OK) {
                return err;
            }
            d->seg_a = s;
            while (d->seg_a < a) { /* the next anchor, into slot 1, then shift */
                const sac_gop_entry *e = &d->plan[d->plan_pos[d->seg_a + 1]];
                const size_t next = e->seg_b;
                if ((err = pred_decode_entry(d, &d->plan[d->plan_pos[next]], 1)) != SAC_OK) return err;
                hist_push(d);
                memcpy(sac__dec_slot_pos(d, 0), sac__dec_slot_pos(d, 1), n3 * sizeof(double));
                memcpy(slot_rabs(d, 0), slot_rabs(d, 1), n * sizeof(uint32_t));
                d->seg_a = next;
            }
        }
        memset(d->slot_done, 0, d->slots);
        d->slot_done[0] = 1;
        d->filt_valid = 0;
        d->ahead_frame = 0;
        if (ahead && ahead == b) { /* the anchor decoded ahead with the last segment */
            memcpy(sac__dec_slot_pos(d, b - a), sac__dec_slot_pos(d, d->gop + 1), n3 * sizeof(double));
            memcpy(slot_rabs(d, b - a), slot_rabs(d, d->gop + 1), n * sizeof(uint32_t));
            d->slot_done[b - a] = 1;
        }
    }
    d->seg_a = a;
    d->seg_b = b;
    d->seg_valid = 1;
    return SAC_OK;
}

/* Plans entry e (into slot sl, or the ahead slot) as task t; a frame coded on its own is
 * decoded now. Returns SAC_OK and *planned = 1 for a task, 0 for a decoded frame. */
static sac_error plan_entry(sac_decoder *d, const sac_gop_entry *e, size_t sl, sac_pred_task *t, int *planned)
{
    int direct = 0;
    sac_pred_refs r;
    sac_error err = e->kind == SAC_GOP_INTRA ? SAC_OK : pred_entry_refs(d, e, e->ref_a - d->seg_a, &r);
    if (err == SAC_OK) err = pred_prepare(d, e->frame, e->kind == SAC_GOP_INTRA ? NULL : &r, sl, t, &direct);
    *planned = err == SAC_OK && !direct;
    return err;
}

/* The next segment's anchor, when it is a P-frame with an intact section: it depends on this
 * segment's anchor and the history only, so it decodes with this segment's B-frames. */
static const sac_gop_entry *ahead_entry(sac_decoder *d)
{
    const size_t i = d->plan_pos[d->seg_b] + (d->seg_b - d->seg_a);
    if (d->slots <= (size_t)d->gop + 1 || i >= d->h.nframes || i >= d->intact || d->ahead_frame) return NULL;
    const sac_gop_entry *e = &d->plan[i];
    return e->kind == SAC_GOP_P && e->ref_a == d->seg_b && e->frame < d->available ? e : NULL;
}

/* Decodes the entries [from, last] of the current segment (coding order) that are not done,
 * in one batch, with the next segment's anchor when ahead. */
static sac_error pred_batch(sac_decoder *d, size_t from, size_t last, int ahead)
{
    size_t c = 0, frames[SAC_PRED_BATCH_MAX];
    sac_error err = SAC_OK;
    for (size_t i = from; i <= last && err == SAC_OK; i++) {
        const size_t sl = d->plan[i].frame - d->seg_a;
        int planned;
        if (d->slot_done[sl]) continue;
        err = plan_entry(d, &d->plan[i], sl, &d->tasks[c], &planned);
        if (err == SAC_OK) d->slot_done[sl] = planned ? 2 : 1; /* 2: pending, held for the tasks after it */
        if (planned) frames[c++] = d->plan[i].frame;
    }
    const sac_gop_entry *e = err == SAC_OK && ahead ? ahead_entry(d) : NULL;
    if (e) {
        int planned = 0;
        sac_message keep = d->msg; /* a frame ahead that fails says so when it is asked for */
        if (plan_entry(d, e, (size_t)d->gop + 1, &d->tasks[c], &planned) == SAC_OK && planned) {
            d->tasks[c].models = d->ahead_models;
            frames[c++] = e->frame;
        } else {
            e = NULL;
        }
        d->msg = keep;
    }
    const size_t ran = c ? sac__pred_decode_batch(d->pred, d->ctx->pool, &d->dev, d->tasks, c, d->h.nverts, d->normal) : 0;
    sac_error first = SAC_OK;
    for (size_t j = 0; j < c; j++) {
        const int is_ahead = e && j + 1 == c;
        sac_error ej = j < ran && first == SAC_OK ? pred_finish(d, frames[j], &d->tasks[j]) : SAC_ERROR_INTERNAL;
        if (is_ahead) {
            if (ej == SAC_OK) d->ahead_frame = frames[j];
            else if (j < ran) sac__pred_models_load(d->pred, 0, d->ahead_models);
        } else {
            d->slot_done[frames[j] - d->seg_a] = ej == SAC_OK;
            if (ej != SAC_OK && first == SAC_OK) first = ej;
        }
    }
    return first != SAC_OK ? first : err;
}

sac_error sac__dec_pred_frame(sac_decoder *d, size_t f, const double **out)
{
    const sac_gop_entry *e = &d->plan[d->plan_pos[f]];
    if (e->kind == SAC_GOP_INTRA) {
        /* a random-access frame: start the segment after it at it, so that a seek there
         * decodes that frame alone (the B-frames before it would need the anchor chain) */
        const size_t next = f + 1 < d->h.nframes ? d->plan[d->plan_pos[f + 1]].seg_b : f;
        sac_error err = pred_enter_segment(d, f, next);
        if (err != SAC_OK) {
            d->seg_valid = 0;
            return err;
        }
        *out = sac__dec_slot_pos(d, 0);
        return SAC_OK;
    }
    sac_error err = pred_enter_segment(d, e->seg_a, e->seg_b);
    if (err != SAC_OK) {
        d->seg_valid = 0;
        return err;
    }
    /* the segment's entries are contiguous in coding order, its anchor first; the post-filter
     * needs them all, and so do the pool's threads to share them */
    const int whole = sac__dec_filtering(d) || d->threads > 1;
    const size_t from = d->plan_pos[e->seg_b], last = whole ? from + (e->seg_b - e->seg_a) - 1 : d->plan_pos[f];
    if (d->threads > 1) {
        err = pred_batch(d, from, last, 1);
    } else {
        for (size_t i = from; i <= last && err == SAC_OK; i++) {
            const size_t sl = d->plan[i].frame - d->seg_a;
            if (!d->slot_done[sl] && (err = pred_decode_entry(d, &d->plan[i], sl)) == SAC_OK) d->slot_done[sl] = 1;
        }
    }
    if (err != SAC_OK) return err;
    *out = sac__dec_slot_pos(d, f - d->seg_a);
    return SAC_OK;
}

size_t sac__dec_pred_alloc_bytes(size_t n, unsigned gop, unsigned threads)
{
    const size_t slots = (size_t)gop + (threads > 1 ? 2 : 1);
    return slots * (3 * n * (sizeof(int8_t) + sizeof(int64_t)) + 1) + (threads > 1 ? 1 : 0) * sac__pred_models_bytes() +
           slots * sizeof(sac_pred_task) + (size_t)threads * 3 * n * sizeof(double);
}

sac_error sac__dec_pred_alloc(sac_decoder *d, sac_message *msg)
{
    const size_t n = d->h.nverts;
    d->threads = sac__pool_threads(d->ctx->pool);
    d->slots = (size_t)d->gop + (d->threads > 1 ? 2 : 1);
    d->slot_qs = sac__alloc(d->a, d->slots * 3 * n + 1, sizeof *d->slot_qs);
    d->slot_q = sac__alloc(d->a, d->slots * 3 * n + 1, sizeof *d->slot_q);
    d->tasks = sac__alloc(d->a, d->slots, sizeof *d->tasks);
    d->normal = sac__alloc(d->a, (size_t)d->threads * 3 * n, sizeof *d->normal);
    d->ahead_models = d->threads > 1 ? sac__alloc(d->a, 1, sac__pred_models_bytes()) : NULL;
    if (!d->slot_qs || !d->slot_q || !d->tasks || !d->normal || (d->threads > 1 && !d->ahead_models))
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for decoding on %u threads", d->threads);
    return SAC_OK;
}

void sac__dec_pred_free(sac_decoder *d)
{
    sac__free(d->a, d->slot_qs);
    sac__free(d->a, d->slot_q);
    sac__free(d->a, d->tasks);
    sac__free(d->a, d->normal);
    sac__free(d->a, d->ahead_models);
}
