/* polar.cl - 3x3 polar decomposition J = U P per triangle, U in SO(3), P symmetric (eq 3-4).
 *
 * The same algorithm as libsac/src/geometry/polar.c, step for step, so that the two agree to
 * rounding: one-sided (Hestenes) Jacobi SVD of J scaled to max |entry| = 1, columns sorted by
 * decreasing norm with determinant-keeping swaps, Givens QR (W in SO(3), R22 carrying the sign
 * of det J), U = W V^T, P = sym(U^T J) from the unscaled J. Read polar.c for the reasons.
 *
 * Layout: one work-item per matrix; J, U and P are nine planes (X[k*m + j], k the row-major
 * entry) so that neighbouring work-items touch neighbouring addresses (coalesced on GPUs);
 * flags (SAC_POLAR_* of polar.h) one byte per matrix. Local size 64 (the launcher's).
 *
 * Precision. REAL = double (SAC_FP64, cl_khr_fp64) or float. The polar decomposition feeds the
 * encoder only (the decoder never decomposes), so running it in float on a device without
 * fp64 changes what is quantized by far less than the 18-bit quantization step, and a decoder
 * reproduces whatever the encoder sent: it cannot make encoder and decoder disagree. The
 * thresholds follow the working precision (SAC_EPS = DBL_EPSILON or FLT_EPSILON): the
 * orthogonality test |cos| <= 4 eps of polar.c, hence ~eps relative error in the singular
 * directions. Near-singular J in float: with s1 >= s2 >= |s3| the singular values and s3
 * signed (negative when det J < 0), U agrees with the C path to about
 * FLT_EPSILON s1 / (s2 + s3). A collapsing triangle (s3 -> 0, s2 ~ s1) keeps an accurate U:
 * U = W V^T is continuous through det J = 0 in this signed SVD, so it does not matter that
 * float cannot tell the sign of a det J below ~FLT_EPSILON s1^3. The bound is unbounded only
 * where U itself is not unique (rank <= 1, or det J < 0 with s2 = |s3|); P = sym(U^T J) and
 * U P = J hold to ~FLT_EPSILON |J| regardless. Flags: FLIPPED needs the sign of s3, so in
 * float it may differ from the C path where |s3| < ~FLT_EPSILON s1; SINGULAR keeps the C rule
 * (|s3| <= 1e-10 s1), which in float catches only an s3 lost to rounding (~1e-7 s1), so its
 * count may differ for 1e-10 < |s3| / s1 < ~1e-7. Flags are statistics, not data.
 *
 * FP_CONTRACT OFF: no fused multiply-add, as in the C path on x86-64. Every operation here is
 * +, -, *, /, sqrt or a compare, all correctly rounded in OpenCL double as in C, so the double
 * kernel can reproduce the C path bit for bit (it does on PoCL); the tests only ask
 * for 1e-12. OpenCL C 1.2; no printf, no extension beyond cl_khr_fp64. */
#ifndef SAC_CL_PRELUDE
#define SAC_CL_PRELUDE
#ifdef SAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif
#pragma OPENCL FP_CONTRACT OFF
#ifndef REAL
#define REAL float
#define REAL3 float3
#endif
typedef REAL real;
#ifdef SAC_FP64
#define K(x) (x)                      /* a literal in the working precision */
#define SAC_EPS 2.220446049250313e-16 /* DBL_EPSILON */
#else
#define K(x) (x##f)
#define SAC_EPS 1.1920928955078125e-7f /* FLT_EPSILON */
#endif
#endif /* SAC_CL_PRELUDE */

#ifndef SAC_CL_POLAR
#define SAC_CL_POLAR

#define SAC_POLAR_FLIPPED 1u
#define SAC_POLAR_SINGULAR 2u
#define SAC_POLAR_NONFINITE 4u
#define SAC_POLAR_MAX_SWEEPS 12
#define SAC_POLAR_ORTHO_TOL2 (K(16.0) * SAC_EPS * SAC_EPS) /* (4 eps)^2 */

/* Columns p, q of M <- (c p - s q, s p + c q). */
static void sac_rotate_cols(real *M, const int p, const int q, const real c, const real s)
{
    for (int r = 0; r < 3; r++) {
        const real x = M[3 * r + p], y = M[3 * r + q];
        M[3 * r + p] = c * x - s * y;
        M[3 * r + q] = s * x + c * y;
    }
}

/* Rows p, q of M <- (c p + s q, -s p + c q). */
static void sac_rotate_rows(real *M, const int p, const int q, const real c, const real s)
{
    for (int k = 0; k < 3; k++) {
        const real x = M[3 * p + k], y = M[3 * q + k];
        M[3 * p + k] = c * x + s * y;
        M[3 * q + k] = -s * x + c * y;
    }
}

/* Columns (p, q) <- (q, -p): a quarter turn keeps the determinant. */
static void sac_swap_cols(real *M, const int p, const int q)
{
    for (int r = 0; r < 3; r++) {
        const real x = M[3 * r + p];
        M[3 * r + p] = M[3 * r + q];
        M[3 * r + q] = -x;
    }
}

/* One Hestenes rotation orthogonalizing columns p, q of B (V follows); 0 if none was needed. */
static int sac_jacobi_pair(real *B, real *V, const int p, const int q)
{
    real alpha = 0, beta = 0, gamma = 0;
    for (int r = 0; r < 3; r++) {
        const real x = B[3 * r + p], y = B[3 * r + q];
        alpha += x * x;
        beta += y * y;
        gamma += x * y;
    }
    if (!(gamma * gamma > SAC_POLAR_ORTHO_TOL2 * alpha * beta)) return 0;
    const real d = beta - alpha, g2 = K(2.0) * gamma;
    const real t = (d >= 0 ? g2 : -g2) / (fabs(d) + sqrt(d * d + g2 * g2));
    const real c = K(1.0) / sqrt(K(1.0) + t * t), s = c * t;
    if (s == 0) return 0;
    sac_rotate_cols(B, p, q, c, s);
    sac_rotate_cols(V, p, q, c, s);
    return 1;
}

/* Rotates rows p, q of R (and Qt) so that R[q][k] becomes 0. */
static void sac_givens_zero(real *R, real *Qt, const int p, const int q, const int k)
{
    const real a = R[3 * p + k], b = R[3 * q + k];
    const real r = sqrt(a * a + b * b);
    real c = 1, s = 0;
    if (r > 0) {
        c = a / r;
        s = b / r;
    }
    sac_rotate_rows(R, p, q, c, s);
    sac_rotate_rows(Qt, p, q, c, s);
    R[3 * q + k] = 0;
}

static real sac_colnorm2(const real *M, const int k)
{
    return M[k] * M[k] + M[3 + k] * M[3 + k] + M[6 + k] * M[6 + k];
}

/* Sorts columns p < q by decreasing norm (n holds the squared norms). */
static void sac_sort_pair(real *n, real *B, real *V, const int p, const int q)
{
    if (n[p] < n[q]) {
        const real x = n[p];
        n[p] = n[q];
        n[q] = x;
        sac_swap_cols(B, p, q);
        sac_swap_cols(V, p, q);
    }
}

/* J = U P for one row-major matrix (private arrays); returns the SAC_POLAR_* flags. */
static uint sac_polar3(const real *J, real *U, real *P)
{
    real m = 0;
    int finite = 1;
    for (int i = 0; i < 9; i++) {
        finite &= isfinite(J[i]) ? 1 : 0;
        const real x = fabs(J[i]);
        m = x > m ? x : m;
    }
    if (!finite || m == 0) {
        for (int i = 0; i < 9; i++) {
            U[i] = (i % 4 == 0) ? K(1.0) : K(0.0);
            P[i] = J[i];
        }
        return finite ? SAC_POLAR_SINGULAR : SAC_POLAR_NONFINITE;
    }
    real B[9], V[9], Qt[9];
    const real inv = K(1.0) / m;
    for (int i = 0; i < 9; i++) {
        B[i] = J[i] * inv;
        V[i] = (i % 4 == 0) ? K(1.0) : K(0.0);
        Qt[i] = V[i];
    }
    for (int sweep = 0; sweep < SAC_POLAR_MAX_SWEEPS; sweep++) {
        int rotated = sac_jacobi_pair(B, V, 0, 1);
        rotated |= sac_jacobi_pair(B, V, 0, 2);
        rotated |= sac_jacobi_pair(B, V, 1, 2);
        if (!rotated) break;
    }
    real n[3];
    n[0] = sac_colnorm2(B, 0);
    n[1] = sac_colnorm2(B, 1);
    n[2] = sac_colnorm2(B, 2);
    sac_sort_pair(n, B, V, 0, 1);
    sac_sort_pair(n, B, V, 0, 2);
    sac_sort_pair(n, B, V, 1, 2);

    sac_givens_zero(B, Qt, 0, 1, 0);
    sac_givens_zero(B, Qt, 0, 2, 0);
    sac_givens_zero(B, Qt, 1, 2, 1);

    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            U[3 * i + j] = Qt[i] * V[3 * j] + Qt[3 + i] * V[3 * j + 1] + Qt[6 + i] * V[3 * j + 2];
    real G[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            G[3 * i + j] = U[i] * J[j] + U[3 + i] * J[3 + j] + U[6 + i] * J[6 + j];
    for (int i = 0; i < 3; i++) {
        P[4 * i] = G[4 * i];
        for (int j = i + 1; j < 3; j++) {
            const real x = K(0.5) * (G[3 * i + j] + G[3 * j + i]);
            P[3 * i + j] = x;
            P[3 * j + i] = x;
        }
    }
    uint flags = 0;
    const real smax = B[0], smin = B[8];
    if (smin < 0) flags |= SAC_POLAR_FLIPPED;
    if (fabs(smin) <= K(1e-10) * smax) flags |= SAC_POLAR_SINGULAR;
    return flags;
}

#endif /* SAC_CL_POLAR */

/* m matrices: J, U, P as nine planes each; flags one byte per matrix. */
__kernel void sac_polar(const uint m, __global const real *J, __global real *U, __global real *P,
                        __global uchar *flags)
{
    const uint j = get_global_id(0);
    if (j >= m) return;
    real Jj[9], Uj[9], Pj[9];
    for (int k = 0; k < 9; k++) Jj[k] = J[k * m + j];
    const uint f = sac_polar3(Jj, Uj, Pj);
    for (int k = 0; k < 9; k++) {
        U[k * m + j] = Uj[k];
        P[k * m + j] = Pj[k];
    }
    flags[j] = (uchar)f;
}
