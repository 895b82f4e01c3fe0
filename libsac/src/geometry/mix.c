/* mix.c - the weights of a mix of predictions (see mix.h). */
#include "geometry/mix.h"

#include <math.h>
#include <string.h>

#include "common/cholesky.h"

int sac__mix_weights(size_t k, const double *G, const double *prior, double rel_mu, double max_abs, double *beta)
{
    memcpy(beta, prior, k * sizeof *beta);
    if (k < 2 || k > SAC_MIX_MAX) return 0;
    double trace = 0;
    for (size_t i = 0; i < k; i++) trace += G[i * k + i];
    const double mu = rel_mu * trace / (double)k;
    if (!(mu > 0) || !isfinite(mu)) return 0;
    /* beta = prior + Z c, Z's columns u_j - u_0: the weights keep their sum */
    const size_t n = k - 1;
    double A[(SAC_MIX_MAX - 1) * (SAC_MIX_MAX - 1)], y[SAC_MIX_MAX - 1], Gp[SAC_MIX_MAX];
    for (size_t i = 0; i < k; i++) {
        Gp[i] = 0;
        for (size_t j = 0; j < k; j++) Gp[i] += G[i * k + j] * prior[j];
    }
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < n; j++) A[i * n + j] = G[(i + 1) * k + j + 1] - G[(i + 1) * k] - G[j + 1] + G[0];
        A[i * n + i] += mu;
        y[i] = -(Gp[i + 1] - Gp[0]);
    }
    if (sac__chol_dense(n, A)) return 0;
    sac__chol_solve(n, A, y);
    double abs_sum = 0;
    for (size_t i = 0; i < n; i++) beta[i + 1] += y[i], beta[0] -= y[i];
    for (size_t i = 0; i < k; i++) abs_sum += fabs(beta[i]);
    if (!(abs_sum <= max_abs)) {
        memcpy(beta, prior, k * sizeof *beta);
        return 0;
    }
    return 1;
}
