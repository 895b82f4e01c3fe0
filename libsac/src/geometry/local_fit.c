/* local_fit.c - rigid and ridge-regularized affine fits of a point set (see local_fit.h). */
#include "geometry/local_fit.h"

#include <math.h>

#include "geometry/horn.h"
#include "geometry/polar.h"

/* M = A^-1 by cofactors, each divided by det (one_division 0) or times 1 / det (1, major 2's
 * ridge solve); 0 where det is not positive and finite. */
static int inverse3(const double A[9], int one_division, double M[9])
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

int sac__inverse3(const double A[9], double M[9]) { return inverse3(A, 0, M); }

/* The weighted centroids (the same arithmetic in both formats). */
static void centroids(size_t count, const double *p, const double *q, const double *w, double pc[3], double qc[3])
{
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
}

/* J = A = (H + lambda R)(P + lambda I)^-1 in place of R = J, unless A is not to be trusted
 * (local_fit.h). P: the scatter before the ridge; H is consumed. */
static void ridge_solve(int horn, double ridge, double H[9], double P[9], double J[9])
{
    const double lambda = ridge * (P[0] + P[4] + P[8]) / 3.0;
    for (int i = 0; i < 9; i++) H[i] += lambda * J[i];
    for (int i = 0; i < 3; i++) P[4 * i] += lambda;
    double M[9];
    if (!inverse3(P, horn, M)) return; /* all points at one place: the rigid fit stands */
    double A[9], norm2 = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            A[3 * r + c] = H[3 * r] * M[c] + H[3 * r + 1] * M[3 + c] + H[3 * r + 2] * M[6 + c];
            norm2 += A[3 * r + c] * A[3 * r + c];
        }
    /* A reference ring that has (nearly) collapsed gives a map that blows its offsets up
     * without bound: beyond an RMS stretch of SAC_LOCAL_FIT_MAX_STRETCH the rigid fit stands. */
    if (!(norm2 <= 3.0 * SAC_LOCAL_FIT_MAX_STRETCH * SAC_LOCAL_FIT_MAX_STRETCH)) return;
    for (int i = 0; i < 9; i++) J[i] = A[i];
}

void sac__local_fit_prepare(size_t count, const double *q, const double *w, sac_fit_ring *ring)
{
    ring->count = count;
    ring->q = q;
    ring->w = w;
    if (count < 3 || count > SAC_LOCAL_FIT_MAX_POINTS) return;
    /* the same operations, in the same order, as centroids() and local_fit_horn's loop did on q */
    double wsum = 0, qc[3] = {0, 0, 0};
    for (size_t i = 0; i < count; i++) {
        wsum += w[i];
        for (int r = 0; r < 3; r++) qc[r] += w[i] * q[3 * i + (size_t)r];
    }
    ring->inv = 1.0 / wsum;
    for (int r = 0; r < 3; r++) ring->qc[r] = qc[r] * ring->inv;
    double gb = 0;
    for (size_t i = 0; i < count; i++) {
        const double *b = q + 3 * i;
        const double db[3] = {b[0] - ring->qc[0], b[1] - ring->qc[1], b[2] - ring->qc[2]};
        double *wb = ring->wb + 3 * i;
        for (int r = 0; r < 3; r++) wb[r] = w[i] * db[r];
        gb += wb[0] * db[0] + wb[1] * db[1] + wb[2] * db[2];
    }
    ring->gb = gb;
}

/* SAC_FIT_ARITH_HORN: one pass over the reference points for H, the scatter P (6 sums: it is
 * symmetric); the bound of Horn's eigenvalue from P's trace and the ring's gb. identity: J
 * starts at I instead of Horn's rotation (the fits toward the identity). */
static int local_fit_horn(const sac_fit_ring *ring, const double *p, double ridge, int identity, double pc[3], double J[9])
{
    const size_t count = ring->count;
    const double *w = ring->w;
    for (int r = 0; r < 3; r++) pc[r] = 0;
    for (size_t i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) pc[r] += w[i] * p[3 * i + (size_t)r];
    for (int r = 0; r < 3; r++) pc[r] *= ring->inv;
    double H[9] = {0}, S[6] = {0}; /* S: P's xx yy zz xy xz yz */
    for (size_t i = 0; i < count; i++) {
        const double *a = p + 3 * i, *wb = ring->wb + 3 * i;
        const double da[3] = {a[0] - pc[0], a[1] - pc[1], a[2] - pc[2]};
        const double wa[3] = {w[i] * da[0], w[i] * da[1], w[i] * da[2]};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) H[3 * r + c] += wb[r] * da[c];
        S[0] += wa[0] * da[0], S[1] += wa[1] * da[1], S[2] += wa[2] * da[2];
        S[3] += wa[0] * da[1], S[4] += wa[0] * da[2], S[5] += wa[1] * da[2];
    }
    const double ga = S[0] + S[1] + S[2]; /* sqrt(ga gb) bounds Horn's eigenvalue (Cauchy-Schwarz) */
    if (identity) {
        for (int i = 0; i < 9; i++) {
            if (!isfinite(H[i])) return 0; /* where Horn's rotation says SAC_POLAR_NONFINITE */
            J[i] = i % 4 == 0 ? 1.0 : 0.0;
        }
    } else if (sac__rotation_horn(H, sqrt(ga * ring->gb), J) & SAC_POLAR_NONFINITE) {
        return 0;
    }
    if (!(ridge > 0)) return 1;
    double P[9] = {S[0], S[3], S[4], S[3], S[1], S[5], S[4], S[5], S[2]};
    ridge_solve(1, ridge, H, P, J);
    return 1;
}

/* SAC_FIT_ARITH_POLAR: H in one pass and P in a second, the rotation by sac__polar3. */
static int local_fit_polar(size_t count, const double *p, const double *q, const double *w, double ridge, double pc[3],
                           double qc[3], double J[9])
{
    centroids(count, p, q, w, pc, qc);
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
    double P[9] = {0};
    for (size_t i = 0; i < count; i++) {
        const double *a = p + 3 * i;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) P[3 * r + c] += w[i] * (a[r] - pc[r]) * (a[c] - pc[c]);
    }
    ridge_solve(0, ridge, H, P, J);
    return 1;
}

int sac__local_fit_from(sac_fit_arith arith, const sac_fit_ring *ring, const double *p, double ridge, double pc[3], double qc[3],
                        double J[9])
{
    if (ring->count < 3) return 0;
    if (arith != SAC_FIT_ARITH_HORN) return local_fit_polar(ring->count, p, ring->q, ring->w, ridge, pc, qc, J);
    for (int r = 0; r < 3; r++) qc[r] = ring->qc[r];
    return local_fit_horn(ring, p, ridge, 0, pc, J);
}

int sac__local_fit_identity_from(const sac_fit_ring *ring, const double *p, double ridge, double pc[3], double qc[3], double J[9])
{
    if (ring->count < 3 || ring->count > SAC_LOCAL_FIT_MAX_POINTS) return 0;
    for (int r = 0; r < 3; r++) qc[r] = ring->qc[r];
    return local_fit_horn(ring, p, ridge, 1, pc, J);
}

int sac__local_fit(sac_fit_arith arith, size_t count, const double *p, const double *q, const double *w, double ridge,
                   double pc[3], double qc[3], double J[9])
{
    if (count < 3) return 0;
    if (arith != SAC_FIT_ARITH_HORN || count > SAC_LOCAL_FIT_MAX_POINTS) {
        if (arith == SAC_FIT_ARITH_HORN) return 0; /* the format's rings hold at most 16 points */
        return local_fit_polar(count, p, q, w, ridge, pc, qc, J);
    }
    sac_fit_ring ring;
    sac__local_fit_prepare(count, q, w, &ring);
    return sac__local_fit_from(arith, &ring, p, ridge, pc, qc, J);
}

void sac__cofactors3_lanes(const double A[9][SAC_HORN_LANES], double c[9][SAC_HORN_LANES], double det[SAC_HORN_LANES])
{
    for (int l = 0; l < SAC_HORN_LANES; l++) { /* inverse3's products, in its order */
        c[0][l] = A[4][l] * A[8][l] - A[5][l] * A[7][l], c[1][l] = A[2][l] * A[7][l] - A[1][l] * A[8][l];
        c[2][l] = A[1][l] * A[5][l] - A[2][l] * A[4][l], c[3][l] = A[5][l] * A[6][l] - A[3][l] * A[8][l];
        c[4][l] = A[0][l] * A[8][l] - A[2][l] * A[6][l], c[5][l] = A[2][l] * A[3][l] - A[0][l] * A[5][l];
        c[6][l] = A[3][l] * A[7][l] - A[4][l] * A[6][l], c[7][l] = A[1][l] * A[6][l] - A[0][l] * A[7][l];
        c[8][l] = A[0][l] * A[4][l] - A[1][l] * A[3][l];
        det[l] = A[0][l] * c[0][l] + A[1][l] * c[3][l] + A[2][l] * c[6][l];
    }
}

/* ridge_solve (horn 1) of each lane l with ok[l], J[i][l] in place */
static void ridge_solve_lanes(double ridge, double H[9][SAC_HORN_LANES], double P[9][SAC_HORN_LANES], const int ok[SAC_HORN_LANES],
                              double J[9][SAC_HORN_LANES])
{
    enum { L = SAC_HORN_LANES };
    double A[9][L], c[9][L], det[L], id[L], norm2[L];
    for (int l = 0; l < L; l++) {
        const double lambda = ridge * (P[0][l] + P[4][l] + P[8][l]) / 3.0;
        for (int i = 0; i < 9; i++) H[i][l] += lambda * J[i][l];
        for (int i = 0; i < 3; i++) P[4 * i][l] += lambda;
    }
    sac__cofactors3_lanes((const double(*)[L])P, c, det);
    for (int l = 0; l < L; l++) id[l] = 1.0 / det[l], norm2[l] = 0;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            for (int l = 0; l < L; l++) {
                const double M0 = c[k][l] * id[l], M1 = c[3 + k][l] * id[l], M2 = c[6 + k][l] * id[l];
                A[3 * r + k][l] = H[3 * r][l] * M0 + H[3 * r + 1][l] * M1 + H[3 * r + 2][l] * M2;
                norm2[l] += A[3 * r + k][l] * A[3 * r + k][l];
            }
    for (int l = 0; l < L; l++) {
        /* as ridge_solve: the rigid fit stands where P + lambda I is singular or the map too stretched */
        if (!ok[l] || !(det[l] > 0) || !isfinite(det[l])) continue;
        if (!(norm2[l] <= 3.0 * SAC_LOCAL_FIT_MAX_STRETCH * SAC_LOCAL_FIT_MAX_STRETCH)) continue;
        for (int i = 0; i < 9; i++) J[i][l] = A[i][l];
    }
}

void sac__local_fit_lanes(const sac_fit_ring *ring, size_t lanes, const double *const p[], double ridge, int identity,
                          double pc[][3], double J[][9], int ok[])
{
    enum { L = SAC_HORN_LANES };
    const size_t count = ring->count;
    if (count < 3 || count > SAC_LOCAL_FIT_MAX_POINTS || lanes > L) { /* the scalar functions' answers */
        double qc[3];
        for (size_t l = 0; l < lanes; l++)
            ok[l] = identity ? sac__local_fit_identity_from(ring, p[l], ridge, pc[l], qc, J[l])
                             : sac__local_fit_from(SAC_FIT_ARITH_HORN, ring, p[l], ridge, pc[l], qc, J[l]);
        return;
    }
    const double *w = ring->w, *pl[L];
    for (int l = 0; l < L; l++) pl[l] = p[(size_t)l < lanes ? (size_t)l : 0];
    double c[3][L], H[9][L], S[6][L], U[9][L], bound[L];
    int fine[L] = {0};
    unsigned flags[L];
    for (int r = 0; r < 3; r++)
        for (int l = 0; l < L; l++) c[r][l] = 0;
    for (size_t i = 0; i < count; i++)
        for (int r = 0; r < 3; r++)
            for (int l = 0; l < L; l++) c[r][l] += w[i] * pl[l][3 * i + (size_t)r];
    for (int r = 0; r < 3; r++)
        for (int l = 0; l < L; l++) c[r][l] *= ring->inv;
    for (int i = 0; i < 9; i++)
        for (int l = 0; l < L; l++) H[i][l] = 0;
    for (int i = 0; i < 6; i++)
        for (int l = 0; l < L; l++) S[i][l] = 0;
    for (size_t i = 0; i < count; i++) {
        const double *wb = ring->wb + 3 * i;
        for (int l = 0; l < L; l++) {
            const double *a = pl[l] + 3 * i;
            const double da[3] = {a[0] - c[0][l], a[1] - c[1][l], a[2] - c[2][l]};
            const double wa[3] = {w[i] * da[0], w[i] * da[1], w[i] * da[2]};
            for (int r = 0; r < 3; r++)
                for (int k = 0; k < 3; k++) H[3 * r + k][l] += wb[r] * da[k];
            S[0][l] += wa[0] * da[0], S[1][l] += wa[1] * da[1], S[2][l] += wa[2] * da[2];
            S[3][l] += wa[0] * da[1], S[4][l] += wa[0] * da[2], S[5][l] += wa[1] * da[2];
        }
    }
    if (identity) {
        for (int l = 0; l < L; l++) {
            fine[l] = 1;
            for (int i = 0; i < 9; i++) {
                fine[l] &= isfinite(H[i][l]) != 0;
                U[i][l] = i % 4 == 0 ? 1.0 : 0.0;
            }
        }
    } else {
        for (int l = 0; l < L; l++) bound[l] = sqrt((S[0][l] + S[1][l] + S[2][l]) * ring->gb);
        sac__rotation_horn_lanes(lanes, (const double(*)[L])H, bound, U, flags);
        for (size_t l = 0; l < lanes; l++) fine[l] = !(flags[l] & SAC_POLAR_NONFINITE);
    }
    if (ridge > 0) {
        double P[9][L];
        for (int l = 0; l < L; l++) {
            P[0][l] = S[0][l], P[1][l] = S[3][l], P[2][l] = S[4][l];
            P[3][l] = S[3][l], P[4][l] = S[1][l], P[5][l] = S[5][l];
            P[6][l] = S[4][l], P[7][l] = S[5][l], P[8][l] = S[2][l];
        }
        ridge_solve_lanes(ridge, H, P, fine, U);
    }
    for (size_t l = 0; l < lanes; l++) {
        ok[l] = fine[l];
        for (int r = 0; r < 3; r++) pc[l][r] = c[r][l];
        for (int i = 0; i < 9; i++) J[l][i] = U[i][l];
    }
}
