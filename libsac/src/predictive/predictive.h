/* predictive.h - the predictive mode (SAC_MODE_PREDICTIVE, bitstream mode 1; its frame
 * structure: gop.h). Its files: plan.c (the order and each vertex's rings), predict.c (the
 * predictors), residual.c (an inter-coded frame's residuals and their contexts), aim.c and
 * encode.c (the encoder), postfilter.c (the temporal post-filter); frame 0 and I-frames are
 * coding/intra.c's.
 *
 * Traversal: one component at a time from its lowest vertex, breadth-first or
 * the vertex with the most decoded neighbours first (order.c), so every vertex
 * but a component's first has decoded neighbours when it is coded.
 * Prediction of vertex v in an inter-coded frame: the local motion that best maps v's
 * decoded 2-ring in the reference frame onto the same vertices already decoded in this
 * frame, applied to v's reference position: rigid (Kabsch), or an affine
 * map pulled toward the rigid one, as the frame's fit byte says (the encoder codes the frame
 * with each of the SAC_PRED_FITS fits and keeps the smallest). A P-frame has one reference
 * (the anchor before); a B-frame has one on each side and takes the mean of the two
 * predictions weighted by distance, which interpolates the local shape between them. A
 * frame may also mix in the anchors before its references (predict_mix): each
 * vertex's mix is fitted to its decoded 2-ring, so a pose that comes back is predicted from
 * where it was seen before. Where no fit exists, the
 * deformation gradient of a decoded neighbouring triangle carries v (Sumner's fourth vertex,
 * geometry/gradient.c); failing that v moves with its decoded neighbours (P) or is
 * interpolated (B); a component's first vertex moves with constant velocity (P).
 * Coding: DPCM. The residual x - prediction, expressed in the vertex's local frame (two
 * tangents and the normal of the reference frame), is quantized to a multiple of the step
 * (optionally the vertex's own, from its edge lengths in frame 0) with a dead
 * zone and coded per axis by adaptive Exp-Golomb, the context chosen by the size of the
 * decoded neighbours' residuals in this frame and of v's own in the reference frame;
 * with residual coder 1 the sign has contexts of its own and the models carry on
 * from frame to frame (predictive.h).
 * What the encoder aims at (aim(), encoder only): STED measures each neighbourhood's shape,
 * so the encoder follows part of the error its decoded neighbours share, within a hard cap.
 * Error bound: |decoded - input| <= drift_max + |dead zone| steps, where the dead
 * zone is 0.6 step per tangent axis and 0.75 along the normal in P-frames, 2.5 times that in
 * B-frames and 3.5 times in those no frame refers to (the encoder's dz_scale; sac.h states
 * it). Frame 0 and I-frames are snapped to a grid 2^intra_shift times
 * finer and coded spatially. */
#ifndef SAC_PREDICTIVE_PREDICTIVE_H
#define SAC_PREDICTIVE_PREDICTIVE_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"
#include "coding/intra.h"

typedef struct sac_pred sac_pred;

/* The traversal and predictor plan of a mesh, and the grid. faces must be valid; plan: GRID's
 * plan byte (SAC_PRED_PLAN_*): the vertex order and the ring weights
 * (the component links come later, from sac__pred_link). */
sac_error sac__pred_create(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                           const uint32_t *faces, const double origin[3], double step, unsigned plan,
                           sac_pred **out);
void sac__pred_destroy(sac_pred *p);
/* GRID's plan byte: what the plan of the stream's predictor holds. */
#define SAC_PRED_PLAN_LINKS 0x01 /* sac__pred_link */
#define SAC_PRED_PLAN_ORDER 0x02 /* the vertex order SAC_PRED_ORDER_MOST_DECODED, else breadth-first */
#define SAC_PRED_PLAN_NEAR 0x04  /* a ring's decoded neighbours weigh SAC_PRED_NEAR_WEIGHT times more */
#define SAC_PRED_PLAN_DIST 0x08  /* a ring vertex's weight falls with its distance from the vertex */
#define SAC_PRED_PLAN_VSTEP 0x10 /* each vertex's step follows its edge lengths (sac__pred_scale) */
#define SAC_PRED_PLAN_ALL 0x1F   /* other bits are reserved */

/* GRID's plan byte SAC_PRED_PLAN_LINKS: links each later component's first vertices to the
 * surface nearest them in frame 0 (pos0: decoded frame 0, in the coded order), for the
 * encoder and the decoder alike; once, after sac__pred_create. */
sac_error sac__pred_link(sac_pred *p, sac_message *msg, const double *pos0);
/* GRID's plan byte SAC_PRED_PLAN_VSTEP: each vertex's step in inter-coded
 * frames from the edge lengths at it in pos0 (decoded frame 0, in the coded order; see
 * predictive.c); once, after sac__pred_create, for the encoder and the decoder alike. */
sac_error sac__pred_scale(sac_pred *p, sac_message *msg, const double *pos0);
#define SAC_PRED_VSTEP_MIN 0.5
#define SAC_PRED_VSTEP_MAX 2.0

/* Frame 0 and I-frames lie on a grid 2^intra_shift times finer than the inter-coded
 * frames': their error is white and reaches every frame predicted from
 * them. The encoder's shift is sac_tuning.intra_shift; a stream may say 0..this. */
#define SAC_PRED_INTRA_SHIFT_MAX 8

/* The encoder's constants (encoder only; the decoder never sees them): how far, in steps,
 * it may follow its decoded neighbours' shared error (drift_max), how much of it (follow),
 * and the P-frames' dead zone in steps on the tangent axes and along the normal. */
void sac__pred_set_encoder(sac_pred *p, double drift_max, double follow, double dead_zone, double dead_zone_normal);

/* The residual coder (GRID's coder byte). 0: every inter-coded frame's adaptive models
 * start afresh. 1: the models carry on from one inter-coded frame to the next in coding order, one set for P-frames (along the anchor
 * chain) and one for B-frames (within a segment), refs->fresh saying where a set starts
 * afresh (predictive/gop.h); and each residual's sign has a context of its own, the decoded
 * neighbours' residuals on its axis (predictive.c). */
void sac__pred_set_coder(sac_pred *p, int coder);
/* The local fits' arithmetic of a stream of version major (geometry/local_fit.h): major 1's
 * until this is called; the encoder calls it with SAC_FORMAT_MAJOR. */
void sac__pred_set_arith(sac_pred *p, unsigned major);
#define SAC_PRED_CODER_MAX 1
/* The encoder tries several fits per frame from one state: coder 1's model set of P-frames
 * (bframe 0) or B-frames (1) saved and loaded through a buffer of sac__pred_models_bytes(). */
size_t sac__pred_models_bytes(void);
void sac__pred_models_save(const sac_pred *p, int bframe, void *buf);
void sac__pred_models_load(sac_pred *p, int bframe, const void *buf);

/* The most further references a frame's prediction mixes in (predictive/gop.h,
 * sac__gop_more_refs; the GRID section's byte says how many a stream's frames take). */
#define SAC_PRED_MORE_MAX 16
/* The fit byte's flag: the frame mixes its further references in. */
#define SAC_PRED_FIT_MIX 0x10

/* What an inter-coded frame is predicted from (all decoded frames, n x 3; see predictive/gop.h). */
typedef struct sac_pred_refs {
    const double *a;         /* P: the anchor before; B: the reference before */
    const uint32_t *rabs_a;  /* a's residual sizes (the coder's context), NULL after an intra frame */
    const double *a2;        /* P: the anchor before a when a is inter-coded (a component's first
                                vertex moves with constant velocity), else NULL */
    const double *b;         /* B: the reference after, else NULL */
    double alpha;            /* B: (f - f_a) / (f_b - f_a) */
    unsigned fit;            /* the local fit, 0 .. 2 SAC_PRED_FITS - 1 (the frame's fit byte) */
    int fresh;               /* the frame's entropy models start afresh
                                (sac__gop_fresh_models; RFRAMEs: always) */
    /* with nmore > 0 (the frame's fit byte says so) each vertex is predicted from
     * a mix of a, b and these further decoded frames (sac__gop_more_refs), its weights fitted
     * to the decoded 2-ring (predictive.c, predict_mix) */
    const double *more[SAC_PRED_MORE_MAX];
    unsigned nmore;
} sac_pred_refs;

/* The local fits a vertex's prediction may use (one per inter-coded frame, chosen
 * by the encoder): 0 is the rigid fit, the others affine fits pulled
 * toward it, each more strongly (predictive.c). */
#define SAC_PRED_FITS 4
/* Fit values SAC_PRED_FIT_IDENTITY + k: the same fits with the identity in place of the
 * ring's rotation (k = 0: the ring's translation), which need no rotation computed. */
#define SAC_PRED_FIT_IDENTITY 4
/* The fit values a stream of version (major, minor) may use: 4, and 8 from 2.1 on. */
static inline unsigned sac__pred_fit_values(unsigned major, unsigned minor)
{
    return major > 2 || (major == 2 && minor >= 1) ? 2 * SAC_PRED_FITS : SAC_PRED_FITS;
}

/* An inter-coded frame: target (M_i) predicted from refs; out: decoded M'_i; rabs_out
 * (n, may be NULL): its residual sizes, for frames that use it as their reference a.
 * dz_scale widens the encoder's dead zone (1 for references; B-frames that nothing refers to
 * afford more). */
sac_error sac__pred_inter_encode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                 double dz_scale, sac_writer *w, double *out, uint32_t *rabs_out);

/* The decoder's side of an inter-coded frame, in two passes, so that several frames (and the
 * next frame's residuals) can be reconstructed at once (predictive/batch.c). The residuals
 * depend on the decoded neighbours' residual sizes and the reference's, never on positions:
 * pass 1 (sac__pred_residuals_decode) range-decodes them all, in the order, with p's models,
 * which carry from frame to frame (call it for the frames in coding order); pass 2
 * (sac__pred_reconstruct) predicts each vertex from the decoded part of the frame and adds
 * its residual. Both give exactly the positions of the single pass they replace. */
typedef struct sac_pred_frame {
    double *pos;      /* n x 3: the decoded frame (pass 2 writes it) */
    uint32_t *rabs;   /* n: |residual| summed over the axes (pass 1) */
    int8_t *qs;       /* n x 3: each residual clamped to -2..2 (pass 1) */
    int64_t *q;       /* n x 3, by order position: the residuals (pass 1) */
    size_t count;     /* pass 1: vertices (in the order) whose residuals decoded; n unless err */
    sac_error err;    /* pass 1: SAC_ERROR_CORRUPT_STREAM if order[count]'s residual is out of range */
    sac_error rc;     /* pass 1: the range decoder's status after the frame */
} sac_pred_frame;
/* Pass 1 of the frame predicted from refs, its residual block read from r; fr's arrays are
 * the caller's (refs->rabs_a, when not NULL, must hold the reference's pass-1 rabs). Sets
 * fr->count, err and rc; never fails otherwise. */
void sac__pred_residuals_decode(sac_pred *p, const sac_pred_refs *refs, sac_reader *r, sac_pred_frame *fr);
/* Pass 2: fr->pos for the first fr->count vertices of the order, from refs (every frame it
 * points at decoded) and fr's pass-1 arrays; normal: n x 3 scratch of the caller's. p is only
 * read, so calls for different frames may run at once. Returns how many vertices it built:
 * fewer than fr->count where a position is not finite (the stream is damaged). */
size_t sac__pred_reconstruct(const sac_pred *p, const sac_pred_refs *refs, const sac_pred_frame *fr, double *normal);
/* The frame's status after both passes, in the order a single pass meets the errors: a
 * non-finite position (built < fr->count), then a residual out of range, then the range
 * decoder's; the message into msg. */
sac_error sac__pred_frame_status(const sac_pred *p, sac_message *msg, const sac_pred_frame *fr, size_t built);

/* Mean edge length of a mesh (the unit of the default step). */
double sac__mean_edge_length(size_t ntris, const uint32_t *faces, const double *pos);

#endif
