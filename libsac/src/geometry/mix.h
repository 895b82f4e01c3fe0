/* mix.h - the weights of a mix of predictions: those whose mix of the predictors' residuals
 * on known points is smallest, summing to 1, pulled toward prior weights. The predictive mode
 * mixes its references with them (predictive/predict.c); the arithmetic is part of the format
 * (doc/format.md, "Mixed references"), so its operation order is fixed. */
#ifndef SAC_GEOMETRY_MIX_H
#define SAC_GEOMETRY_MIX_H

#include <stddef.h>

#define SAC_MIX_MAX 18 /* the most predictors one mix takes */

/* k predictors (2 <= k <= SAC_MIX_MAX), G their residuals' Gram matrix (k x k, row-major,
 * symmetric positive semi-definite), prior the prior weights (summing to 1): beta = prior +
 * sum_{j>=1} c_j (u_j - u_0) with c minimizing (beta^T G beta + mu |c|^2), mu = rel_mu
 * trace(G) / k, found by Cholesky without pivoting. Returns 1 with beta set; 0 with beta =
 * prior where mu is not positive and finite, the system is not positive definite, or the
 * weights' absolute values sum to more than max_abs (a mix that extrapolates too far). */
int sac__mix_weights(size_t k, const double *G, const double *prior, double rel_mu, double max_abs, double *beta);

#endif
