/* local_fit.h - the local motion of a small point set between two frames: the rigid fit
 * (Kabsch) or an affine fit with a ridge toward it. The predictive mode predicts each vertex
 * with it from its decoded 2-ring (predictive/predict.c); the arithmetic is part of the
 * bitstream (doc/format.md, "Local fits"), so its operation order is fixed, and each format
 * major keeps its own (sac_fit_arith). */
#ifndef SAC_GEOMETRY_LOCAL_FIT_H
#define SAC_GEOMETRY_LOCAL_FIT_H

#include <stddef.h>

#include "geometry/horn.h"

/* The arithmetic of a stream's local fits. */
typedef enum sac_fit_arith {
    SAC_FIT_ARITH_POLAR = 0, /* streams of major 1: the rotation by sac__polar3, M = A^-1 by 9 divisions */
    SAC_FIT_ARITH_HORN = 1   /* major 2: by sac__rotation_horn, M by one division and 9 products */
} sac_fit_arith;

/* count points p[i] (reference frame) and q[i] (this frame), 3 doubles each, weights w[i] > 0:
 * the weighted centroids pc and qc and the 3x3 map J (row-major) with q - qc ~ J (p - pc).
 * ridge = 0: J = R, the rotation factor of the polar decomposition of
 * H = sum w (q - qc)(p - pc)^T (in arith's arithmetic: the two agree to about eps kappa^2, geometry/horn.h). ridge = k > 0: J = (H + lambda R)(P + lambda I)^-1 with
 * P = sum w (p - pc)(p - pc)^T and lambda = k trace(P) / 3, the least-squares affine map
 * with a ridge toward R; J = R where P + lambda I is singular, or where that map's Frobenius
 * norm is not at most sqrt(3) SAC_LOCAL_FIT_MAX_STRETCH (a collapsed reference ring; or
 * non-finite). Returns 0 (J unset) with fewer than 3 points or a non-finite H, and in the HORN
 * arithmetic with more than SAC_LOCAL_FIT_MAX_POINTS. */
#define SAC_LOCAL_FIT_MAX_STRETCH 4.0
/* M = A^-1 for a symmetric 3 x 3 A by cofactors (row-major; M[i] = cofactor / det, det by
 * the first row); 0 (M unset) where det is not positive and finite. */
int sac__inverse3(const double A[9], double M[9]);
int sac__local_fit(sac_fit_arith arith, size_t count, const double *p, const double *q, const double *w, double ridge, double pc[3],
                   double qc[3], double J[9]);

/* The part of sac__local_fit that depends on the points q and weights w alone, for fits of one
 * ring from several reference frames (a B-frame's two, a mix's up to 18): prepared once, each
 * sac__local_fit_from then gives exactly sac__local_fit's pc, qc, J and result. q and w must
 * outlive the ring's use; count <= SAC_LOCAL_FIT_MAX_POINTS. */
#define SAC_LOCAL_FIT_MAX_POINTS 16
typedef struct sac_fit_ring {
    size_t count;
    const double *q, *w;
    double inv, qc[3], gb;                         /* 1 / sum w; the centroid; sum w |q - qc|^2 */
    double wb[3 * SAC_LOCAL_FIT_MAX_POINTS];       /* w_i (q_i - qc) */
} sac_fit_ring;
void sac__local_fit_prepare(size_t count, const double *q, const double *w, sac_fit_ring *ring);
int sac__local_fit_from(sac_fit_arith arith, const sac_fit_ring *ring, const double *p, double ridge, double pc[3], double qc[3],
                        double J[9]);
/* The same fit with the identity in place of the rotation R (SAC_FIT_ARITH_HORN only: J = I
 * for ridge 0, the ring's translation; else (H + lambda I)(P + lambda I)^-1, with the same
 * checks), where H is finite: the fits toward the identity, which cost no rotation.
 * Returns 0 where the HORN fit would (fewer than 3 points, a non-finite H). */
int sac__local_fit_identity_from(const sac_fit_ring *ring, const double *p, double ridge, double pc[3], double qc[3], double J[9]);

/* The cofactors c (row-major) and the determinant det (by the first row) of SAC_HORN_LANES
 * 3x3 matrices side by side (A[i][l]: lane l's entry i), each lane by sac__inverse3's
 * operations, for the lanes' inverses (the ridge fits', the post-filter's). */
void sac__cofactors3_lanes(const double A[9][SAC_HORN_LANES], double c[9][SAC_HORN_LANES], double det[SAC_HORN_LANES]);

/* lanes (<= SAC_HORN_LANES) fits of one prepared ring in the HORN arithmetic, from the
 * reference points p[l] with one ridge: ok[l], pc[l] and J[l] are bit for bit those of
 * sac__local_fit_from (identity 0) or sac__local_fit_identity_from (identity 1) on p[l]
 * (J[l] set only where ok[l]); qc is the ring's. The fits run side by side, so that the CPU
 * overlaps their dependency chains (the decoder's B-frames and mixes fit one ring from
 * several references). */
void sac__local_fit_lanes(const sac_fit_ring *ring, size_t lanes, const double *const p[], double ridge, int identity,
                          double pc[][3], double J[][9], int ok[]);

#endif
