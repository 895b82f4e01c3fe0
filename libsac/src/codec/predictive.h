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

/* The traversal and predictor plan of a mesh, and the grid. faces must be valid. */
sac_error sac__pred_create(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                           const uint32_t *faces, const double origin[3], double step, sac_pred **out);
void sac__pred_destroy(sac_pred *p);

/* Frame 0 and I-frames: positions on the grid (origin, step), coded spatially with the
 * mesh coder's predictor; with_connectivity: frame 0's payload also holds the faces (decoded
 * into faces, which must hold ntris x 3; else faces is input). out: decoded positions. */
sac_error sac__pred_intra_encode(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double origin[3], double step, const double *pos,
                                 int with_connectivity, sac_writer *w, double *out);
sac_error sac__pred_intra_decode(const sac_allocator *a, sac_message *msg, sac_reader *r, size_t nverts,
                                 size_t ntris, uint32_t *faces, const double origin[3], double step,
                                 int with_connectivity, double *out);

/* What an inter-coded frame is predicted from (all decoded frames, n x 3; see codec/gop.h). */
typedef struct sac_pred_refs {
    const double *a;         /* P: the anchor before; B: the reference before */
    const uint32_t *rabs_a;  /* a's residual sizes (the coder's context), NULL after an intra frame */
    const double *a2;        /* P: the anchor before a when a is inter-coded (a component's first
                                vertex moves with constant velocity), else NULL */
    const double *b;         /* B: the reference after, else NULL */
    double alpha;            /* B: (f - f_a) / (f_b - f_a) */
    unsigned fit;            /* the local fit, 0 .. SAC_PRED_FITS - 1 (format 1.2: the frame's fit byte) */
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
