/* local_fit.c - rigid and ridge-regularized affine fits of a point set (see local_fit.h). */
#include "geometry/local_fit.h"

#include <math.h>

#include "geometry/polar.h"

int sac__inverse3(const double A[9], double M[9])
{
    double c[9] = {A[4] * A[8] - A[5] * A[7], A[2] * A[7] - A[1] * A[8], A[1] * A[5] - A[2] * A[4],
                   A[5] * A[6] - A[3] * A[8], A[0] * A[8] - A[2] * A[6], A[2] * A[3] - A[0] * A[5],
                   A[3] * A[7] - A[4] * A[6], A[1] * A[6] - A[0] * A[7], A[0] * A[4] - A[1] * A[3]};
    double det = A[0] * c[0] + A[1] * c[3] + A[2] * c[6];
    if (!(det > 0) || !isfinite(det)) return 0;
    for (int i = 0; i < 9; i++) M[i] = c[i] / det;
    return 1;
}

int sac__local_fit(size_t count, const double *p, const double *q, const double *w, double ridge, double pc[3],
                   double qc[3], double J[9])
{
    if (count < 3) return 0;
    double wsum = 0;
    for (int r = 0; r < 3; r++) pc[r] = qc[r] = 0;
    for (size_t i = 0; i < count; i++) {
        wsum += w[i];
        for (int r = 0; r < 3; r++) {
            pc[r] += w[i] * p[3 * i + (size_t)r];
            qc[r] += w[i] * q[3 * i + (size_t)r];
        }
    }
    const double inv = 1.0 / wsum;
    for (int r = 0; r < 3; r++) {
        pc[r] *= inv;
        qc[r] *= inv;
    }
    double H[9] = {0}; /* sum w (q - qc)(p - pc)^T: its rotation factor maps p-offsets to q-offsets */
    for (size_t i = 0; i < count; i++) {
        const double *a = p + 3 * i, *b = q + 3 * i;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) H[3 * r + c] += w[i] * (b[r] - qc[r]) * (a[c] - pc[c]);
    }
    double S[9];
    /* collinear points leave the rotation about their line free: polar picks one, deterministically */
    if (sac__polar3(H, J, S) & SAC_POLAR_NONFINITE) return 0;
    if (!(ridge > 0)) return 1;
    double P[9] = {0}, M[9];
    for (size_t i = 0; i < count; i++) {
        const double *a = p + 3 * i;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) P[3 * r + c] += w[i] * (a[r] - pc[r]) * (a[c] - pc[c]);
    }
    const double lambda = ridge * (P[0] + P[4] + P[8]) / 3.0;
    for (int i = 0; i < 9; i++) H[i] += lambda * J[i];
    for (int i = 0; i < 3; i++) P[4 * i] += lambda;
    if (!sac__inverse3(P, M)) return 1; /* all points at one place: the rigid fit stands */
    double A[9], norm2 = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            A[3 * r + c] = H[3 * r] * M[c] + H[3 * r + 1] * M[3 + c] + H[3 * r + 2] * M[6 + c];
            norm2 += A[3 * r + c] * A[3 * r + c];
        }
    /* A reference ring that has (nearly) collapsed gives a map that blows its offsets up
     * without bound: beyond an RMS stretch of SAC_LOCAL_FIT_MAX_STRETCH the rigid fit stands. */
    if (!(norm2 <= 3.0 * SAC_LOCAL_FIT_MAX_STRETCH * SAC_LOCAL_FIT_MAX_STRETCH)) return 1;
    for (int i = 0; i < 9; i++) J[i] = A[i];
    return 1;
}
