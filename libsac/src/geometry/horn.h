/* horn.h - the rotation factor of a 3x3 cross-covariance by Horn's unit quaternion (J. Opt.
 * Soc. Am. A 4(4), 1987): the local fits of streams of major 2 (geometry/local_fit.h). */
#ifndef SAC_GEOMETRY_HORN_H
#define SAC_GEOMETRY_HORN_H

#include <stddef.h>

/* At most this many Newton steps on the characteristic polynomial; a rigid ring's starting
 * bound is the root itself, so the loop ends early (this is a guard). */
#define SAC_HORN_MAX_NEWTON 30

/* U (row-major, det +1): the rotation that maximizes trace(U^T H), sac__polar3's U of H to
 * about eps kappa^2 (kappa: H's largest singular value over the smallest sum of two, signed;
 * polar's error grows as eps kappa), so the two differ on thin rings and must never be mixed
 * within one stream. The largest eigenvalue of Horn's symmetric 4x4 matrix N(H) is found by Newton
 * steps on its characteristic polynomial lambda^4 - 2 |H|^2 lambda^2 - 8 det(H) lambda +
 * det N, from bound (an upper bound on it, such as sqrt(sum w |p - pc|^2 sum w |q - qc|^2); a
 * bound that is not positive or exceeds sqrt(3) |H|_F is replaced by the latter); the
 * eigenvector is the column of largest diagonal of the adjugate of N - lambda I. Only
 * + - * / and comparisons, in a fixed order, so every IEEE double device gives the same U.
 * Where H is zero or not finite, or the largest eigenvalue is (nearly) double (collinear
 * points: Newton stalls about sqrt(eps) from a double root, so about half of exactly collinear
 * rings pass this test and keep Horn's U, which maps their line to about 1e-7), U comes from
 * sac__polar3_rotation and its flags are returned; else 0. */
unsigned sac__rotation_horn(const double H[9], double bound, double U[9]);

/* sac__rotation_horn of lanes l < lanes (1 <= lanes <= SAC_HORN_LANES) side by side: lane
 * l's H is H[i][l], its bound bound[l]; U[i][l] and flags[l] are bit for bit the scalar
 * function's, since each lane keeps its own operations in the scalar order (the lanes only
 * let the CPU overlap their divisions and pack them into vector registers); a lane that
 * leaves the common path (zero or non-finite H, a double root) is handed to the scalar
 * function. Lanes past lanes are computed and ignored: their inputs must be set (a copy of
 * lane 0 will do); their U and flags come back 0. Two lanes: a B-frame fits two references,
 * and lanes it cannot fill cost more than they save (bench/README.md). */
#define SAC_HORN_LANES 2
void sac__rotation_horn_lanes(size_t lanes, const double H[9][SAC_HORN_LANES], const double bound[SAC_HORN_LANES],
                              double U[9][SAC_HORN_LANES], unsigned flags[SAC_HORN_LANES]);

#endif
