/* local_fit.cl - the predictive mode's local fit (geometry/local_fit.c, sac__local_fit, and
 * the polar decomposition it takes the rotation from, geometry/polar.c, sac__polar3), one
 * work-item per ring: the rigid fit (ridge 0) and the ridge fits of predict_fit
 * (predictive/predict.c).
 *
 * Part of the bitstream's arithmetic, so this is the C reference operation for operation:
 * the same loops in the same order, only + - * / sqrt fabs and comparisons (correctly rounded
 * or exact in double in OpenCL C), FP_CONTRACT OFF. On a device that honours that (PoCL does)
 * the results are the C path's bit for bit. Double only (-DSAC_FP64, cl_khr_fp64). Not yet
 * called by the decoder: the kernel a per-dependency-level prediction stage will use.
 *
 * Layout: ring i has start[i + 1] - start[i] points (at most SAC_LF_RING); point j of the
 * batch is p[3j..3j+2] (reference frame), q[3j..3j+2] (this frame), weight w[j] > 0. Out per
 * ring: out[15 i ..] = pc (3), qc (3), J (9, row-major); ok[i] = sac__local_fit's return value
 * (0: out not written). ridge: one value for the batch. */
#ifdef SAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

#define SAC_LF_RING 16                                /* MAX_RING of predictive/state.h */
#define SAC_LF_MAX_STRETCH 4.0                        /* SAC_LOCAL_FIT_MAX_STRETCH */
#define SAC_LF_EPS 0x1.0p-52                          /* DBL_EPSILON */
#define SAC_LF_ORTHO_TOL2 (16.0 * SAC_LF_EPS * SAC_LF_EPS)
#define SAC_LF_MAX_SWEEPS 12                          /* SAC_POLAR_MAX_SWEEPS */
#define SAC_LF_NONFINITE 4u                           /* SAC_POLAR_NONFINITE */

static void lf_rotate_cols(double M[9], int p, int q, double c, double s)
{
    for (int r = 0; r < 3; r++) {
        double x = M[3 * r + p], y = M[3 * r + q];
        M[3 * r + p] = c * x - s * y;
        M[3 * r + q] = s * x + c * y;
    }
}

static void lf_rotate_rows(double M[9], int p, int q, double c, double s)
{
    for (int k = 0; k < 3; k++) {
        double x = M[3 * p + k], y = M[3 * q + k];
        M[3 * p + k] = c * x + s * y;
        M[3 * q + k] = -s * x + c * y;
    }
}

static void lf_swap_cols(double M[9], int p, int q)
{
    for (int r = 0; r < 3; r++) {
        double x = M[3 * r + p];
        M[3 * r + p] = M[3 * r + q];
        M[3 * r + q] = -x;
    }
}

static int lf_jacobi_pair(double B[9], double V[9], int p, int q)
{
    double alpha = 0.0, beta = 0.0, gamma = 0.0;
    for (int r = 0; r < 3; r++) {
        double x = B[3 * r + p], y = B[3 * r + q];
        alpha += x * x;
        beta += y * y;
        gamma += x * y;
    }
    if (!(gamma * gamma > SAC_LF_ORTHO_TOL2 * alpha * beta)) return 0;
    double d = beta - alpha, g2 = 2.0 * gamma;
    double t = (d >= 0.0 ? g2 : -g2) / (fabs(d) + sqrt(d * d + g2 * g2));
    double c = 1.0 / sqrt(1.0 + t * t), s = c * t;
    if (s == 0.0) return 0;
    lf_rotate_cols(B, p, q, c, s);
    lf_rotate_cols(V, p, q, c, s);
    return 1;
}

static void lf_givens_zero(double R[9], double Qt[9], int p, int q, int k)
{
    double a = R[3 * p + k], b = R[3 * q + k];
    double r = sqrt(a * a + b * b);
    double c = 1.0, s = 0.0;
    if (r > 0.0) {
        c = a / r;
        s = b / r;
    }
    lf_rotate_rows(R, p, q, c, s);
    lf_rotate_rows(Qt, p, q, c, s);
    R[3 * q + k] = 0.0;
}

static double lf_colnorm2(const double M[9], int k)
{
    return M[k] * M[k] + M[3 + k] * M[3 + k] + M[6 + k] * M[6 + k];
}

/* sac__polar3's U (and whether J was finite); P is not needed by the fit. */
static unsigned lf_polar_u(const double J[9], double U[9])
{
    const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double m = 0.0;
    int finite = 1;
    for (int i = 0; i < 9; i++) {
        finite &= isfinite(J[i]) != 0;
        double x = fabs(J[i]);
        m = x > m ? x : m;
    }
    if (!finite || m == 0.0) {
        for (int i = 0; i < 9; i++) U[i] = I3[i];
        return finite ? 0u : SAC_LF_NONFINITE;
    }
    double B[9], V[9], Qt[9];
    double inv = 1.0 / m;
    for (int i = 0; i < 9; i++) {
        B[i] = J[i] * inv;
        V[i] = I3[i];
        Qt[i] = I3[i];
    }
    for (int sweep = 0; sweep < SAC_LF_MAX_SWEEPS; sweep++) {
        int rotated = lf_jacobi_pair(B, V, 0, 1);
        rotated |= lf_jacobi_pair(B, V, 0, 2);
        rotated |= lf_jacobi_pair(B, V, 1, 2);
        if (!rotated) break;
    }
    double n[3] = {lf_colnorm2(B, 0), lf_colnorm2(B, 1), lf_colnorm2(B, 2)};
    const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (int k = 0; k < 3; k++) {
        int p = pairs[k][0], q = pairs[k][1];
        if (n[p] < n[q]) {
            double x = n[p];
            n[p] = n[q];
            n[q] = x;
            lf_swap_cols(B, p, q);
            lf_swap_cols(V, p, q);
        }
    }
    lf_givens_zero(B, Qt, 0, 1, 0);
    lf_givens_zero(B, Qt, 0, 2, 0);
    lf_givens_zero(B, Qt, 1, 2, 1);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            U[3 * i + j] = Qt[i] * V[3 * j] + Qt[3 + i] * V[3 * j + 1] + Qt[6 + i] * V[3 * j + 2];
    return 0u;
}

/* sac__inverse3 */
static int lf_inverse3(const double A[9], double M[9])
{
    double c[9] = {A[4] * A[8] - A[5] * A[7], A[2] * A[7] - A[1] * A[8], A[1] * A[5] - A[2] * A[4],
                   A[5] * A[6] - A[3] * A[8], A[0] * A[8] - A[2] * A[6], A[2] * A[3] - A[0] * A[5],
                   A[3] * A[7] - A[4] * A[6], A[1] * A[6] - A[0] * A[7], A[0] * A[4] - A[1] * A[3]};
    double det = A[0] * c[0] + A[1] * c[3] + A[2] * c[6];
    if (!(det > 0) || !isfinite(det)) return 0;
    for (int i = 0; i < 9; i++) M[i] = c[i] / det;
    return 1;
}

__kernel void sac_local_fit(uint nrings, double ridge, __global const uint *start, __global const double *p,
                            __global const double *q, __global const double *w, __global double *out,
                            __global int *ok)
{
    const uint i = (uint)get_global_id(0);
    if (i >= nrings) return;
    const uint j0 = start[i], count = start[i + 1] - j0;
    ok[i] = 0;
    if (count < 3) return;
    double wsum = 0, pc[3], qc[3];
    for (int r = 0; r < 3; r++) pc[r] = qc[r] = 0;
    for (uint j = j0; j < j0 + count; j++) {
        wsum += w[j];
        for (int r = 0; r < 3; r++) {
            pc[r] += w[j] * p[3 * (size_t)j + (size_t)r];
            qc[r] += w[j] * q[3 * (size_t)j + (size_t)r];
        }
    }
    const double inv = 1.0 / wsum;
    for (int r = 0; r < 3; r++) {
        pc[r] *= inv;
        qc[r] *= inv;
    }
    double H[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (uint j = j0; j < j0 + count; j++)
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                H[3 * r + c] += w[j] * (q[3 * (size_t)j + (size_t)r] - qc[r]) * (p[3 * (size_t)j + (size_t)c] - pc[c]);
    double J[9];
    if (lf_polar_u(H, J) & SAC_LF_NONFINITE) return;
    if (ridge > 0) {
        double P[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, M[9];
        for (uint j = j0; j < j0 + count; j++)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++)
                    P[3 * r + c] += w[j] * (p[3 * (size_t)j + (size_t)r] - pc[r]) * (p[3 * (size_t)j + (size_t)c] - pc[c]);
        const double lambda = ridge * (P[0] + P[4] + P[8]) / 3.0;
        for (int k = 0; k < 9; k++) H[k] += lambda * J[k];
        for (int k = 0; k < 3; k++) P[4 * k] += lambda;
        if (lf_inverse3(P, M)) {
            double A[9], norm2 = 0;
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) {
                    A[3 * r + c] = H[3 * r] * M[c] + H[3 * r + 1] * M[3 + c] + H[3 * r + 2] * M[6 + c];
                    norm2 += A[3 * r + c] * A[3 * r + c];
                }
            if (norm2 <= 3.0 * SAC_LF_MAX_STRETCH * SAC_LF_MAX_STRETCH)
                for (int k = 0; k < 9; k++) J[k] = A[k];
        }
    }
    for (int r = 0; r < 3; r++) {
        out[15 * (size_t)i + (size_t)r] = pc[r];
        out[15 * (size_t)i + 3 + (size_t)r] = qc[r];
    }
    for (int k = 0; k < 9; k++) out[15 * (size_t)i + 6 + (size_t)k] = J[k];
    ok[i] = 1;
}
#endif
