/* local_fit.cl - the predictive mode's local fit (geometry/local_fit.c, sac__local_fit), one
 * work-item per ring: the rigid fit (ridge 0) and the ridge fits of predict_fit
 * (predictive/predict.c), in either arithmetic of sac_fit_arith: SAC_FIT_ARITH_POLAR (major
 * 1: the rotation by geometry/polar.c's sac__polar3, two passes over the ring, the inverse
 * by 9 divisions) or SAC_FIT_ARITH_HORN (major 2: the rotation by geometry/horn.c's
 * sac__rotation_horn, one pass over the ring, the inverse by one division and 9 products).
 *
 * Part of the bitstream's arithmetic, so this is the C reference operation for operation:
 * the same loops in the same order, only + - * / sqrt fabs and comparisons (correctly rounded
 * or exact in double in OpenCL C), FP_CONTRACT OFF. On a device that honours that (PoCL does)
 * the results are the C path's bit for bit. Double only (-DSAC_FP64, cl_khr_fp64). The
 * decoder's pass 2 (predict.cl, the program "predict") calls its functions; the kernel
 * sac_local_fit itself serves tests/c/test_opencl_local_fit.c.
 *
 * Layout: ring i has start[i + 1] - start[i] points (at most SAC_LF_RING); point j of the
 * batch is p[3j..3j+2] (reference frame), q[3j..3j+2] (this frame), weight w[j] > 0. Out per
 * ring: out[15 i ..] = pc (3), qc (3), J (9, row-major); ok[i] = sac__local_fit's return value
 * (0: out not written). ridge and arith: one value each for the batch; arith is a kernel
 * argument, not a build option, so that one compiled program serves streams of both format
 * majors (the host's program cache keys on file and options, and PoCL compiles at run time).
 * arith other than 0 or 1: ok[i] = 0 for every ring (nothing written). */
#ifdef SAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

#define SAC_LF_RING 16                                /* MAX_RING of predictive/state.h */
#define SAC_LF_MAX_STRETCH 4.0                        /* SAC_LOCAL_FIT_MAX_STRETCH */
#define SAC_LF_EPS 0x1.0p-52                          /* DBL_EPSILON */
#define SAC_LF_ORTHO_TOL2 (16.0 * SAC_LF_EPS * SAC_LF_EPS)
#define SAC_LF_MAX_SWEEPS 12                          /* SAC_POLAR_MAX_SWEEPS */
#define SAC_LF_NONFINITE 4u                           /* SAC_POLAR_NONFINITE */
#define SAC_LF_ARITH_POLAR 0u                         /* SAC_FIT_ARITH_POLAR */
#define SAC_LF_ARITH_HORN 1u                          /* SAC_FIT_ARITH_HORN */
#define SAC_LF_HORN_MAX_NEWTON 30                     /* SAC_HORN_MAX_NEWTON */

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

/* local_fit.c's inverse3: cofactors divided by det (one_division 0: sac__inverse3) or times
 * 1 / det (1: SAC_FIT_ARITH_HORN) */
static int lf_inverse3_by(const double A[9], int one_division, double M[9])
{
    double c[9] = {A[4] * A[8] - A[5] * A[7], A[2] * A[7] - A[1] * A[8], A[1] * A[5] - A[2] * A[4],
                   A[5] * A[6] - A[3] * A[8], A[0] * A[8] - A[2] * A[6], A[2] * A[3] - A[0] * A[5],
                   A[3] * A[7] - A[4] * A[6], A[1] * A[6] - A[0] * A[7], A[0] * A[4] - A[1] * A[3]};
    double det = A[0] * c[0] + A[1] * c[3] + A[2] * c[6];
    if (!(det > 0) || !isfinite(det)) return 0;
    if (one_division) {
        const double id = 1.0 / det;
        for (int i = 0; i < 9; i++) M[i] = c[i] * id;
    } else {
        for (int i = 0; i < 9; i++) M[i] = c[i] / det;
    }
    return 1;
}

/* sac__inverse3 */
static int lf_inverse3(const double A[9], double M[9]) { return lf_inverse3_by(A, 0, M); }

/* horn.c's minors_of: the 2x2 minors of rows 0-1 (s) and rows 2-3 (k) of the symmetric 4x4 a */
static void lf_horn_minors(const double a[16], double s[6], double k[6])
{
    s[0] = a[0] * a[5] - a[4] * a[1], s[1] = a[0] * a[6] - a[4] * a[2], s[2] = a[0] * a[7] - a[4] * a[3];
    s[3] = a[1] * a[6] - a[5] * a[2], s[4] = a[1] * a[7] - a[5] * a[3], s[5] = a[2] * a[7] - a[6] * a[3];
    k[5] = a[10] * a[15] - a[14] * a[11], k[4] = a[9] * a[15] - a[13] * a[11];
    k[3] = a[9] * a[14] - a[13] * a[10], k[2] = a[8] * a[15] - a[12] * a[11];
    k[1] = a[8] * a[14] - a[12] * a[10], k[0] = a[8] * a[13] - a[12] * a[9];
}

/* horn.c's adjugate_column: column c of the adjugate of a from its minors */
static void lf_horn_adjugate_column(const double a[16], const double s[6], const double k[6], int c, double q[4])
{
    switch (c) {
    case 0:
        q[0] = a[5] * k[5] - a[6] * k[4] + a[7] * k[3];
        q[1] = -a[4] * k[5] + a[6] * k[2] - a[7] * k[1];
        q[2] = a[4] * k[4] - a[5] * k[2] + a[7] * k[0];
        q[3] = -a[4] * k[3] + a[5] * k[1] - a[6] * k[0];
        break;
    case 1:
        q[0] = -a[1] * k[5] + a[2] * k[4] - a[3] * k[3];
        q[1] = a[0] * k[5] - a[2] * k[2] + a[3] * k[1];
        q[2] = -a[0] * k[4] + a[1] * k[2] - a[3] * k[0];
        q[3] = a[0] * k[3] - a[1] * k[1] + a[2] * k[0];
        break;
    case 2:
        q[0] = a[13] * s[5] - a[14] * s[4] + a[15] * s[3];
        q[1] = -a[12] * s[5] + a[14] * s[2] - a[15] * s[1];
        q[2] = a[12] * s[4] - a[13] * s[2] + a[15] * s[0];
        q[3] = -a[12] * s[3] + a[13] * s[1] - a[14] * s[0];
        break;
    default:
        q[0] = -a[9] * s[5] + a[10] * s[4] - a[11] * s[3];
        q[1] = a[8] * s[5] - a[10] * s[2] + a[11] * s[1];
        q[2] = -a[8] * s[4] + a[9] * s[2] - a[11] * s[0];
        q[3] = a[8] * s[3] - a[9] * s[1] + a[10] * s[0];
        break;
    }
}

/* sac__rotation_horn (geometry/horn.h): U and SAC_LF_NONFINITE where H is not finite; the
 * zero-H and double-root fallbacks are lf_polar_u, as horn.c's are sac__polar3_rotation. */
static unsigned lf_rotation_horn(const double H[9], double bound, double U[9])
{
    double m = 0.0;
    int finite = 1;
    for (int i = 0; i < 9; i++) {
        finite &= isfinite(H[i]) != 0;
        const double x = fabs(H[i]);
        m = x > m ? x : m;
    }
    if (!finite || m == 0.0) return lf_polar_u(H, U);
    const double inv = 1.0 / m;
    double h[9], f2 = 0.0;
    for (int i = 0; i < 9; i++) {
        h[i] = H[i] * inv;
        f2 += h[i] * h[i];
    }
    double a[16];
    a[0] = h[0] + h[4] + h[8];
    a[5] = h[0] - h[4] - h[8];
    a[10] = -h[0] + h[4] - h[8];
    a[15] = -h[0] - h[4] + h[8];
    a[1] = a[4] = h[7] - h[5];
    a[2] = a[8] = h[2] - h[6];
    a[3] = a[12] = h[3] - h[1];
    a[6] = a[9] = h[3] + h[1];
    a[7] = a[13] = h[2] + h[6];
    a[11] = a[14] = h[7] + h[5];
    const double dh = h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6]) +
                      h[2] * (h[3] * h[7] - h[4] * h[6]);
    double s[6], kk[6];
    lf_horn_minors(a, s, kk);
    const double c2 = -2.0 * f2, c1 = -8.0 * dh,
                 c0 = s[0] * kk[5] - s[1] * kk[4] + s[2] * kk[3] + s[3] * kk[2] - s[4] * kk[1] + s[5] * kk[0];
    double lam = bound * inv;
    const double lmax = sqrt(3.0 * f2);
    if (!(lam > 0.0) || !(lam <= lmax)) lam = lmax;
    for (int it = 0; it < SAC_LF_HORN_MAX_NEWTON; it++) {
        const double l2 = lam * lam;
        const double p = (l2 + c2) * l2 + c1 * lam + c0, dp = (4.0 * l2 + 2.0 * c2) * lam + c1;
        if (!(dp > 0.0)) break;
        const double d = p / dp;
        lam -= d;
        if (!(fabs(d) > 1e-14 * lam)) break;
    }
    a[0] -= lam, a[5] -= lam, a[10] -= lam, a[15] -= lam;
    lf_horn_minors(a, s, kk);
    const double diag[4] = {-(a[5] * kk[5] - a[6] * kk[4] + a[7] * kk[3]), -(a[0] * kk[5] - a[2] * kk[2] + a[3] * kk[1]),
                            -(a[12] * s[4] - a[13] * s[2] + a[15] * s[0]), -(a[8] * s[3] - a[9] * s[1] + a[10] * s[0])};
    double q[4];
    int k = 0;
    for (int c = 1; c < 4; c++)
        if (diag[c] > diag[k]) k = c;
    if (!(diag[k] > 1e-8 * f2 * sqrt(f2))) return lf_polar_u(H, U);
    lf_horn_adjugate_column(a, s, kk, k, q);
    const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    const double sc = 1.0 / n2, t = 2.0 * sc;
    U[0] = (q[0] * q[0] + q[1] * q[1] - q[2] * q[2] - q[3] * q[3]) * sc;
    U[4] = (q[0] * q[0] - q[1] * q[1] + q[2] * q[2] - q[3] * q[3]) * sc;
    U[8] = (q[0] * q[0] - q[1] * q[1] - q[2] * q[2] + q[3] * q[3]) * sc;
    U[1] = (q[1] * q[2] - q[0] * q[3]) * t;
    U[3] = (q[1] * q[2] + q[0] * q[3]) * t;
    U[2] = (q[1] * q[3] + q[0] * q[2]) * t;
    U[6] = (q[1] * q[3] - q[0] * q[2]) * t;
    U[5] = (q[2] * q[3] - q[0] * q[1]) * t;
    U[7] = (q[2] * q[3] + q[0] * q[1]) * t;
    return 0u;
}

/* ridge_solve of local_fit.c: J = (H + lambda R)(P + lambda I)^-1 in place of R = J unless
 * P + lambda I is singular or the map's Frobenius norm exceeds sqrt(3) SAC_LF_MAX_STRETCH;
 * H and P are consumed. horn: the inverse of SAC_FIT_ARITH_HORN. */
static void lf_ridge_solve(int horn, double ridge, double H[9], double P[9], double J[9])
{
    const double lambda = ridge * (P[0] + P[4] + P[8]) / 3.0;
    for (int k = 0; k < 9; k++) H[k] += lambda * J[k];
    for (int k = 0; k < 3; k++) P[4 * k] += lambda;
    double M[9];
    if (!lf_inverse3_by(P, horn, M)) return;
    double A[9], norm2 = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            A[3 * r + c] = H[3 * r] * M[c] + H[3 * r + 1] * M[3 + c] + H[3 * r + 2] * M[6 + c];
            norm2 += A[3 * r + c] * A[3 * r + c];
        }
    if (!(norm2 <= 3.0 * SAC_LF_MAX_STRETCH * SAC_LF_MAX_STRETCH)) return;
    for (int k = 0; k < 9; k++) J[k] = A[k];
}

__kernel void sac_local_fit(uint nrings, double ridge, uint arith, __global const uint *start, __global const double *p,
                            __global const double *q, __global const double *w, __global double *out,
                            __global int *ok)
{
    const uint i = (uint)get_global_id(0);
    if (i >= nrings) return;
    const uint j0 = start[i], count = start[i + 1] - j0;
    ok[i] = 0;
    if (count < 3 || arith > SAC_LF_ARITH_HORN) return;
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
    double H[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, P[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, J[9];
    if (arith == SAC_LF_ARITH_HORN) {
        /* local_fit_horn: one pass for H, the scatter's 6 sums S (xx yy zz xy xz yz) and gb */
        double S[6] = {0, 0, 0, 0, 0, 0}, gb = 0;
        for (uint j = j0; j < j0 + count; j++) {
            const size_t o = 3 * (size_t)j;
            const double da[3] = {p[o] - pc[0], p[o + 1] - pc[1], p[o + 2] - pc[2]};
            const double db[3] = {q[o] - qc[0], q[o + 1] - qc[1], q[o + 2] - qc[2]};
            const double wb[3] = {w[j] * db[0], w[j] * db[1], w[j] * db[2]};
            const double wa[3] = {w[j] * da[0], w[j] * da[1], w[j] * da[2]};
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) H[3 * r + c] += wb[r] * da[c];
            S[0] += wa[0] * da[0], S[1] += wa[1] * da[1], S[2] += wa[2] * da[2];
            S[3] += wa[0] * da[1], S[4] += wa[0] * da[2], S[5] += wa[1] * da[2];
            gb += wb[0] * db[0] + wb[1] * db[1] + wb[2] * db[2];
        }
        const double ga = S[0] + S[1] + S[2];
        if (lf_rotation_horn(H, sqrt(ga * gb), J) & SAC_LF_NONFINITE) return;
        P[0] = S[0], P[1] = S[3], P[2] = S[4], P[3] = S[3], P[4] = S[1], P[5] = S[5], P[6] = S[4], P[7] = S[5], P[8] = S[2];
    } else {
        for (uint j = j0; j < j0 + count; j++)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++)
                    H[3 * r + c] += w[j] * (q[3 * (size_t)j + (size_t)r] - qc[r]) * (p[3 * (size_t)j + (size_t)c] - pc[c]);
        if (lf_polar_u(H, J) & SAC_LF_NONFINITE) return;
        if (ridge > 0)
            for (uint j = j0; j < j0 + count; j++)
                for (int r = 0; r < 3; r++)
                    for (int c = 0; c < 3; c++)
                        P[3 * r + c] += w[j] * (p[3 * (size_t)j + (size_t)r] - pc[r]) * (p[3 * (size_t)j + (size_t)c] - pc[c]);
    }
    if (ridge > 0) lf_ridge_solve(arith == SAC_LF_ARITH_HORN, ridge, H, P, J);
    for (int r = 0; r < 3; r++) {
        out[15 * (size_t)i + (size_t)r] = pc[r];
        out[15 * (size_t)i + 3 + (size_t)r] = qc[r];
    }
    for (int k = 0; k < 9; k++) out[15 * (size_t)i + 6 + (size_t)k] = J[k];
    ok[i] = 1;
}
#endif
