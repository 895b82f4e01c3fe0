/* gop.h - the predictive mode's frame structure: which frames are anchors (I or P) and
 * which are B-frames, the order they are coded in, and what each one is predicted from.
 *
 * Anchors: frame 0, every multiple of the group size G, every I-frame (multiples of the
 * I-frame period K) and the last frame. An anchor is predicted from the anchor before it
 * (a P-frame) or coded on its own (frame 0 and I-frames). The frames between two anchors are
 * B-frames, coded after the later anchor in bisection order: the middle frame from the two
 * anchors, then each half in turn (left first), so every B-frame has both of its references
 * decoded, one before it and one after. G = 1 is the P-only structure. The
 * encoder and the decoder both derive the plan from (t, G, K): the stream never stores it. */
#ifndef SAC_CODEC_GOP_H
#define SAC_CODEC_GOP_H

#include <stddef.h>
#include <stdint.h>

#define SAC_GOP_MAX 64 /* the largest group size a stream may declare */
#define SAC_GOP_NONE UINT32_MAX

typedef enum { SAC_GOP_INTRA = 0, SAC_GOP_P = 1, SAC_GOP_B = 2 } sac_gop_kind;

typedef struct sac_gop_entry {
    uint32_t frame;   /* the frame this entry codes */
    uint8_t kind;     /* sac_gop_kind */
    uint32_t ref_a;   /* P: the anchor before; B: the reference before (else SAC_GOP_NONE) */
    uint32_t ref_b;   /* B: the reference after (else SAC_GOP_NONE) */
    uint32_t ref_a2;  /* P: the anchor before ref_a, when ref_a is itself a P-frame (else NONE) */
    uint32_t seg_a;   /* the anchors that bracket this frame's segment: seg_a < frame <= seg_b */
    uint32_t seg_b;   /* (frame 0: both 0) */
} sac_gop_entry;

/* Fills plan[0..t-1] in coding order (plan[0] is frame 0) and pos[f] = the index of frame f
 * in that order (pos may be NULL). gop >= 1; iframe_period 0 = frame 0 only. */
void sac__gop_plan(size_t t, unsigned gop, unsigned iframe_period, sac_gop_entry *plan, uint32_t *pos);

/* Whether frame f is coded on its own (frame 0, and the I-frames). */
int sac__gop_is_intra(unsigned iframe_period, size_t f);


/* Whether the residual coder's models start afresh at entry e (P-frames whose
 * reference is coded on its own, and each segment's first B-frame, the one between its two
 * anchors), so that a decoder that seeks decodes every frame from the same model state as
 * the encoder: it walks the anchor chain from an I-frame and a segment's entries in order. */
int sac__gop_fresh_models(const sac_gop_entry *e, unsigned iframe_period);

/* Whether entry e is a B-frame that no frame refers to: in bisection order, one whose two
 * references are the frames next to it (the encoder affords such frames a wider dead zone). */
int sac__gop_is_leaf(const sac_gop_entry *e);

/* The further references of entry e beside ref_a (and ref_b), nearest first, at
 * most max of them, into out; returns how many. A P-frame's: the anchors before ref_a along the
 * chain of P-frames, back to (and with) the frame coded on its own that starts it. A B-frame's
 * that some frame refers to: its segment's anchors where they are not ref_a and ref_b, then the
 * anchors before seg_a as for a P-frame. Leaves and frames coded on their own: none. A decoder
 * that seeks holds them all: it walks the anchor chain from an I-frame. plan and pos as from
 * sac__gop_plan. */
size_t sac__gop_more_refs(const sac_gop_entry *plan, const uint32_t *pos, const sac_gop_entry *e, size_t max,
                          uint32_t *out);

/* Whether frame f (0 <= f < t) is an anchor. */
int sac__gop_is_anchor(size_t t, unsigned gop, unsigned iframe_period, size_t f);

#endif
