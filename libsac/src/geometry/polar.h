/* polar.h - 3x3 polar decomposition J = U P with U in SO(3) and P symmetric (paper eq 3-4). */
#ifndef SAC_GEOMETRY_POLAR_H
#define SAC_GEOMETRY_POLAR_H

#include <stddef.h>

/* Flags returned by sac__polar3 (OR-ed together). */
#define SAC_POLAR_FLIPPED   1u /* det J < 0 (the computed smallest singular value is negative):
                                 * P carries the reflection (one negative eigenvalue) */
#define SAC_POLAR_SINGULAR  2u /* |sigma_min| <= SAC_POLAR_SINGULAR_RTOL * sigma_max (or J = 0) */
#define SAC_POLAR_NONFINITE 4u /* J has a NaN or an infinity: U = I and P = J are returned */

/* Relative size of the smallest singular value below which J counts as singular. */
#define SAC_POLAR_SINGULAR_RTOL 1e-10

/* Upper bound on one-sided Jacobi sweeps (3 rotations each). Measured on 2M random J: 2-4
 * sweeps with rotations plus one that finds nothing left to do; the bound is a guard only. */
#define SAC_POLAR_MAX_SWEEPS 12

/* Decomposes one row-major 3x3 matrix J = U P: U is a rotation (det U = +1, always, even when
 * det J <= 0), P = P^T. When det J < 0 the smallest singular value of J gets the minus sign, so
 * U is the rotation nearest J and U P = J still holds to rounding. U and P must not alias J.
 * Returns the SAC_POLAR_* flags (0 for an ordinary invertible J). */
unsigned sac__polar3(const double J[9], double U[9], double P[9]);

/* U alone, bit for bit sac__polar3's. Returns SAC_POLAR_NONFINITE (U = I) for a non-finite
 * J, SAC_POLAR_SINGULAR (U = I) for J = 0, else 0: it does not test for flipped or nearly
 * singular J. */
unsigned sac__polar3_rotation(const double J[9], double U[9]);

/* sac__polar3 over count matrices (9 doubles each, as in sac_polar_decompose). Counts the
 * flipped and singular matrices into *flipped / *singular when those are not NULL, and
 * returns the OR of all flags. */
unsigned sac__polar3_batch(size_t count, const double *J, double *U, double *P,
                           size_t *flipped, size_t *singular);

#endif
