/* polar.c - polar decomposition of a 3x3 matrix, J = U P, U in SO(3), P symmetric (eq 3-4).
 *
 * Method: an SVD J = W S V^T built from plane rotations only, then U = W V^T, P = sym(U^T J).
 *  1. One-sided (Hestenes) Jacobi on the columns of B = J V, V = I at first. Each rotation is
 *     computed from the current columns of B, not from J^T J, so at the end the columns are
 *     orthogonal to eps relative to their own norms: the condition number is never squared and
 *     thin (near-singular) triangles keep an accurate U.
 *  2. Columns sorted by decreasing norm; a swap negates one column, so V stays in SO(3).
 *  3. Givens QR of B: W in SO(3), R = W^T B diagonal up to rounding, R00, R11 >= 0, and R22
 *     carrying the sign of det J. So for det J < 0 the smallest singular value is the negative
 *     one: U is the rotation nearest to J and P has one negative eigenvalue. Zero columns
 *     (rank-deficient J) give identity rotations, so W, hence U, is always defined.
 *  4. P = (U^T J + J^T U) / 2 from the input J: exactly symmetric, and U P - J = U antisym(U^T J)
 *     stays at rounding level.
 * Why not Higham's scaled Newton iteration: it needs J^-1 (fails on singular J), and for
 * det J < 0 it converges to an orthogonal factor with det -1, which then needs an eigensolve to
 * repair. Why not Jacobi on J^T J alone: squaring loses the small singular values. Everything
 * here is rotations with c^2 + s^2 = 1, a bounded sweep loop and a few selects, so it ports to an
 * OpenCL kernel line for line (with a fixed sweep count there if divergence matters).
 */
#include "geometry/polar.h"

#include <float.h>
#include <math.h>

#define ORTHO_TOL2 (16.0 * DBL_EPSILON * DBL_EPSILON) /* (4 eps)^2 */

/* Element (r, c) of a row-major 3x3 matrix is M[3 * r + c]. */

/* Columns p, q of M <- (c p - s q, s p + c q). */
static void rotate_cols(double M[9], int p, int q, double c, double s)
{
    for (int r = 0; r < 3; r++) {
        double x = M[3 * r + p], y = M[3 * r + q];
        M[3 * r + p] = c * x - s * y;
        M[3 * r + q] = s * x + c * y;
    }
}

/* Rows p, q of M <- (c p + s q, -s p + c q). */
static void rotate_rows(double M[9], int p, int q, double c, double s)
{
    for (int k = 0; k < 3; k++) {
        double x = M[3 * p + k], y = M[3 * q + k];
        M[3 * p + k] = c * x + s * y;
        M[3 * q + k] = -s * x + c * y;
    }
}

/* Columns (p, q) <- (q, -p): a quarter turn, so the determinant is kept. */
static void swap_cols(double M[9], int p, int q)
{
    for (int r = 0; r < 3; r++) {
        double x = M[3 * r + p];
        M[3 * r + p] = M[3 * r + q];
        M[3 * r + q] = -x;
    }
}

/* One Hestenes rotation making columns p and q of B orthogonal; V follows. Returns 0 when
 * the pair was already orthogonal to working precision (no rotation applied). */
static int jacobi_pair(double B[9], double V[9], int p, int q)
{
    double alpha = 0.0, beta = 0.0, gamma = 0.0;
    for (int r = 0; r < 3; r++) {
        double x = B[3 * r + p], y = B[3 * r + q];
        alpha += x * x;
        beta += y * y;
        gamma += x * y;
    }
    /* Orthogonal to working precision: |cos| <= 4 eps. The dot product's own rounding is about
     * 1.5 eps, so a tighter bound makes the sweeps oscillate on rounding noise (seen at 1 eps).
     * Squared (no sqrt); written as !(a > b) so zero columns (0 > 0 is false) are skipped. */
    if (!(gamma * gamma > ORTHO_TOL2 * alpha * beta)) return 0;
    /* t = tan(angle), the smaller root of t^2 + 2 zeta t - 1 = 0, zeta = (beta - alpha) / (2 gamma)
     * (|angle| <= pi/4, which is what converges), multiplied through by 2 |gamma| to save a
     * division; B is scaled, so d^2 + 4 gamma^2 cannot overflow. */
    double d = beta - alpha, g2 = 2.0 * gamma;
    double t = (d >= 0.0 ? g2 : -g2) / (fabs(d) + sqrt(d * d + g2 * g2));
    double c = 1.0 / sqrt(1.0 + t * t), s = c * t;
    if (s == 0.0) return 0; /* t underflowed: orthogonal as far as doubles go */
    rotate_cols(B, p, q, c, s);
    rotate_cols(V, p, q, c, s);
    return 1;
}

/* Rotates rows p, q of R (and of Qt) so that R[q][k] becomes 0. */
static void givens_zero(double R[9], double Qt[9], int p, int q, int k)
{
    double a = R[3 * p + k], b = R[3 * q + k];
    double r = sqrt(a * a + b * b);
    double c = 1.0, s = 0.0;
    if (r > 0.0) {
        c = a / r;
        s = b / r;
    }
    rotate_rows(R, p, q, c, s);
    rotate_rows(Qt, p, q, c, s);
    R[3 * q + k] = 0.0; /* exact zero: R is triangular by construction */
}

static double colnorm2(const double M[9], int k)
{
    return M[k] * M[k] + M[3 + k] * M[3 + k] + M[6 + k] * M[6 + k];
}

/* sac__polar3, or its U alone where P is NULL (the flags then only say NONFINITE or SINGULAR
 * for a zero J): one body, so that both give U bit for bit alike. */
static unsigned polar_core(const double J[9], double U[9], double P[9])
{
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double m = 0.0;
    int finite = 1;
    for (int i = 0; i < 9; i++) {
        finite &= isfinite(J[i]) != 0;
        double x = fabs(J[i]);
        m = x > m ? x : m;
    }
    if (!finite || m == 0.0) {
        for (int i = 0; i < 9; i++) {
            U[i] = I3[i];
            if (P) P[i] = J[i];
        }
        return finite ? SAC_POLAR_SINGULAR : SAC_POLAR_NONFINITE;
    }

    /* Scale to max |entry| = 1: squared column norms can neither overflow nor underflow
     * early. Only directions matter for U; P is computed from the unscaled J below. */
    double B[9], V[9], Qt[9];
    double inv = 1.0 / m;
    for (int i = 0; i < 9; i++) {
        B[i] = J[i] * inv;
        V[i] = I3[i];
        Qt[i] = I3[i];
    }

    for (int sweep = 0; sweep < SAC_POLAR_MAX_SWEEPS; sweep++) {
        int rotated = jacobi_pair(B, V, 0, 1);
        rotated |= jacobi_pair(B, V, 0, 2);
        rotated |= jacobi_pair(B, V, 1, 2);
        if (!rotated) break;
    }

    /* Sort columns by decreasing norm (a 3-element network; ties keep their order). */
    double n[3] = {colnorm2(B, 0), colnorm2(B, 1), colnorm2(B, 2)};
    static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (int k = 0; k < 3; k++) {
        int p = pairs[k][0], q = pairs[k][1];
        if (n[p] < n[q]) {
            double x = n[p];
            n[p] = n[q];
            n[q] = x;
            swap_cols(B, p, q);
            swap_cols(V, p, q);
        }
    }

    /* QR by Givens: B becomes R, Qt = W^T. */
    givens_zero(B, Qt, 0, 1, 0);
    givens_zero(B, Qt, 0, 2, 0);
    givens_zero(B, Qt, 1, 2, 1);

    /* U = W V^T: U[i][j] = sum_k Qt[k][i] V[j][k]. */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            U[3 * i + j] = Qt[i] * V[3 * j] + Qt[3 + i] * V[3 * j + 1] + Qt[6 + i] * V[3 * j + 2];

    if (!P) return 0;
    /* P = sym(U^T J). */
    double G[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            G[3 * i + j] = U[i] * J[j] + U[3 + i] * J[3 + j] + U[6 + i] * J[6 + j];
    for (int i = 0; i < 3; i++) {
        P[4 * i] = G[4 * i];
        for (int j = i + 1; j < 3; j++) {
            double x = 0.5 * (G[3 * i + j] + G[3 * j + i]);
            P[3 * i + j] = x;
            P[3 * j + i] = x;
        }
    }

    unsigned flags = 0;
    double smax = B[0], smin = B[8]; /* R00 >= |R11| >= |R22|, R22 signed */
    if (smin < 0.0) flags |= SAC_POLAR_FLIPPED;
    if (fabs(smin) <= SAC_POLAR_SINGULAR_RTOL * smax) flags |= SAC_POLAR_SINGULAR;
    return flags;
}

unsigned sac__polar3(const double J[9], double U[9], double P[9]) { return polar_core(J, U, P); }

unsigned sac__polar3_rotation(const double J[9], double U[9]) { return polar_core(J, U, NULL); }

unsigned sac__polar3_batch(size_t count, const double *J, double *U, double *P,
                           size_t *flipped, size_t *singular)
{
    unsigned all = 0;
    size_t nf = 0, ns = 0;
    for (size_t j = 0; j < count; j++) {
        unsigned f = sac__polar3(J + 9 * j, U + 9 * j, P + 9 * j);
        nf += (f & SAC_POLAR_FLIPPED) != 0;
        ns += (f & SAC_POLAR_SINGULAR) != 0;
        all |= f;
    }
    if (flipped) *flipped = nf;
    if (singular) *singular = ns;
    return all;
}
