/* decoder_state.h - what a sac_decoder holds, shared by the codec's decoder files: decoder.c
 * (framing, entry points, the post-filter's output) and pred_segment.c (the predictive mode's
 * segments: which frames to decode, from what, on the context's pool). Nothing outside
 * codec/ includes it. */
#ifndef SAC_CODEC_DECODER_STATE_H
#define SAC_CODEC_DECODER_STATE_H

#include "backend/context.h"
#include "codec/format.h"
#include "predictive/predictive.h"
#include "predictive/gop.h"
#include "predictive/postfilter.h"
#include "predictive/batch.h"

struct sac_decoder {
    sac_context *ctx;
    const sac_allocator *a;
    sac_message msg;
    uint8_t *data;
    size_t size;
    sac_header h;
    sac_stream_info info;
    uint32_t *faces;
    uint32_t *ids;         /* predictive mode, connectivity 2: each decoded vertex's input index (else NULL) */
    double *pos0;          /* M'_0 */
    double *prev, *cur;    /* the last decoded frame, and scratch */
    size_t *offset;        /* nframes: where frame i's section starts (i >= 1) */
    size_t available;      /* frames 0 .. available-1 have intact sections */
    sac_error damage;      /* why frame `available` cannot be decoded (SAC_OK: none) */
    char damage_text[SAC_MESSAGE_MAX];
    size_t next;           /* frame the next sac_decoder_next_frame returns */
    size_t decoded;        /* frame held in prev + 1 (0: none) */
    struct sac_session *s;        /* paper mode */
    sac_pred *pred;        /* predictive mode */
    double grid_origin[3], grid_step;
    int fits;              /* predictive mode: inter-coded frames carry a fit byte */
    double intra_step;     /* predictive mode: frame 0's and the I-frames' grid step */
    /* predictive mode: the coding plan (predictive/gop.h) and the decoded frames of the segment
     * seg_a .. seg_b around the frame asked for: slot i holds frame seg_a + i, with its
     * residual sizes; hist holds the anchors before seg_a along the anchor chain, nearest
     * first (a P-frame's second reference, and the further references), hist_n of
     * them, entry j in hist slot (hist_head + j) % hist_cap. */
    unsigned gop;
    sac_gop_entry *plan;
    uint32_t *plan_pos;
    double *slot, *hist;
    uint32_t *hist_frame;
    size_t hist_cap, hist_n, hist_head;
    unsigned more;         /* the further references a frame may mix in (GRID) */
    uint32_t *slot_rabs;
    uint8_t *slot_done;
    size_t seg_a, seg_b;
    int seg_valid;
    size_t intact;
    sac_postfilter *pf;    /* the post-filter (NULL: the stream has none) */
    unsigned filter;       /* its passes */
    int filter_off;        /* sac_decoder_set_postfilter(dec, 0): the frames as decoded */
    double *filt;          /* the output of the segment filt_a .. filt_b, frame filt_a + 1 first */
    size_t filt_a, filt_b;
    int filt_valid;
    /* predictive mode, the two passes (predictive/batch.h): per slot its pass-1 arrays; the
     * batch's tasks; per pool thread a normals scratch. With more than one thread the
     * decoder decodes whole segments, and slot gop + 1 holds the next segment's anchor,
     * decoded ahead with the segment's B-frames (ahead_frame; 0: none), its model set as it
     * was before in ahead_models (restored if it fails). */
    size_t slots;
    int8_t *slot_qs;
    int64_t *slot_q;
    struct sac_pred_task *tasks;
    sac_pred_device dev;   /* pass 2 on the context's device (dev.st NULL: on the C path) */
    char backend[SAC_MESSAGE_MAX + 16]; /* sac_decoder_backend's answer */
    double *normal;
    unsigned threads;
    size_t ahead_frame;
    void *ahead_models;
};

/* Predictive mode: whether the frames returned go through the stream's post-filter. */
static inline int sac__dec_filtering(const sac_decoder *d) { return d->pf && !d->filter_off; }

/* Predictive mode: slot i's decoded frame (frame seg_a + i; slot gop + 1: the anchor decoded ahead). */
static inline double *sac__dec_slot_pos(sac_decoder *d, size_t i) { return d->slot + i * 3 * (size_t)d->h.nverts; }

/* Predictive mode, after open: the slots' pass-1 arrays, the tasks and the scratch, sized by
 * the context's pool (SAC_ERROR_OUT_OF_MEMORY). */
sac_error sac__dec_pred_alloc(sac_decoder *d, sac_message *msg);
void sac__dec_pred_free(sac_decoder *d);
/* Predictive mode: decodes frame f (f >= 1) and what it needs, and returns where it lies. */
sac_error sac__dec_pred_frame(sac_decoder *d, size_t f, const double **out);
/* Bytes sac__dec_pred_alloc allocates for a stream of n vertices, gop, on threads threads. */
size_t sac__dec_pred_alloc_bytes(size_t n, unsigned gop, unsigned threads);

#endif
