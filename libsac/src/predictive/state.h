/* state.h - the predictive mode's private state, shared by its files (plan.c, predict.c,
 * residual.c, aim.c); nothing outside predictive/ includes it. */
#ifndef SAC_PREDICTIVE_STATE_H
#define SAC_PREDICTIVE_STATE_H

#include <stddef.h>
#include <stdint.h>

#include "predictive/predictive.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"

#define MAX_CAND 6
#define MAX_NB 8
#define MAX_RING 16 /* decoded vertices of the 2-ring used for the local rigid fit */
#define NB_BUCKETS 5
#define PREV_BUCKETS 3
#define NCTX (NB_BUCKETS * PREV_BUCKETS)
/* Grid coordinates beyond 2^40 steps from the origin are damage, not data. */
#define Q_LIMIT ((int64_t)1 << 40)
/* The encoder's dead zone, in steps: a residual is coded as 0 while |x - prediction| is below
 * it. Above 1/2 it trades a little error for far fewer non-zero residuals, which also keeps
 * the decoded neighbourhoods consistent from frame to frame, so the predictions that use them
 * stay good. With P-frames only 0.75 was best (horse_collapse: 4.62 bpvf at STED 0.0137
 * against about 5.05 with 0.5; 1.0 worse again). With B-frames the anchors are worth more:
 * 0.6 here and 1.5 in B-frames (SAC_PRED_B_DEADZONE_SCALE 2.5) against 0.75 and 1.5 gives,
 * at STED 0.02, pdance 1.90 against 1.91 bpvf, horse_collapse 2.54 against 2.62, pjump 3.33
 * against 3.43 (0.5 and 1.5: 1.93, 2.55; 1.0 and 1.5: 2.10, 2.84). An encoder choice only:
 * the decoder never sees it. */
#ifndef SAC_PRED_DEADZONE /* bench/ablations_predictive.py builds with -DSAC_PRED_DEADZONE=... */
#define SAC_PRED_DEADZONE 0.6
#endif
/* Along the normal. STED barely sees an error there, and with P-frames only a wider dead zone
 * paid (pdance at STED 0.02: 1.5 gave 2.49 bpvf against 2.61 with 0.75); with B-frames it no
 * longer does (gop 8: 0.75 gives 1.91, 1.0 1.96, 1.5 2.08; horse_collapse 2.62, 2.61, 2.66). */
#ifndef SAC_PRED_DEADZONE_NORMAL /* bench/ablations_predictive.py builds with -DSAC_PRED_DEADZONE_NORMAL=... */
#define SAC_PRED_DEADZONE_NORMAL 0.75
#endif
/* How much of the decoded neighbours' shared error the encoder follows (see aim(); on pdance
 * at STED 0.02: 0.5 -> 2.75 bpvf, 0.7 -> 2.65, 0.85 -> 2.61, 1.0 lets KG grow to 0.4 %). */
#ifndef SAC_PRED_DRIFT_FOLLOW /* bench/ablations_predictive.py builds with -DSAC_PRED_DRIFT_FOLLOW=... */
#define SAC_PRED_DRIFT_FOLLOW 0.85
#endif
/* The most it follows, in steps, is p->drift_max (SAC_PRED_DRIFT_MAX_DEFAULT, 3, unless the
 * caller sets sac_encode_options.drift_max): on pdance at STED 0.02 a cap of 3 costs 4 % more
 * bits than none and cuts KG from 0.35 % to 0.22 % (2 costs 6 %); with it the error has a
 * hard bound. At loose targets KG has room to spare: at STED 0.1 no cap codes pjump in 0.519
 * bpvf against 0.566 (KG 2.8 % against 1.6 %), samba in 0.538 against 0.577. */
#define SAC_PRED_MOVED_WEIGHT 3.0
/* Format 1.7 (GRID's plan, SAC_PRED_PLAN_NEAR): a ring's decoded neighbours, nearer the vertex
 * than the rest of its 2-ring, weigh this much more in the local fits and the mixes. Measured
 * at step 0.03 (order-free, the vertex order most decoded first), bpvf against 1: horse_collapse
 * 1.814 / 1.812 / 1.802 / 1.804 with 2 / 2.5 / 3 / 5 against 1.856 (0.5: 1.914), pdance 0.712
 * / - / 0.707 with 2 / 2.5 / 3 against 0.728, samba 0.969 with 2.5 against 1.016, pjump 1.327
 * against 1.383; STED within 1.5 %. With it (SAC_PRED_PLAN_DIST), each ring vertex's weight is
 * also divided by its distance from the vertex in the reference frame (relative to the ring's
 * mean): horse_collapse 1.771 against 1.812, samba 0.953 against 0.969, pjump 1.310 against
 * 1.327, pdance 0.704 (STED 0.0161) against 0.707 (0.0160) with 3; the distance squared: horse
 * 1.787, pdance 0.714. */
#define SAC_PRED_NEAR_WEIGHT 2.5
/* the mesh coder's grid positions take up to 30 bits per coordinate */
#define SAC_MESH_MAX_GRID_BITS 30

struct sac_pred {
    const sac_allocator *a;
    size_t n, m;
    uint32_t *faces;
    double origin[3], step;
    double drift_max;           /* encoder only: in steps */
    double near_weight;         /* format 1.7: the weight of a ring's decoded neighbours (1 before) */
    int dist_weight;            /* format 1.7: weights fall with the distance (SAC_PRED_PLAN_DIST) */
    uint32_t *order;            /* n */
    uint32_t *cand_start, *cand; /* CSR by order position: predictor faces */
    uint32_t *nb_start, *nb;     /* CSR by order position: decoded neighbours */
    uint32_t *ring_start, *ring; /* CSR by order position: decoded 2-ring vertices */
    double *cur;                 /* n x 3: the frame being decoded */
    double *normal;              /* n x 3: area-weighted vertex normals of refs->a (unnormalized) */
    uint32_t *rabs;              /* n: |residual| summed over axes, this frame */
    const sac_pred_refs *refs;   /* what the frame being coded is predicted from */
    int coder;                   /* the residual coder (format 1.4: GRID's coder byte) */
    sac_eg_model model[2][NCTX][3]; /* [0]: P-frames and RFRAMEs, [1]: B-frames */
    sac_rc_bit sign[2][3][5];    /* coder 1: [set][axis][the decoded neighbours' residuals] */
    int8_t *qs;                  /* n x 3: each residual clamped to -2..2, this frame */
    double *vscale;              /* n: each vertex's step over the grid step (NULL: 1) */
};

/* vertex v's step over the grid step */
static inline double sac__pred_vertex_scale(const sac_pred *p, uint32_t v) { return p->vscale ? p->vscale[v] : 1.0; }

/* Model set 0 (P-frames, RFRAMEs) or 1 (B-frames) as an adaptive coder starts (residual.c). */
void sac__pred_models_init(sac_pred *p, int set);
/* Vertex k of the order predicted from p->refs and the decoded part of p->cur (predict.c). */
void sac__pred_predict(const sac_pred *p, size_t k, double pred[3]);
/* The orthonormal residual frame (t1, t2, n) at vertex v from p->normal (predict.c). */
void sac__pred_local_frame(const sac_pred *p, uint32_t v, double B[9]);
/* An inter-coded frame's steps, for the decoder (residual.c) and the encoder
 * (encode_frame.c) alike, with p->refs set: begin chooses the model set and its start and
 * computes the reference frame's normals (returns the set: 1 for B-frames); contexts gives
 * vertex k's (v = order[k]) magnitude models (3, one per local axis) and sign models; store
 * puts v at pred + vstep B q and records its residual sizes (SAC_ERROR_CORRUPT_STREAM where
 * the position is not finite); end copies the frame and its residual sizes out. */
int sac__pred_frame_begin(sac_pred *p);
void sac__pred_contexts(sac_pred *p, int set, size_t k, uint32_t v, sac_eg_model **model, sac_rc_bit *sg[3]);
sac_error sac__pred_store(sac_pred *p, sac_message *msg, uint32_t v, const double pred[3], const double B[9], double vstep,
                          const int64_t q[3]);
void sac__pred_frame_end(const sac_pred *p, double *out, uint32_t *rabs_out);

#endif
