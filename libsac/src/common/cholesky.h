/* cholesky.h - dense Cholesky for the small symmetric positive definite systems of the
 * spectral projection (l x l, l <= 4096) and of the mixed references (at most 17 x 17), where
 * CHOLMOD's sparse machinery would cost more than it saves. The operation order is fixed:
 * both systems are part of what a decoder must reproduce exactly. */
#ifndef SAC_COMMON_CHOLESKY_H
#define SAC_COMMON_CHOLESKY_H

#include <stddef.h>

/* Overwrites the lower triangle of the n x n row-major A with L, A = L L^T (the upper
 * triangle is left as it was). Returns 0, or -1 where A is not positive definite. */
int sac__chol_dense(size_t n, double *A);

/* Solves L L^T x = b in place (x holds b on entry), L from sac__chol_dense. */
void sac__chol_solve(size_t n, const double *L, double *x);

#endif
