/* predictive.h - the predictive mode (SAC_MODE_PREDICTIVE, bitstream mode 1): every frame's
 * positions on one uniform grid, each vertex predicted from what is already decoded by the
 * local deformation of its decoded 2-ring, a rigid or a ridge-regularized affine map from the
 * reference frame (SAC's local deformation model, applied to prediction instead of transform
 * coding), and the integer residual range-coded with contexts chosen by the neighbours'
 * residuals. The error is the grid's alone: it never accumulates, and the step sets it
 * directly. */
#ifndef SAC_CODEC_PREDICTIVE_H
#define SAC_CODEC_PREDICTIVE_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"

typedef struct sac_pred sac_pred;

/* The traversal and predictor plan of a mesh, and the grid. faces must be valid; plan: GRID's
 * plan byte (format 1.7, SAC_PRED_PLAN_*; 0 before): the vertex order and the ring weights
 * (the component links come later, from sac__pred_link). */
sac_error sac__pred_create(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                           const uint32_t *faces, const double origin[3], double step, unsigned plan,
                           sac_pred **out);
void sac__pred_destroy(sac_pred *p);
/* GRID's plan byte (format 1.7): what the plan of the stream's predictor holds. */
#define SAC_PRED_PLAN_LINKS 0x01 /* sac__pred_link */
#define SAC_PRED_PLAN_ORDER 0x02 /* the vertex order SAC_PRED_ORDER_MOST_DECODED, else breadth-first */
#define SAC_PRED_PLAN_NEAR 0x04  /* a ring's decoded neighbours weigh SAC_PRED_NEAR_WEIGHT times more */
#define SAC_PRED_PLAN_DIST 0x08  /* a ring vertex's weight falls with its distance from the vertex */
#define SAC_PRED_PLAN_VSTEP 0x10 /* format 1.9: each vertex's step follows its edge lengths (sac__pred_scale) */
#define SAC_PRED_PLAN_ALL 0x1F   /* other bits are reserved */

/* Format 1.7 (GRID's plan byte, SAC_PRED_PLAN_LINKS): links each later component's first vertices to the
 * surface nearest them in frame 0 (pos0: decoded frame 0, in the coded order), for the
 * encoder and the decoder alike; once, after sac__pred_create. */
sac_error sac__pred_link(sac_pred *p, sac_message *msg, const double *pos0);
/* Format 1.9 (GRID's plan byte, SAC_PRED_PLAN_VSTEP): each vertex's step in inter-coded
 * frames from the edge lengths at it in pos0 (decoded frame 0, in the coded order; see
 * predictive.c); once, after sac__pred_create, for the encoder and the decoder alike. */
sac_error sac__pred_scale(sac_pred *p, sac_message *msg, const double *pos0);
#define SAC_PRED_VSTEP_MIN 0.5
#define SAC_PRED_VSTEP_MAX 2.0

/* How frame 0's payload holds the faces (format 1.3: the GRID section's connectivity byte). */
typedef enum sac_pred_conn {
    SAC_PRED_CONN_NONE = -1,     /* I-frames: no faces (faces is input) */
    SAC_PRED_CONN_LIST = 0,      /* the triangle list in its order (coding/mesh_connectivity.c) */
    SAC_PRED_CONN_TRAVERSAL = 1, /* rebuilt in traversal order (coding/mesh_traversal.c): the
                                    encoder's faces must already be in that order */
    SAC_PRED_CONN_TRAVERSAL_IDS = 2, /* format 1.4: as 1, then each coded vertex's input index
                                       (the vertex order kept, the faces in the coder's) */
    SAC_PRED_CONN_TRAVERSAL_ORDER = 3 /* format 1.5: the triangle list as the traversal, the
                                         numbering, then the face order and rotation
                                         (coding/face_order.c): both orders kept */
} sac_pred_conn;

/* Format 1.5: reorder 0 may keep the input's orders as connectivity 3 when that is smaller
 * than the triangle list (encoder.c); 0 builds an encoder that always keeps the list (the
 * ablation of bench/ablations_predictive.py). */
#ifndef SAC_PRED_FACE_ORDER
#define SAC_PRED_FACE_ORDER 1
#endif

/* Frame 0 and I-frames: positions on the grid (origin, step: the intra step, format 1.3's
 * GRID step / 2^intra_shift), coded spatially with the mesh coder's predictor; with conn
 * other than SAC_PRED_CONN_NONE frame 0's payload also holds the faces (decoded into faces,
 * which must hold ntris x 3; else faces is input). out: decoded positions. */
/* ids (nverts; SAC_PRED_CONN_TRAVERSAL_IDS and _ORDER only, else NULL): the input index of
 * each coded vertex, a permutation: input to the encoder, output of the decoder (_IDS only),
 * which refuses one that is not a permutation. trav (SAC_PRED_CONN_TRAVERSAL_ORDER only, else
 * NULL): the traversal coder's faces (coding/mesh_traversal.h), whose vertex i is faces'
 * vertex ids[i]; faces are the input's, and so are the positions' numbering and the decoder's
 * faces: connectivity 3 is another coding of the triangle list, nothing else changes. */
sac_error sac__pred_intra_encode(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double origin[3], double step, const double *pos,
                                 sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav, sac_writer *w,
                                 double *out);
sac_error sac__pred_intra_decode(const sac_allocator *a, sac_message *msg, sac_reader *r, size_t nverts,
                                 size_t ntris, uint32_t *faces, const double origin[3], double step,
                                 sac_pred_conn conn, uint32_t *ids, double *out);
/* The bytes frame 0's payload spends on the faces (and the numbering and face order) under
 * conn, arguments as for sac__pred_intra_encode: how sac_encode picks the connectivity of a
 * stream that keeps both orders. */
sac_error sac__pred_conn_bytes(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                               const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids,
                               const uint32_t *trav, size_t *bytes);

/* Format 1.3: frame 0 and I-frames lie on a grid 2^SAC_PRED_INTRA_SHIFT times finer than the
 * inter-coded frames'. Their error reaches every frame predicted from them, and it is white
 * (each vertex snapped on its own), which is what STED sees most; each halving of the intra
 * grid costs about one bit per coordinate once. libsac 0.4.0 and 0.5.0 wrote 1; 0.6.0 writes 2.
 * Measured under rate control, the input's orders kept (bpvf, shift 1 -> 2; libsac 0.6.0's
 * connectivity 3 before its final layout): at STED 0.1 (no drift cap) pjump 0.402 -> 0.386,
 * samba 0.429 -> 0.415, pdance 0.313 -> 0.267, chickencrossing 0.666 -> 0.578,
 * horse_collapse 0.907 -> 0.864; at STED 0.02 pjump 1.642 -> 1.654, samba 1.380 -> 1.396,
 * pdance 1.129 -> 1.074, chickencrossing 1.404 -> 1.297; at STED 0.01 pjump 3.203 -> 3.217,
 * samba 2.378 -> 2.362, pdance 1.846 -> 1.805, chickencrossing 1.875 -> 1.744. Shift 3 at STED
 * 0.1: pjump 0.399, samba 0.421 (commands: bench/README.md). The decoder reads it from the
 * stream (0..SAC_PRED_INTRA_SHIFT_MAX). */
#ifndef SAC_PRED_INTRA_SHIFT /* bench/ablations_predictive.py builds with -DSAC_PRED_INTRA_SHIFT=... */
#define SAC_PRED_INTRA_SHIFT 2
#endif
#define SAC_PRED_INTRA_SHIFT_MAX 8

/* The encoder's drift cap: how far, in steps, it may follow its decoded neighbours' shared
 * error (aim() in predictive.c; the default 3, sac_encode_options.drift_max). Encoder only. */
void sac__pred_set_drift_max(sac_pred *p, double steps);
#ifdef SAC_PRED_DRIFT_MAX /* bench/ablations_predictive.py builds with -DSAC_PRED_DRIFT_MAX=... */
#define SAC_PRED_DRIFT_MAX_DEFAULT SAC_PRED_DRIFT_MAX
#else
#define SAC_PRED_DRIFT_MAX_DEFAULT 3.0
#endif

/* The residual coder (format 1.4: GRID's coder byte). 0: formats 1.0 to 1.3, every
 * inter-coded frame's adaptive models start afresh. 1: the models carry on from one
 * inter-coded frame to the next in coding order, one set for P-frames (along the anchor
 * chain) and one for B-frames (within a segment), refs->fresh saying where a set starts
 * afresh (codec/gop.h); and each residual's sign has a context of its own, the decoded
 * neighbours' residuals on its axis (predictive.c). */
void sac__pred_set_coder(sac_pred *p, int coder);
#define SAC_PRED_CODER_MAX 1
#ifndef SAC_PRED_CODER /* bench/ablations_predictive.py builds with -DSAC_PRED_CODER=0 */
#define SAC_PRED_CODER SAC_PRED_CODER_MAX
#endif
/* The encoder tries several fits per frame from one state: coder 1's model set of P-frames
 * (bframe 0) or B-frames (1) saved and loaded through a buffer of sac__pred_models_bytes(). */
size_t sac__pred_models_bytes(void);
void sac__pred_models_save(const sac_pred *p, int bframe, void *buf);
void sac__pred_models_load(sac_pred *p, int bframe, const void *buf);

/* Format 1.6: the most further references a frame's prediction mixes in (codec/gop.h,
 * sac__gop_more_refs; the GRID section's byte says how many a stream's frames take). */
#define SAC_PRED_MORE_MAX 16
/* How many the encoder offers (0: none, the predictor of format 1.5). Measured under rate
 * control at STED 0.02 and KG 0.5 % (order-free): 16 against 8 saves 1.3 % on pdance's first
 * 100 frames (0.684 against 0.693 bpvf) and 1.8 % on chickencrossing (1.065 against 1.085),
 * for twice the decoder's memory of past anchors. */
#ifndef SAC_PRED_MORE /* bench/ablations_predictive.py builds with -DSAC_PRED_MORE=... */
#define SAC_PRED_MORE 8
#endif
#if SAC_PRED_MORE > SAC_PRED_MORE_MAX
#error "SAC_PRED_MORE exceeds SAC_PRED_MORE_MAX"
#endif
/* The fit byte's flag (format 1.6): the frame mixes its further references in. */
#define SAC_PRED_FIT_MIX 0x10

/* What an inter-coded frame is predicted from (all decoded frames, n x 3; see codec/gop.h). */
typedef struct sac_pred_refs {
    const double *a;         /* P: the anchor before; B: the reference before */
    const uint32_t *rabs_a;  /* a's residual sizes (the coder's context), NULL after an intra frame */
    const double *a2;        /* P: the anchor before a when a is inter-coded (a component's first
                                vertex moves with constant velocity), else NULL */
    const double *b;         /* B: the reference after, else NULL */
    double alpha;            /* B: (f - f_a) / (f_b - f_a) */
    unsigned fit;            /* the local fit, 0 .. SAC_PRED_FITS - 1 (format 1.2: the frame's fit byte) */
    int fresh;               /* format 1.4: the frame's entropy models start afresh
                                (sac__gop_fresh_models; RFRAMEs: always) */
    /* format 1.6: with nmore > 0 (the frame's fit byte says so) each vertex is predicted from
     * a mix of a, b and these further decoded frames (sac__gop_more_refs), its weights fitted
     * to the decoded 2-ring (predictive.c, predict_mix) */
    const double *more[SAC_PRED_MORE_MAX];
    unsigned nmore;
} sac_pred_refs;

/* The local fits a vertex's prediction may use (format 1.2; one per inter-coded frame, chosen
 * by the encoder): 0 is the rigid fit of formats 1.0 and 1.1, the others affine fits pulled
 * toward it, each more strongly (predictive.c). */
#define SAC_PRED_FITS 4

/* An inter-coded frame: target (M_i) predicted from refs; out: decoded M'_i; rabs_out
 * (n, may be NULL): its residual sizes, for frames that use it as their reference a.
 * dz_scale widens the encoder's dead zone (1 for references; B-frames that nothing refers to
 * afford more). */
sac_error sac__pred_inter_encode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                 double dz_scale, sac_writer *w, double *out, uint32_t *rabs_out);
sac_error sac__pred_inter_decode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, sac_reader *r, double *out,
                                 uint32_t *rabs_out);

/* Mean edge length of a mesh (the unit of the default step). */
double sac__mean_edge_length(size_t ntris, const uint32_t *faces, const double *pos);

#endif
