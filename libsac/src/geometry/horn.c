/* horn.c - Horn's quaternion rotation (horn.h). Chosen over the Jacobi polar decomposition for
 * the local fits because it needs no sweeps to convergence: a 4x4 characteristic polynomial,
 * a few Newton steps and one adjugate column. */
#include "geometry/horn.h"

#include <math.h>

#include "geometry/polar.h"

/* The 2x2 minors of rows 0-1 (s) and rows 2-3 (k) of the symmetric 4x4 a (row-major), which
 * both the determinant and the adjugate are built from (Laplace expansion by those rows). */
typedef struct minors {
    double s[6], k[6];
} minors;

static void minors_of(const double a[16], minors *m)
{
    m->s[0] = a[0] * a[5] - a[4] * a[1], m->s[1] = a[0] * a[6] - a[4] * a[2], m->s[2] = a[0] * a[7] - a[4] * a[3];
    m->s[3] = a[1] * a[6] - a[5] * a[2], m->s[4] = a[1] * a[7] - a[5] * a[3], m->s[5] = a[2] * a[7] - a[6] * a[3];
    m->k[5] = a[10] * a[15] - a[14] * a[11], m->k[4] = a[9] * a[15] - a[13] * a[11];
    m->k[3] = a[9] * a[14] - a[13] * a[10], m->k[2] = a[8] * a[15] - a[12] * a[11];
    m->k[1] = a[8] * a[14] - a[12] * a[10], m->k[0] = a[8] * a[13] - a[12] * a[9];
}

static double det_of(const minors *m)
{
    const double *s = m->s, *k = m->k;
    return s[0] * k[5] - s[1] * k[4] + s[2] * k[3] + s[3] * k[2] - s[4] * k[1] + s[5] * k[0];
}

/* Column c of the adjugate of a (with its minors m): the eigenvector of a's null direction. */
static void adjugate_column(const double a[16], const minors *m, int c, double q[4])
{
    const double *s = m->s, *k = m->k;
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

unsigned sac__rotation_horn(const double H[9], double bound, double U[9])
{
    double m = 0.0;
    int finite = 1;
    for (int i = 0; i < 9; i++) {
        finite &= isfinite(H[i]) != 0;
        const double x = fabs(H[i]);
        m = x > m ? x : m;
    }
    if (!finite || m == 0.0) return sac__polar3_rotation(H, U);
    /* scaled to max |entry| = 1, as sac__polar3 does: the quartic's terms then neither overflow nor underflow */
    const double inv = 1.0 / m;
    double h[9], f2 = 0.0;
    for (int i = 0; i < 9; i++) {
        h[i] = H[i] * inv;
        f2 += h[i] * h[i];
    }
    double a[16]; /* Horn's N: q^T N q = trace(R(q)^T H) */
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
    minors mn;
    minors_of(a, &mn);
    const double c2 = -2.0 * f2, c1 = -8.0 * dh, c0 = det_of(&mn); /* det(N - lambda I) = lambda^4 + c2 l^2 + c1 l + c0 */
    /* Newton from above the largest root converges to it monotonically (the quartic is convex there) */
    double lam = bound * inv;
    const double lmax = sqrt(3.0 * f2);
    if (!(lam > 0.0) || !(lam <= lmax)) lam = lmax;
    for (int it = 0; it < SAC_HORN_MAX_NEWTON; it++) {
        const double l2 = lam * lam;
        const double p = (l2 + c2) * l2 + c1 * lam + c0, dp = (4.0 * l2 + 2.0 * c2) * lam + c1;
        if (!(dp > 0.0)) break;
        const double d = p / dp;
        lam -= d;
        if (!(fabs(d) > 1e-14 * lam)) break;
    }
    /* adj(N - lambda I) = (product of the other three eigenvalues' gaps) q q^T, every gap
     * negative: its diagonal is negative, and the largest |entry| picks the best column */
    a[0] -= lam, a[5] -= lam, a[10] -= lam, a[15] -= lam;
    minors_of(a, &mn);
    const double *s = mn.s, *kk = mn.k;
    const double diag[4] = {-(a[5] * kk[5] - a[6] * kk[4] + a[7] * kk[3]), -(a[0] * kk[5] - a[2] * kk[2] + a[3] * kk[1]),
                            -(a[12] * s[4] - a[13] * s[2] + a[15] * s[0]), -(a[8] * s[3] - a[9] * s[1] + a[10] * s[0])};
    double q[4];
    int k = 0;
    for (int c = 1; c < 4; c++)
        if (diag[c] > diag[k]) k = c;
    if (!(diag[k] > 1e-8 * f2 * sqrt(f2))) return sac__polar3_rotation(H, U); /* a (nearly) double root */
    adjugate_column(a, &mn, k, q);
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
    return 0;
}

/* minors_of for each lane of a[16][SAC_HORN_LANES] */
static void minors_lanes(const double a[16][SAC_HORN_LANES], double s[6][SAC_HORN_LANES], double k[6][SAC_HORN_LANES])
{
    for (int l = 0; l < SAC_HORN_LANES; l++) {
        s[0][l] = a[0][l] * a[5][l] - a[4][l] * a[1][l], s[1][l] = a[0][l] * a[6][l] - a[4][l] * a[2][l];
        s[2][l] = a[0][l] * a[7][l] - a[4][l] * a[3][l], s[3][l] = a[1][l] * a[6][l] - a[5][l] * a[2][l];
        s[4][l] = a[1][l] * a[7][l] - a[5][l] * a[3][l], s[5][l] = a[2][l] * a[7][l] - a[6][l] * a[3][l];
        k[5][l] = a[10][l] * a[15][l] - a[14][l] * a[11][l], k[4][l] = a[9][l] * a[15][l] - a[13][l] * a[11][l];
        k[3][l] = a[9][l] * a[14][l] - a[13][l] * a[10][l], k[2][l] = a[8][l] * a[15][l] - a[12][l] * a[11][l];
        k[1][l] = a[8][l] * a[14][l] - a[12][l] * a[10][l], k[0][l] = a[8][l] * a[13][l] - a[12][l] * a[9][l];
    }
}

void sac__rotation_horn_lanes(size_t lanes, const double H[9][SAC_HORN_LANES], const double bound[SAC_HORN_LANES],
                              double U[9][SAC_HORN_LANES], unsigned flags[SAC_HORN_LANES])
{
    enum { L = SAC_HORN_LANES };
    double m[L], inv[L], h[9][L], f2[L], a[16][L], dh[L], c2[L], c1[L], c0[L], lam[L], s[6][L], kk[6][L];
    int alone[L], act[L]; /* alone: the lane leaves the common path (the scalar function decides it) */
    for (int l = 0; l < L; l++) m[l] = 0.0, alone[l] = 0;
    for (int i = 0; i < 9; i++)
        for (int l = 0; l < L; l++) {
            alone[l] |= !isfinite(H[i][l]);
            const double x = fabs(H[i][l]);
            m[l] = x > m[l] ? x : m[l];
        }
    for (int l = 0; l < L; l++) {
        alone[l] |= m[l] == 0.0;
        inv[l] = 1.0 / (alone[l] ? 1.0 : m[l]);
        f2[l] = 0.0;
    }
    for (int i = 0; i < 9; i++)
        for (int l = 0; l < L; l++) {
            h[i][l] = H[i][l] * inv[l];
            f2[l] += h[i][l] * h[i][l];
        }
    for (int l = 0; l < L; l++) {
        a[0][l] = h[0][l] + h[4][l] + h[8][l];
        a[5][l] = h[0][l] - h[4][l] - h[8][l];
        a[10][l] = -h[0][l] + h[4][l] - h[8][l];
        a[15][l] = -h[0][l] - h[4][l] + h[8][l];
        a[1][l] = a[4][l] = h[7][l] - h[5][l];
        a[2][l] = a[8][l] = h[2][l] - h[6][l];
        a[3][l] = a[12][l] = h[3][l] - h[1][l];
        a[6][l] = a[9][l] = h[3][l] + h[1][l];
        a[7][l] = a[13][l] = h[2][l] + h[6][l];
        a[11][l] = a[14][l] = h[7][l] + h[5][l];
        dh[l] = h[0][l] * (h[4][l] * h[8][l] - h[5][l] * h[7][l]) - h[1][l] * (h[3][l] * h[8][l] - h[5][l] * h[6][l]) +
                h[2][l] * (h[3][l] * h[7][l] - h[4][l] * h[6][l]);
    }
    minors_lanes(a, s, kk);
    for (int l = 0; l < L; l++) {
        c2[l] = -2.0 * f2[l], c1[l] = -8.0 * dh[l];
        c0[l] = s[0][l] * kk[5][l] - s[1][l] * kk[4][l] + s[2][l] * kk[3][l] + s[3][l] * kk[2][l] - s[4][l] * kk[1][l] +
                s[5][l] * kk[0][l];
        lam[l] = bound[l] * inv[l];
        const double lmax = sqrt(3.0 * f2[l]);
        if (!(lam[l] > 0.0) || !(lam[l] <= lmax)) lam[l] = lmax;
        act[l] = !alone[l] && (size_t)l < lanes;
    }
    /* each lane's Newton steps until its own stop; a stopped lane's lambda stays */
    for (int it = 0; it < SAC_HORN_MAX_NEWTON; it++) {
        int any = 0;
        for (int l = 0; l < L; l++) {
            const double x = lam[l], l2 = x * x;
            const double p = (l2 + c2[l]) * l2 + c1[l] * x + c0[l], dp = (4.0 * l2 + 2.0 * c2[l]) * x + c1[l];
            const double d = p / dp, y = x - d;
            const int step = act[l] && dp > 0.0;
            lam[l] = step ? y : x;
            act[l] = step && fabs(d) > 1e-14 * y;
            any |= act[l];
        }
        if (!any) break;
    }
    for (int l = 0; l < L; l++) a[0][l] -= lam[l], a[5][l] -= lam[l], a[10][l] -= lam[l], a[15][l] -= lam[l];
    minors_lanes(a, s, kk);
    for (size_t l = 0; l < lanes; l++) {
        flags[l] = 0;
        if (!alone[l]) {
            const double diag[4] = {-(a[5][l] * kk[5][l] - a[6][l] * kk[4][l] + a[7][l] * kk[3][l]),
                                    -(a[0][l] * kk[5][l] - a[2][l] * kk[2][l] + a[3][l] * kk[1][l]),
                                    -(a[12][l] * s[4][l] - a[13][l] * s[2][l] + a[15][l] * s[0][l]),
                                    -(a[8][l] * s[3][l] - a[9][l] * s[1][l] + a[10][l] * s[0][l])};
            int k = 0;
            for (int c = 1; c < 4; c++)
                if (diag[c] > diag[k]) k = c;
            if (diag[k] > 1e-8 * f2[l] * sqrt(f2[l])) {
                double al[16], q[4];
                minors mn;
                for (int i = 0; i < 16; i++) al[i] = a[i][l];
                for (int i = 0; i < 6; i++) mn.s[i] = s[i][l], mn.k[i] = kk[i][l];
                adjugate_column(al, &mn, k, q);
                const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
                const double sc = 1.0 / n2, t = 2.0 * sc;
                U[0][l] = (q[0] * q[0] + q[1] * q[1] - q[2] * q[2] - q[3] * q[3]) * sc;
                U[4][l] = (q[0] * q[0] - q[1] * q[1] + q[2] * q[2] - q[3] * q[3]) * sc;
                U[8][l] = (q[0] * q[0] - q[1] * q[1] - q[2] * q[2] + q[3] * q[3]) * sc;
                U[1][l] = (q[1] * q[2] - q[0] * q[3]) * t;
                U[3][l] = (q[1] * q[2] + q[0] * q[3]) * t;
                U[2][l] = (q[1] * q[3] + q[0] * q[2]) * t;
                U[6][l] = (q[1] * q[3] - q[0] * q[2]) * t;
                U[5][l] = (q[2] * q[3] - q[0] * q[1]) * t;
                U[7][l] = (q[2] * q[3] + q[0] * q[1]) * t;
                continue;
            }
        }
        double Hl[9], Ul[9]; /* the scalar function's fallbacks */
        for (int i = 0; i < 9; i++) Hl[i] = H[i][l];
        flags[l] = sac__rotation_horn(Hl, bound[l], Ul);
        for (int i = 0; i < 9; i++) U[i][l] = Ul[i];
    }
    for (size_t l = lanes; l < L; l++) { /* the ignored lanes: set, so that no reader sees uninitialized values */
        flags[l] = 0;
        for (int i = 0; i < 9; i++) U[i][l] = 0.0;
    }
}
