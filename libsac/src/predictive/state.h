/* state.h - the predictive mode's private state, shared by its files (plan.c, predict.c,
 * residual.c, aim.c); nothing outside predictive/ includes it. */
#ifndef SAC_PREDICTIVE_STATE_H
#define SAC_PREDICTIVE_STATE_H

#include <stddef.h>
#include <stdint.h>

#include "predictive/predictive.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"
#include "geometry/local_fit.h"

#define MAX_CAND 6
#define MAX_NB 8
#define MAX_RING 16 /* decoded vertices of the 2-ring used for the local rigid fit */
#define NB_BUCKETS 5
#define PREV_BUCKETS 3
#define NCTX (NB_BUCKETS * PREV_BUCKETS)
/* Grid coordinates beyond 2^40 steps from the origin are damage, not data. */
#define Q_LIMIT ((int64_t)1 << 40)
/* A ring vertex corrected in this frame (a non-zero residual) carries its measured motion; the
 * others only echo their prediction: the corrected weigh this much more in the local fits. */
#define SAC_PRED_MOVED_WEIGHT 3.0
/* GRID's plan SAC_PRED_PLAN_NEAR: a ring's decoded neighbours, nearer the vertex
 * than the rest of its 2-ring, weigh this much more in the local fits and the mixes. */
#define SAC_PRED_NEAR_WEIGHT 2.5
/* the mesh coder's grid positions take up to 30 bits per coordinate */
#define SAC_MESH_MAX_GRID_BITS 30

struct sac_pred {
    const sac_allocator *a;
    size_t n, m;
    uint32_t *faces;
    double origin[3], step;
    double drift_max;           /* encoder only (sac__pred_set_encoder): in steps */
    double follow, dead_zone, dead_zone_normal; /* encoder only */
    double near_weight;         /* the weight of a ring's decoded neighbours */
    int dist_weight;            /* weights fall with the distance (SAC_PRED_PLAN_DIST) */
    uint32_t *order;            /* n */
    uint32_t *cand_start, *cand; /* CSR by order position: predictor faces */
    uint32_t *nb_start, *nb;     /* CSR by order position: decoded neighbours */
    uint32_t *ring_start, *ring; /* CSR by order position: decoded 2-ring vertices */
    double *cur;                 /* n x 3: the frame being decoded */
    double *normal;              /* n x 3: area-weighted vertex normals of refs->a (unnormalized) */
    uint32_t *rabs;              /* n: |residual| summed over axes, this frame */
    const sac_pred_refs *refs;   /* what the frame being coded is predicted from */
    int coder;                   /* the residual coder (GRID's coder byte) */
    sac_fit_arith arith;         /* the local fits' arithmetic (the stream's format major) */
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
/* 1 when sac__pred_local_frame(p, v, B) gives a finite B (it does unless the normal's squared
 * length overflows), without computing it (predict.c). */
int sac__pred_local_frame_finite(const sac_pred *p, uint32_t v);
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
