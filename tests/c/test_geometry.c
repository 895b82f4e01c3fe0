/* test_geometry.c - polar decomposition, Horn's rotation, rotation log/exp, field packing and
 * the local fits of the predictive mode in both arithmetics (geometry stage).
 * References are independent of the code under test: rotations built from quaternions,
 * J = R1 diag(s) R2^T with a known polar factor, a Taylor-series matrix exponential, and the
 * closed-form eigenvalues of a symmetric 3x3. Fixed-seed PRNG, so every run is the same. */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/fields.h"
#include "geometry/horn.h"
#include "geometry/local_fit.h"
#include "geometry/mix.h"
#include "geometry/polar.h"
#include "geometry/rotation.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static int failures = 0;

#define CHECK(cond, ...)                                                   \
    do {                                                                   \
        if (!(cond)) {                                                     \
            if (failures < 20) {                                           \
                printf("FAIL %s:%d: ", __FILE__, __LINE__);                \
                printf(__VA_ARGS__);                                       \
                printf("\n");                                              \
            }                                                              \
            failures++;                                                    \
        }                                                                  \
    } while (0)

/* ------------------------------------------------------------ helpers */

typedef struct rng { uint64_t s; } rng;

static uint64_t next_u64(rng *r) /* splitmix64 */
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static double uniform(rng *r) { return (double)(next_u64(r) >> 11) * (1.0 / 9007199254740992.0); }
static double gauss(rng *r)
{
    double u = uniform(r), v = uniform(r);
    return sqrt(-2.0 * log(u + 1e-300)) * cos(2.0 * M_PI * v);
}

static void matmul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(C, T, sizeof T);
}
static void transpose(const double A[9], double T[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) T[3 * j + i] = A[3 * i + j];
}
static double det3(const double A[9])
{
    return A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
           A[2] * (A[3] * A[7] - A[4] * A[6]);
}
static double fro(const double A[9])
{
    double s = 0;
    for (int i = 0; i < 9; i++) s += A[i] * A[i];
    return sqrt(s);
}
static double diff_fro(const double A[9], const double B[9])
{
    double s = 0;
    for (int i = 0; i < 9; i++) s += (A[i] - B[i]) * (A[i] - B[i]);
    return sqrt(s);
}
static double maxd(double a, double b) { return a > b ? a : b; }

/* Rotation by angle t about unit axis k, built from a quaternion (not Rodrigues). */
static void quat_rotation(const double k[3], double t, double R[9])
{
    double w = cos(0.5 * t), s = sin(0.5 * t);
    double x = s * k[0], y = s * k[1], z = s * k[2];
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}
static void random_axis(rng *r, double k[3])
{
    double n;
    do {
        k[0] = gauss(r); k[1] = gauss(r); k[2] = gauss(r);
        n = sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
    } while (n < 1e-3);
    k[0] /= n; k[1] /= n; k[2] /= n;
}
static void random_rotation(rng *r, double R[9])
{
    double k[3];
    random_axis(r, k);
    quat_rotation(k, M_PI * uniform(r), R);
}

/* exp of a 3x3 by scaling and squaring of a 30-term Taylor series. */
static void expm_taylor(const double A[9], double E[9])
{
    double n = fro(A);
    int sq = 0;
    while (n > 0.5) { n *= 0.5; sq++; }
    double S[9], T[9], term[9];
    double scale = ldexp(1.0, -sq);
    for (int i = 0; i < 9; i++) S[i] = A[i] * scale;
    double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(E, I3, sizeof I3);
    memcpy(term, I3, sizeof I3);
    for (int k = 1; k <= 30; k++) {
        matmul(term, S, T);
        for (int i = 0; i < 9; i++) { term[i] = T[i] / k; E[i] += term[i]; }
    }
    for (int i = 0; i < sq; i++) matmul(E, E, E);
}

/* Eigenvalues of a symmetric 3x3, closed form (Smith 1961), ascending. */
static void sym_eig3(const double A[9], double e[3])
{
    double p1 = A[1] * A[1] + A[2] * A[2] + A[5] * A[5];
    double q = (A[0] + A[4] + A[8]) / 3.0;
    double p2 = (A[0] - q) * (A[0] - q) + (A[4] - q) * (A[4] - q) + (A[8] - q) * (A[8] - q) + 2 * p1;
    double p = sqrt(p2 / 6.0);
    if (p == 0.0) { e[0] = e[1] = e[2] = q; return; }
    double B[9];
    for (int i = 0; i < 9; i++) B[i] = (A[i] - (i % 4 == 0 ? q : 0.0)) / p;
    double rr = det3(B) / 2.0;
    double phi = rr <= -1 ? M_PI / 3 : rr >= 1 ? 0 : acos(rr) / 3;
    e[2] = q + 2 * p * cos(phi);
    e[0] = q + 2 * p * cos(phi + 2 * M_PI / 3);
    e[1] = 3 * q - e[0] - e[2];
}

/* ------------------------------------------------------------ polar */

typedef struct polar_stats {
    double orth, det, resid; /* max ||U^T U - I||_max, |det U - 1|, ||UP - J|| / ||J|| */
    long count;
} polar_stats;

/* The properties that must hold for every J. Returns the flags. */
static unsigned check_polar(const double J[9], double U[9], double P[9], polar_stats *st)
{
    unsigned fl = sac__polar3(J, U, P);
    double Ut[9], UtU[9], UP[9];
    transpose(U, Ut);
    matmul(Ut, U, UtU);
    double o = 0;
    for (int i = 0; i < 9; i++) o = maxd(o, fabs(UtU[i] - (i % 4 == 0 ? 1.0 : 0.0)));
    double d = fabs(det3(U) - 1.0);
    matmul(U, P, UP);
    double nj = fro(J);
    double res = nj > 0 ? diff_fro(UP, J) / nj : fro(UP);
    CHECK(o <= 1e-12, "U^T U - I = %g", o);
    CHECK(d <= 1e-12, "det U - 1 = %g", d);
    CHECK(res <= 1e-12, "||UP - J|| / ||J|| = %g", res);
    CHECK(P[1] == P[3] && P[2] == P[6] && P[5] == P[7], "P not symmetric");
    st->orth = maxd(st->orth, o);
    st->det = maxd(st->det, d);
    st->resid = maxd(st->resid, res);
    st->count++;
    return fl;
}

static void test_polar_closed_form(rng *r)
{
    polar_stats st = {0, 0, 0, 0};
    double eu = 0, ep = 0;
    long nflip = 0;
    /* J = R1 diag(s) R2^T with distinct |s| and, half the time, the smallest one negative:
     * then U = R1 R2^T and P = R2 diag(s) R2^T exactly. */
    for (int it = 0; it < 4000; it++) {
        double R1[9], R2[9], R2t[9], S[9] = {0}, J[9], U[9], P[9], Ue[9], Pe[9];
        random_rotation(r, R1);
        random_rotation(r, R2);
        transpose(R2, R2t);
        double s[3] = {0.1 + 9.9 * uniform(r), 0.1 + 9.9 * uniform(r), 0.1 + 9.9 * uniform(r)};
        int imin = 0;
        for (int i = 1; i < 3; i++) if (s[i] < s[imin]) imin = i;
        int flip = it & 1;
        if (flip) s[imin] = -s[imin];
        S[0] = s[0]; S[4] = s[1]; S[8] = s[2];
        matmul(R1, S, J);
        matmul(J, R2t, J);
        matmul(R1, R2t, Ue);
        matmul(R2, S, Pe);
        matmul(Pe, R2t, Pe);
        unsigned fl = check_polar(J, U, P, &st);
        /* U's condition number is max |s| / min (s_i + s_j) over pairs, signed s: large when
         * det J < 0 and the two smallest |s| nearly agree. Scale the error by it. */
        double gap = maxd(fabs(s[0]), maxd(fabs(s[1]), fabs(s[2])));
        double smax = gap;
        for (int i = 0; i < 3; i++)
            for (int j = i + 1; j < 3; j++) gap = s[i] + s[j] < gap ? s[i] + s[j] : gap;
        eu = maxd(eu, diff_fro(U, Ue) * gap / smax);
        ep = maxd(ep, diff_fro(P, Pe) / fro(J) * gap / smax);
        CHECK(((fl & SAC_POLAR_FLIPPED) != 0) == flip, "flip flag %u, expected %d", fl, flip);
        CHECK(!(fl & SAC_POLAR_SINGULAR), "singular flag on a well-conditioned J");
        nflip += flip;
    }
    CHECK(eu <= 1e-14, "closed form: ||U - R1 R2^T|| / cond = %g", eu);
    CHECK(ep <= 1e-14, "closed form: ||P - Pe|| / ||J|| / cond = %g", ep);
    printf("polar closed form (J = R1 diag(s) R2^T, |s| in [0.1,10], %ld with det<0): %ld cases, "
           "max |U - U_exact| / cond(U) %.2e, |P - P_exact|/|J|/cond(U) %.2e, |UP-J|/|J| %.2e, orth %.2e, det %.2e\n",
           nflip, st.count, eu, ep, st.resid, st.orth, st.det);

    /* Near-singular and rank-2: s3 -> 0 (either sign). U is still unique (det U = +1) and
     * well-conditioned, since s1 + s2 and s2 + s3 stay away from 0. */
    static const double tiny[] = {1e-6, 1e-8, 1e-12, 1e-14, 1e-16, 1e-300, 0.0};
    double eus = 0;
    for (int it = 0; it < 700; it++) {
        double R1[9], R2[9], R2t[9], S[9] = {0}, J[9], U[9], P[9], Ue[9];
        random_rotation(r, R1);
        random_rotation(r, R2);
        transpose(R2, R2t);
        double t = tiny[it % 7];
        int neg = (it / 7) & 1;
        S[0] = 1.0 + uniform(r);
        S[4] = 0.5 + 0.4 * uniform(r);
        S[8] = neg ? -t : t;
        matmul(R1, S, J);
        matmul(J, R2t, J);
        matmul(R1, R2t, Ue);
        unsigned fl = check_polar(J, U, P, &st);
        eus = maxd(eus, diff_fro(U, Ue));
        if (t >= 1e-8) {
            CHECK(!(fl & SAC_POLAR_SINGULAR), "s3 = %g flagged singular", t);
            CHECK(((fl & SAC_POLAR_FLIPPED) != 0) == neg, "s3 = %g%s: flags %u", t, neg ? " (neg)" : "", fl);
        } else if (t >= 1e-14) {
            CHECK(fl & SAC_POLAR_SINGULAR, "s3 = %g not flagged singular", t);
        } else {
            CHECK(fl & SAC_POLAR_SINGULAR, "s3 = %g not flagged singular", t);
        }
    }
    CHECK(eus <= 1e-12, "near-singular: ||U - R1 R2^T|| = %g", eus);
    printf("polar near-singular / rank 2 (s3 = +-1e-6 .. 0): 700 cases, max |U - U_exact| %.2e\n", eus);
}

static void test_polar_random(rng *r)
{
    polar_stats st = {0, 0, 0, 0};
    long nflip = 0, nsing = 0, nsign = 0;
    for (int it = 0; it < 40000; it++) {
        double J[9], U[9], P[9];
        double scale = it % 10 == 0 ? pow(10.0, -150 + 300 * uniform(r)) : 1.0;
        for (int i = 0; i < 9; i++) J[i] = gauss(r) * scale;
        if (it % 7 == 0) {
            /* near rank 1 or rank 2: make a row (or two) a multiple of another, plus noise */
            double eps = pow(10.0, -16 + 10 * uniform(r));
            for (int c = 0; c < 3; c++) J[3 + c] = 0.3 * J[c] + eps * J[3 + c];
            if (it % 2) for (int c = 0; c < 3; c++) J[6 + c] = -2.0 * J[c] + eps * J[6 + c];
        }
        unsigned fl = check_polar(J, U, P, &st);
        double nj = fro(J), Jn[9], Pn[9];
        for (int i = 0; i < 9; i++) { Jn[i] = J[i] / nj; Pn[i] = P[i] / nj; }
        double dj = det3(Jn); /* normalized: no underflow for the scaled cases */
        double e[3];
        sym_eig3(Pn, e);
        double tol = 1e-9;
        /* The sign structure of P: PSD for det J > 0; one negative eigenvalue, and it is the
         * smallest in magnitude, for det J < 0 (U is then the rotation nearest to J). */
        if (fabs(dj) > 1e-6) {
            int flip = dj < 0;
            CHECK(((fl & SAC_POLAR_FLIPPED) != 0) == flip, "det %g, flags %u", dj, fl);
            if (flip) {
                CHECK(e[0] < 0 && e[1] > 0 && -e[0] <= e[1] + tol, "det<0: eig(P) = %g %g %g", e[0], e[1], e[2]);
            } else {
                CHECK(e[0] > -tol, "det>0: eig(P) = %g %g %g", e[0], e[1], e[2]);
            }
            nsign++;
            nflip += flip;
        } else {
            CHECK(fabs(e[0]) <= e[1] + tol, "near-singular: eig(P) = %g %g %g", e[0], e[1], e[2]);
        }
        nsing += (fl & SAC_POLAR_SINGULAR) != 0;
    }
    printf("polar random J (Gaussian, 1/7 near rank 1-2, 1/10 scaled 1e-150..1e150): %ld cases, "
           "%ld det<0, %ld flagged singular; max |UP-J|/|J| %.2e, |U^TU-I| %.2e, |det U-1| %.2e; "
           "eigen sign structure of P checked on %ld\n",
           st.count, nflip, nsing, st.resid, st.orth, st.det, nsign);
}

static void test_polar_special(rng *r)
{
    polar_stats st = {0, 0, 0, 0};
    double U[9], P[9];
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    unsigned fl;

    fl = check_polar(I3, U, P, &st);
    CHECK(fl == 0 && memcmp(U, I3, sizeof I3) == 0 && memcmp(P, I3, sizeof I3) == 0, "J = I not exact");

    double D[9] = {2, 0, 0, 0, 2, 0, 0, 0, 1}; /* repeated singular values */
    fl = check_polar(D, U, P, &st);
    CHECK(fl == 0 && diff_fro(U, I3) <= 1e-15 && diff_fro(P, D) <= 1e-15, "diag(2,2,1)");

    double F[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1}; /* a reflection */
    fl = check_polar(F, U, P, &st);
    CHECK(fl == SAC_POLAR_FLIPPED && diff_fro(U, I3) == 0 && diff_fro(P, F) == 0, "diag(1,1,-1): flags %u", fl);

    double M[9] = {-1, 0, 0, 0, -1, 0, 0, 0, -1}; /* -I: all equal, det < 0 */
    fl = check_polar(M, U, P, &st);
    {   /* eigenvalues (-1, 1, 1): P^2 = I and trace P = 1 (U is then a half turn) */
        double P2[9];
        matmul(P, P, P2);
        CHECK(fl == SAC_POLAR_FLIPPED && diff_fro(P2, I3) < 1e-14 && fabs(P[0] + P[4] + P[8] - 1) < 1e-14,
              "-I: flags %u", fl);
    }

    double Z[9] = {0};
    fl = sac__polar3(Z, U, P);
    CHECK(fl == SAC_POLAR_SINGULAR && memcmp(U, I3, sizeof I3) == 0 && fro(P) == 0, "J = 0");

    double N[9] = {1, 0, 0, 0, NAN, 0, 0, 0, 1};
    fl = sac__polar3(N, U, P);
    CHECK(fl == SAC_POLAR_NONFINITE && memcmp(U, I3, sizeof I3) == 0, "J with NaN");

    /* rank 1 exactly, and J = outer product: U not unique, the properties must hold */
    double R1[9] = {1, 2, 3, 2, 4, 6, -1, -2, -3};
    fl = check_polar(R1, U, P, &st);
    CHECK(fl & SAC_POLAR_SINGULAR, "rank 1 not flagged");

    /* pure and scaled rotations, angles up to pi: U = R, P = c I */
    static const double angles[] = {0, 1e-15, 1e-8, 0.5, 2.0, M_PI - 1e-6, M_PI - 1e-12, M_PI};
    double eu = 0, ep = 0;
    for (int it = 0; it < 800; it++) {
        double k[3], R[9], J[9];
        random_axis(r, k);
        quat_rotation(k, angles[it % 8], R);
        double c = (it / 8) % 2 ? 1.0 : 0.01 + 100 * uniform(r);
        for (int i = 0; i < 9; i++) J[i] = c * R[i];
        fl = check_polar(J, U, P, &st);
        CHECK(fl == 0, "rotation: flags %u", fl);
        eu = maxd(eu, diff_fro(U, R));
        double cI[9] = {c, 0, 0, 0, c, 0, 0, 0, c};
        ep = maxd(ep, diff_fro(P, cI) / c);
    }
    CHECK(eu <= 1e-13 && ep <= 1e-13, "rotations: |U - R| %g, |P - cI|/c %g", eu, ep);
    printf("polar special cases (I, diag(2,2,1), diag(1,1,-1), -I, 0, NaN, rank 1, %d scaled "
           "rotations with angles 0..pi): |U - R| %.2e, |P - cI|/c %.2e, |UP-J|/|J| %.2e\n",
           800, eu, ep, st.resid);
}

/* ------------------------------------------------------------ rotation */

static void basis_A(const double a[3], double A[9])
{
    /* A = a1 e1 + a2 e2 + a3 e3, written out from the paper's eq 7 */
    static const double e1[9] = {0, 1, 0, -1, 0, 0, 0, 0, 0};
    static const double e2[9] = {0, 0, 1, 0, 0, 0, -1, 0, 0};
    static const double e3[9] = {0, 0, 0, 0, 0, 1, 0, -1, 0};
    for (int i = 0; i < 9; i++) A[i] = a[0] * e1[i] + a[1] * e2[i] + a[2] * e3[i];
}

static void test_rotation(rng *r)
{
    double U[9], a[3], A[9], E[9];
    /* exp against the Taylor matrix exponential of A built from e1, e2, e3 (the convention) */
    double eexp = 0;
    for (int it = 0; it < 2000; it++) {
        double k[3];
        random_axis(r, k);
        double t = 3 * M_PI * uniform(r);
        if (it % 10 == 0) t *= 1e-6;
        for (int i = 0; i < 3; i++) a[i] = t * k[i];
        basis_A(a, A);
        expm_taylor(A, E);
        sac__rotation_exp3(a, U);
        eexp = maxd(eexp, diff_fro(U, E));
    }
    CHECK(eexp <= 1e-12, "exp vs Taylor expm: %g", eexp);
    /* sign convention spelled out: exp(t e1) = [[cos t, sin t, 0], [-sin t, cos t, 0], [0,0,1]] */
    double a1[3] = {0.3, 0, 0};
    sac__rotation_exp3(a1, U);
    CHECK(fabs(U[1] - sin(0.3)) < 1e-16 && fabs(U[3] + sin(0.3)) < 1e-16, "exp(0.3 e1)[0][1] = %g", U[1]);

    /* log against the rotation vector used to build U from a quaternion: a = (-wz, wy, -wx) */
    static const double special[] = {0, 1e-300, 1e-15, 1e-12, 1e-6, 1e-4, 0.999e-4, 1.001e-4,
                                     2 * M_PI / 3, M_PI - 1e-4, M_PI - 1e-8, M_PI - 1e-11, M_PI - 1e-13};
    const int nspecial = (int)(sizeof special / sizeof special[0]);
    double elog = 0, elogrel = 0, eround = 0, eback = 0, maxnorm = 0;
    for (int it = 0; it < 20000; it++) {
        double k[3], R[9], R2[9], b[3];
        random_axis(r, k);
        double t = it < 20 * nspecial ? special[it % nspecial] : M_PI * uniform(r);
        quat_rotation(k, t, R);
        sac__rotation_log3(R, a);
        double ae[3] = {-t * k[2], t * k[1], -t * k[0]};
        double err = sqrt((a[0] - ae[0]) * (a[0] - ae[0]) + (a[1] - ae[1]) * (a[1] - ae[1]) +
                          (a[2] - ae[2]) * (a[2] - ae[2]));
        elog = maxd(elog, err);
        if (t > 0 && t < 1e-3) elogrel = maxd(elogrel, err / t);
        /* log(exp(a)) = a and exp(log R) = R */
        sac__rotation_exp3(ae, R2);
        sac__rotation_log3(R2, b);
        double e2 = sqrt((b[0] - ae[0]) * (b[0] - ae[0]) + (b[1] - ae[1]) * (b[1] - ae[1]) +
                         (b[2] - ae[2]) * (b[2] - ae[2]));
        eround = maxd(eround, t > 0 && t < 1e-3 ? e2 / t : e2);
        sac__rotation_exp3(a, R2);
        eback = maxd(eback, diff_fro(R2, R));
        maxnorm = maxd(maxnorm, sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]));
    }
    CHECK(elog <= 1e-12, "log vs rotation vector: %g", elog);
    CHECK(elogrel <= 1e-12, "log vs rotation vector, relative at small angles: %g", elogrel);
    CHECK(eround <= 1e-12, "log(exp(a)) - a: %g", eround);
    CHECK(eback <= 1e-12, "exp(log U) - U: %g", eback);
    CHECK(maxnorm <= M_PI + 1e-12, "|log U| = %g > pi", maxnorm);
    printf("rotation: exp vs Taylor expm of sum a_i e_i (2000, |a| <= 3pi) %.2e; log vs rotation "
           "vector (20000, angle 0..pi-1e-13) %.2e (relative below 1e-3: %.2e); log(exp a) - a %.2e; "
           "exp(log U) - U %.2e\n",
           eexp, elog, elogrel, eround, eback);

    /* angle exactly pi: the canonical sign (largest |a_i| positive) */
    static const double Rx[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1}; /* about x: a3 = +-pi */
    static const double Ry[9] = {-1, 0, 0, 0, 1, 0, 0, 0, -1}; /* about y: a2 */
    static const double Rz[9] = {-1, 0, 0, 0, -1, 0, 0, 0, 1}; /* about z: a1 */
    const double *Rs[3] = {Rx, Ry, Rz};
    const int idx[3] = {2, 1, 0};
    for (int i = 0; i < 3; i++) {
        sac__rotation_log3(Rs[i], a);
        for (int c = 0; c < 3; c++)
            CHECK(c == idx[i] ? fabs(a[c] - M_PI) < 1e-15 : fabs(a[c]) < 1e-15,
                  "log of pi rotation %d: %g %g %g", i, a[0], a[1], a[2]);
        sac__rotation_exp3(a, U);
        CHECK(diff_fro(U, Rs[i]) < 1e-15, "exp(log) of pi rotation %d", i);
    }
    /* pi about (1,-1,0)/sqrt2 (exactly symmetric as built): largest |a| ties, first is a2 ... */
    double epi = 0;
    for (int it = 0; it < 2000; it++) {
        double k[3], R[9];
        random_axis(r, k);
        quat_rotation(k, M_PI, R);
        if (it % 2) { /* exactly symmetric */
            for (int i = 0; i < 3; i++)
                for (int j = i + 1; j < 3; j++) R[3 * j + i] = R[3 * i + j];
        }
        sac__rotation_log3(R, a);
        sac__rotation_exp3(a, U);
        epi = maxd(epi, diff_fro(U, R));
        CHECK(fabs(sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) - M_PI) < 1e-12, "|log| at pi");
        if (it % 2) {
            int im = 0;
            for (int c = 1; c < 3; c++) if (fabs(a[c]) > fabs(a[im])) im = c;
            CHECK(a[im] > 0, "canonical sign at pi: %g %g %g", a[0], a[1], a[2]);
        }
    }
    CHECK(epi <= 1e-12, "exp(log U) at pi: %g", epi);
    /* identity and zero: exact */
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double z[3] = {0, 0, 0};
    sac__rotation_log3(I3, a);
    CHECK(a[0] == 0 && a[1] == 0 && a[2] == 0, "log I != 0");
    sac__rotation_exp3(z, U);
    CHECK(diff_fro(U, I3) == 0, "exp 0 != I");
    printf("rotation at pi: axes x, y, z exact with canonical sign; 2000 random axes: "
           "exp(log U) - U %.2e; log I = 0, exp 0 = I exactly\n", epi);
}

/* ------------------------------------------------------------ fields */

static void test_fields(rng *r)
{
    enum { N = 3000 };
    double *J = malloc(sizeof(double) * 9 * N), *J2 = malloc(sizeof(double) * 9 * N);
    double *F = malloc(sizeof(double) * 9 * N);
    if (!J || !J2 || !F) { printf("FAIL: out of memory\n"); failures++; free(J); free(J2); free(F); return; }
    size_t nneg = 0;
    for (size_t j = 0; j < N; j++) {
        /* near-identity (typical frame-to-frame gradients), large deformations, some flipped */
        double s = j % 3 == 0 ? 0.05 : 1.0;
        for (int i = 0; i < 9; i++) J[9 * j + i] = (i % 4 == 0 && j % 3 == 0 ? 1.0 : 0.0) + s * gauss(r);
        nneg += det3(J + 9 * j) < 0;
    }
    size_t nf = 99, ns = 99;
    unsigned all = sac__fields_from_gradients(N, J, 1, F, &nf, &ns);
    CHECK(nf == nneg, "flipped count %zu, det<0 count %zu", nf, nneg);
    CHECK(!(all & SAC_POLAR_NONFINITE), "nonfinite flag");
    /* layout: field f of triangle j at F[f*N + j] */
    double lay = 0;
    for (size_t j = 0; j < N; j += 97) {
        double U[9], P[9], a[3];
        sac__polar3(J + 9 * j, U, P);
        sac__rotation_log3(U, a);
        double want[9] = {a[0], a[1], a[2], P[0], P[4], P[8], P[1], P[2], P[5]};
        for (int f = 0; f < 9; f++) lay = maxd(lay, fabs(F[f * N + j] - want[f]));
    }
    CHECK(lay == 0, "field layout differs from direct calls: %g", lay);
    sac__gradients_from_fields(N, F, 1, J2);
    double err = 0;
    for (size_t j = 0; j < N; j++) err = maxd(err, diff_fro(J2 + 9 * j, J + 9 * j) / fro(J + 9 * j));
    CHECK(err <= 1e-12, "fields round trip: %g", err);
    /* ablation: raw J, exact */
    sac__fields_from_gradients(N, J, 0, F, &nf, &ns);
    CHECK(nf == 0 && ns == 0 && F[4 * N + 5] == J[9 * 5 + 4], "polar = 0 layout");
    sac__gradients_from_fields(N, F, 0, J2);
    CHECK(memcmp(J, J2, sizeof(double) * 9 * N) == 0, "polar = 0 round trip not exact");
    printf("fields: %d triangles (%zu det<0): J -> fields -> J max rel err %.2e, layout exact, "
           "flipped count matches; polar = 0 round trip exact\n", N, nneg, err);
    free(J); free(J2); free(F);
}


/* ------------------------------------------------------------ local fits */

/* Plain reference for the ridge fit: J minimizes sum w |J d_i - e_i|^2 + lambda |J - R|_F^2
 * (d = p - pc, e = q - qc), solved as the 9 x 9 normal equations by Gaussian elimination with
 * partial pivoting; R comes from sac__polar3 of H (tested above). */
static void ridge_reference(size_t n, const double *p, const double *q, const double *w, double k, double J[9])
{
    double pc[3] = {0, 0, 0}, qc[3] = {0, 0, 0}, ws = 0, H[9] = {0}, P[9] = {0}, R[9], S[9];
    for (size_t i = 0; i < n; i++) {
        ws += w[i];
        for (int r = 0; r < 3; r++) pc[r] += w[i] * p[3 * i + r], qc[r] += w[i] * q[3 * i + r];
    }
    for (int r = 0; r < 3; r++) pc[r] /= ws, qc[r] /= ws;
    for (size_t i = 0; i < n; i++)
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                H[3 * r + c] += w[i] * (q[3 * i + r] - qc[r]) * (p[3 * i + c] - pc[c]);
                P[3 * r + c] += w[i] * (p[3 * i + r] - pc[r]) * (p[3 * i + c] - pc[c]);
            }
    sac__polar3(H, R, S);
    const double lambda = k * (P[0] + P[4] + P[8]) / 3.0;
    /* unknown x[3 r + c] = J[r][c]; row (r, c) of the normal equations:
     * sum_c' J[r][c'] (P[c'][c] + lambda delta) = H[r][c] + lambda R[r][c] */
    double A[9][10];
    memset(A, 0, sizeof A);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            for (int c2 = 0; c2 < 3; c2++) A[3 * r + c][3 * r + c2] = P[3 * c2 + c] + (c2 == c ? lambda : 0.0);
            A[3 * r + c][9] = H[3 * r + c] + lambda * R[3 * r + c];
        }
    for (int col = 0; col < 9; col++) {
        int piv = col;
        for (int i = col + 1; i < 9; i++)
            if (fabs(A[i][col]) > fabs(A[piv][col])) piv = i;
        for (int j = 0; j < 10; j++) {
            double t = A[col][j];
            A[col][j] = A[piv][j];
            A[piv][j] = t;
        }
        for (int i = 0; i < 9; i++) {
            if (i == col) continue;
            double f = A[i][col] / A[col][col];
            for (int j = col; j < 10; j++) A[i][j] -= f * A[col][j];
        }
    }
    for (int i = 0; i < 9; i++) J[i] = A[i][9] / A[i][i];
}

static void test_local_fit(rng *r)
{
    enum { N = 16 };
    double p[3 * N], q[3 * N], w[N], pc[3], qc[3], J[9], Jr[9], Q[9], k[3];
    double e_rigid = 0, e_affine = 0, e_ref = 0, e_normal = 0, e_centroid = 0;
    for (int trial = 0; trial < 500; trial++) {
        const size_t n = 3 + (size_t)(next_u64(r) % (N - 2));
        random_axis(r, k);
        quat_rotation(k, M_PI * (2 * uniform(r) - 1), Q);
        double A[9], t[3] = {gauss(r), gauss(r), gauss(r)};
        for (int i = 0; i < 9; i++) A[i] = Q[i] + 0.3 * gauss(r) * (i % 4 == 0 ? 1.0 : 0.5);
        if (det3(A) < 0.1) continue;
        const int planar = trial % 3 == 0; /* a flat ring, as on a surface */
        for (size_t i = 0; i < n; i++) {
            w[i] = 1 + 2 * (double)(next_u64(r) % 2);
            for (int c = 0; c < 3; c++) p[3 * i + c] = planar && c == 2 ? 0.5 : gauss(r);
        }
        /* rigid motion: fit 0 returns the rotation itself and the weighted centroids */
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++)
                q[3 * i + c] = t[c] + Q[3 * c] * p[3 * i] + Q[3 * c + 1] * p[3 * i + 1] + Q[3 * c + 2] * p[3 * i + 2];
        CHECK(sac__local_fit(SAC_FIT_ARITH_POLAR, n, p, q, w, 0.0, pc, qc, J), "rigid fit failed (n %zu)", n);
        if (!planar) e_rigid = maxd(e_rigid, diff_fro(J, Q));
        double ws = 0, pw[3] = {0, 0, 0};
        for (size_t i = 0; i < n; i++) {
            ws += w[i];
            for (int c = 0; c < 3; c++) pw[c] += w[i] * p[3 * i + c];
        }
        for (int c = 0; c < 3; c++) e_centroid = maxd(e_centroid, fabs(pw[c] / ws - pc[c]));
        /* affine motion, full 3-D points, a tiny ridge: J is the affine map */
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++)
                q[3 * i + c] = t[c] + A[3 * c] * p[3 * i] + A[3 * c + 1] * p[3 * i + 1] + A[3 * c + 2] * p[3 * i + 2] +
                               0.01 * gauss(r);
        for (int fit = 0; fit < 3; fit++) {
            const double ridge = fit == 0 ? 1e-9 : fit == 1 ? 0.03 : 0.3;
            CHECK(sac__local_fit(SAC_FIT_ARITH_POLAR, n, p, q, w, ridge, pc, qc, J), "ridge fit failed");
            ridge_reference(n, p, q, w, ridge, Jr);
            /* with 3-5 points and no ridge to speak of the scatter is (nearly) singular and
             * both solves lose digits: compare where the problem is well posed */
            if (ridge >= 0.03 || (!planar && n >= 6)) e_ref = maxd(e_ref, diff_fro(J, Jr) / maxd(1.0, fro(Jr)));
            if (fit == 0 && !planar && n >= 8) {
                /* noise 0.01 on >= 8 points: the least-squares map is near A */
                e_affine = maxd(e_affine, diff_fro(J, A) / fro(A));
            }
            if (planar) { /* the direction the ring does not span stays rigid: J e_z = R e_z */
                double R[9];
                CHECK(sac__local_fit(SAC_FIT_ARITH_POLAR, n, p, q, w, 0.0, pc, qc, R), "rigid fit failed");
                for (int c = 0; c < 3; c++) e_normal = maxd(e_normal, fabs(J[3 * c + 2] - R[3 * c + 2]));
            }
        }
    }
    CHECK(e_rigid < 1e-12, "rigid fit: |J - Q| = %g", e_rigid);
    CHECK(e_centroid < 1e-13, "centroid error %g", e_centroid);
    CHECK(e_ref < 1e-9, "ridge fit against the 9x9 normal equations: %g", e_ref);
    CHECK(e_affine < 0.05, "affine fit: |J - A| / |A| = %g", e_affine);
    CHECK(e_normal < 1e-12, "flat ring: the normal column moved by %g", e_normal);
    /* a collapsed reference ring (every point within 1e-6 of the others) under a regular
     * current one: the least-squares map would stretch by ~1e6; the rigid fit stands */
    for (int trial = 0; trial < 50; trial++) {
        double R0[9];
        for (size_t i = 0; i < 8; i++) {
            w[i] = 1.0;
            for (int c = 0; c < 3; c++) {
                p[3 * i + c] = 1e-6 * gauss(r);
                q[3 * i + c] = gauss(r);
            }
        }
        CHECK(sac__local_fit(SAC_FIT_ARITH_POLAR, 8, p, q, w, 0.0, pc, qc, R0), "rigid fit failed");
        CHECK(sac__local_fit(SAC_FIT_ARITH_POLAR, 8, p, q, w, 0.003, pc, qc, J), "ridge fit failed");
        CHECK(diff_fro(J, R0) == 0, "collapsed ring: J is not the rigid fit (|J| = %g)", fro(J));
    }
    /* degenerate input: too few points, and every point at one place */
    CHECK(!sac__local_fit(SAC_FIT_ARITH_POLAR, 2, p, q, w, 0.03, pc, qc, J), "2 points must not fit");
    for (int i = 0; i < 3 * N; i++) p[i] = 1.0, q[i] = 2.0;
    if (sac__local_fit(SAC_FIT_ARITH_POLAR, N, p, q, w, 0.03, pc, qc, J))
        for (int i = 0; i < 9; i++) CHECK(isfinite(J[i]), "coincident points: J not finite");
    printf("local fit: rigid %.1e, centroid %.1e, ridge vs reference %.1e, affine %.3f, flat-ring normal %.1e\n", e_rigid,
           e_centroid, e_ref, e_affine, e_normal);
}

/* ------------------------------------------------------------ Horn's rotation (format 2.x) */

/* kappa(U) = sigma_max / min over pairs (sigma_i + sigma_j), signed sigma (the smallest one
 * negative where det J < 0): how much rounding in J the rotation factor amplifies. The signed
 * singular values are the eigenvalues of polar's P. */
static double rotation_condition(const double P[9])
{
    double e[3];
    sym_eig3(P, e);
    const double gap = e[0] + e[1]; /* the smallest pair sum */
    return gap > 0 ? e[2] / gap : INFINITY;
}

/* How far Horn's U (or a fit built on it) may be from polar's: 16 eps max(1, kappa)^2, not
 * eps kappa: Newton's root of the characteristic quartic is off by about eps / gap and its
 * adjugate column by that over the gap again (the gap between Horn's two largest eigenvalues
 * is 2 (sigma_2 + sigma_3), so 1 / gap ~ kappa). */
static double horn_tolerance(double kappa)
{
    const double k = maxd(1.0, kappa);
    return 16.0 * DBL_EPSILON * k * k;
}

/* sac__rotation_horn against sac__polar3's U: Gaussian H (either determinant sign, 1/10 scaled
 * by 1e-150..1e150) with the eigenvalue bound exact, 1.5 times too loose or absent (0);
 * closed-form H = R1 diag(s) R2^T of rank 2 or near it (U = R1 R2^T exactly); H with one row a
 * multiple of another plus noise 1e-16..1e-6 (rank 2 to rounding). Tolerances (Frobenius):
 * |U_horn - U_polar| <= horn_tolerance(kappa(U)) and <= 1e-10 on every H (kappa reaches a few
 * hundred here); closed-form rank 2: <= 1e-11 against the exact U and polar's. */
static void test_rotation_horn_random(rng *r)
{
    double e_gauss = 0, e_cond = 0, e_rank = 0, e_rows = 0, e_orth = 0, k_max = 0;
    long n_gauss = 0, n_neg = 0, n_bits = 0, n_rank = 0, n_rows = 0;
    for (int it = 0; it < 40000; it++) {
        double J[9], U[9], P[9], V[9];
        const double scale = it % 10 == 0 ? pow(10.0, -150 + 300 * uniform(r)) : 1.0;
        for (int i = 0; i < 9; i++) J[i] = gauss(r) * scale;
        sac__polar3(J, U, P);
        double tr = 0; /* trace(U^T J): Horn's largest eigenvalue, an exact bound */
        for (int i = 0; i < 9; i++) tr += U[i] * J[i];
        const double bound = it % 3 == 0 ? 0.0 : it % 3 == 1 ? tr : 1.5 * tr;
        const unsigned fl = sac__rotation_horn(J, bound, V);
        CHECK(fl == 0, "horn flags %u on a Gaussian H (it %d)", fl, it);
        const double e = diff_fro(U, V), kappa = rotation_condition(P);
        CHECK(e <= 1e-10, "horn U differs from polar's by %g (it %d, kappa %g)", e, it, kappa);
        CHECK(e <= horn_tolerance(kappa), "horn U differs from polar's by %g (kappa %g, it %d)", e, kappa, it);
        double Vt[9], VtV[9];
        transpose(V, Vt);
        matmul(Vt, V, VtV);
        for (int i = 0; i < 9; i++) e_orth = maxd(e_orth, fabs(VtV[i] - (i % 4 == 0 ? 1.0 : 0.0)));
        CHECK(fabs(det3(V) - 1) < 1e-12, "horn det U = %.17g", det3(V));
        e_gauss = maxd(e_gauss, e);
        e_cond = maxd(e_cond, e / horn_tolerance(kappa));
        k_max = maxd(k_max, kappa);
        n_gauss++;
        n_neg += det3(J) < 0;
        n_bits += memcmp(U, V, sizeof U) == 0;
    }
    CHECK(e_orth <= 1e-14, "horn U^T U - I = %g", e_orth);
    CHECK(n_neg > 15000 && n_neg < 25000, "%ld of 40000 Gaussian H have det < 0", n_neg);
    /* the two methods round differently: polar's bits where Horn's are meant would be the fallback */
    CHECK(n_bits < 400, "horn U is polar's bit for bit on %ld of 40000 Gaussian H", n_bits);
    static const double tiny[] = {0.0, 1e-300, 1e-14, 1e-12, 1e-9, 1e-6};
    for (int it = 0; it < 1200; it++) {
        double R1[9], R2[9], R2t[9], S[9] = {0}, J[9], U[9], P[9], V[9], Ue[9];
        random_rotation(r, R1);
        random_rotation(r, R2);
        transpose(R2, R2t);
        S[0] = 1.0 + uniform(r);
        S[4] = 0.5 + 0.4 * uniform(r);
        S[8] = ((it / 6) % 2 ? -1.0 : 1.0) * tiny[it % 6];
        matmul(R1, S, J);
        matmul(J, R2t, J);
        matmul(R1, R2t, Ue);
        sac__polar3(J, U, P);
        const unsigned fl = sac__rotation_horn(J, 0.0, V);
        CHECK(fl == 0, "horn flags %u on a rank-2 H (s3 = %g)", fl, S[8]);
        const double e = maxd(diff_fro(V, Ue), diff_fro(V, U));
        CHECK(e <= 1e-11, "rank 2 (s3 = %g): horn U off by %g", S[8], e);
        e_rank = maxd(e_rank, e);
        n_rank++;
    }
    for (int it = 0; it < 4000; it++) {
        double J[9], U[9], P[9], V[9];
        for (int i = 0; i < 9; i++) J[i] = gauss(r);
        const double eps = pow(10.0, -16 + 10 * uniform(r));
        for (int c = 0; c < 3; c++) J[3 + c] = 0.3 * J[c] + eps * J[3 + c];
        sac__polar3(J, U, P);
        const unsigned fl = sac__rotation_horn(J, 0.0, V);
        const double e = diff_fro(U, V), kappa = rotation_condition(P);
        CHECK(fl == 0, "horn flags %u on a row-multiple H", fl);
        CHECK(e <= horn_tolerance(kappa) && e <= 1e-10, "row-multiple H: horn U off by %g (kappa %g)", e, kappa);
        e_cond = maxd(e_cond, e / horn_tolerance(kappa));
        e_rows = maxd(e_rows, e);
        n_rows++;
    }
    printf("horn rotation vs polar: %ld Gaussian H (%ld det<0, 1/10 scaled 1e-150..1e150; bound exact, loose, 0): "
           "max |U_horn - U_polar| %.2e, max / horn_tolerance %.3f (kappa up to %.0f), |U^TU - I| %.2e, %ld bit-equal; "
           "%ld closed-form rank 2: %.2e; %ld row-multiple: %.2e\n",
           n_gauss, n_neg, e_gauss, e_cond, k_max, e_orth, n_bits, n_rank, e_rank, n_rows, e_rows);
}

/* kappa(U) (rotation_condition) of a ring's cross-covariance H = sum w (q - qc)(p - pc)^T. */
static double ring_condition(size_t n, const double *p, const double *q, const double *w)
{
    double pc[3] = {0, 0, 0}, qc[3] = {0, 0, 0}, ws = 0, H[9] = {0}, U[9], P[9];
    for (size_t i = 0; i < n; i++) {
        ws += w[i];
        for (int c = 0; c < 3; c++) pc[c] += w[i] * p[3 * i + c], qc[c] += w[i] * q[3 * i + c];
    }
    for (int c = 0; c < 3; c++) pc[c] /= ws, qc[c] /= ws;
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) H[3 * a + b] += w[i] * (q[3 * i + a] - qc[a]) * (p[3 * i + b] - pc[b]);
    sac__polar3(H, U, P);
    return rotation_condition(P);
}

/* The condition number of the ridge fit's P + lambda I (local_fit.h) for a ring; 1 for ridge 0
 * (no solve). Both arithmetics invert it, each rounding its own way. */
static double ridge_condition(size_t n, const double *p, const double *w, double ridge)
{
    if (!(ridge > 0)) return 1.0;
    double pc[3] = {0, 0, 0}, ws = 0, P[9] = {0}, e[3];
    for (size_t i = 0; i < n; i++) {
        ws += w[i];
        for (int c = 0; c < 3; c++) pc[c] += w[i] * p[3 * i + c];
    }
    for (int c = 0; c < 3; c++) pc[c] /= ws;
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) P[3 * a + b] += w[i] * (p[3 * i + a] - pc[a]) * (p[3 * i + b] - pc[b]);
    const double lambda = ridge * (P[0] + P[4] + P[8]) / 3.0;
    sym_eig3(P, e);
    return (e[2] + lambda) / (maxd(e[0], 0.0) + lambda);
}

/* The points of one ring: p (n points, 3 each) moved rigidly by Q and t into q. */
static void rigid_ring(size_t n, const double *p, const double Q[9], const double t[3], double *q)
{
    for (size_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            q[3 * i + c] = t[c] + Q[3 * c] * p[3 * i] + Q[3 * c + 1] * p[3 * i + 1] + Q[3 * c + 2] * p[3 * i + 2];
}

/* sac__rotation_horn's special cases: an exact rigid motion recovered (directly, with the
 * bound of local_fit.c, and by sac__local_fit HORN) to horn_tolerance(kappa(U)) (a thin
 * 3-point ring is ill-conditioned); H = 0 and non-finite H fall back to sac__polar3_rotation's identity and
 * flag; collinear rings (H of rank 1: Horn's largest eigenvalue is double): U a rotation that
 * maps the line as the motion does to 1e-7, and some of them (not all: the contract's "nearly
 * double" test misses a root that Newton leaves about 1e-8 off) take sac__polar3_rotation's
 * U and flags bit for bit. */
static void test_rotation_horn_special(rng *r)
{
    enum { N = 12 };
    static const double I3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double p[3 * N], q[3 * N], w[N], Q[9], k[3], t[3], V[9], U[9];
    double e_rigid = 0, e_fit = 0, c_rigid = 0, e_line = 0, e_lorth = 0;
    long n_fallback = 0;
    for (int trial = 0; trial < 400; trial++) {
        const size_t n = 3 + (size_t)(next_u64(r) % (N - 2));
        random_axis(r, k);
        quat_rotation(k, M_PI * (2 * uniform(r) - 1), Q);
        for (int c = 0; c < 3; c++) t[c] = gauss(r);
        for (size_t i = 0; i < n; i++) {
            w[i] = 0.5 + uniform(r);
            for (int c = 0; c < 3; c++) p[3 * i + c] = gauss(r);
        }
        if (trial % 4 == 0) /* flat ring: H of rank 2, the rotation still unique */
            for (size_t i = 0; i < n; i++) p[3 * i + 2] = 0.25;
        rigid_ring(n, p, Q, t, q);
        /* H and the bound as local_fit_horn forms them */
        double pc[3] = {0, 0, 0}, qc[3] = {0, 0, 0}, ws = 0, H[9] = {0}, ga = 0, gb = 0, J[9];
        for (size_t i = 0; i < n; i++) {
            ws += w[i];
            for (int c = 0; c < 3; c++) pc[c] += w[i] * p[3 * i + c], qc[c] += w[i] * q[3 * i + c];
        }
        for (int c = 0; c < 3; c++) pc[c] /= ws, qc[c] /= ws;
        for (size_t i = 0; i < n; i++)
            for (int a = 0; a < 3; a++) {
                ga += w[i] * (p[3 * i + a] - pc[a]) * (p[3 * i + a] - pc[a]);
                gb += w[i] * (q[3 * i + a] - qc[a]) * (q[3 * i + a] - qc[a]);
                for (int b = 0; b < 3; b++) H[3 * a + b] += w[i] * (q[3 * i + a] - qc[a]) * (p[3 * i + b] - pc[b]);
            }
        const unsigned fl = sac__rotation_horn(H, sqrt(ga * gb), V);
        const double kappa = ring_condition(n, p, q, w);
        CHECK(fl == 0, "rigid ring: horn flags %u", fl);
        CHECK(diff_fro(V, Q) <= horn_tolerance(kappa), "rigid ring: |U_horn - Q| = %g (kappa %g)", diff_fro(V, Q), kappa);
        e_rigid = maxd(e_rigid, diff_fro(V, Q));
        c_rigid = maxd(c_rigid, diff_fro(V, Q) / horn_tolerance(kappa));
        CHECK(sac__local_fit(SAC_FIT_ARITH_HORN, n, p, q, w, 0.0, pc, qc, J), "rigid ring: no horn fit (n %zu)", n);
        CHECK(diff_fro(J, Q) <= horn_tolerance(kappa), "rigid ring: |J_horn - Q| = %g (kappa %g)", diff_fro(J, Q), kappa);
        e_fit = maxd(e_fit, diff_fro(J, Q));
        c_rigid = maxd(c_rigid, diff_fro(J, Q) / horn_tolerance(kappa));
        /* collinear: every point on one line through the ring's centre */
        double dir[3];
        random_axis(r, dir);
        for (size_t i = 0; i < n; i++) {
            const double s = gauss(r);
            for (int c = 0; c < 3; c++) p[3 * i + c] = 0.5 + s * dir[c];
        }
        rigid_ring(n, p, Q, t, q);
        double Hl[9] = {0};
        for (int c = 0; c < 3; c++) pc[c] = qc[c] = 0;
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++) pc[c] += p[3 * i + c] / (double)n, qc[c] += q[3 * i + c] / (double)n;
        for (size_t i = 0; i < n; i++)
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) Hl[3 * a + b] += (q[3 * i + a] - qc[a]) * (p[3 * i + b] - pc[b]);
        const unsigned fh = sac__rotation_horn(Hl, 0.0, V), fp = sac__polar3_rotation(Hl, U);
        CHECK(fh == fp, "collinear ring: horn flags %u, polar's %u", fh, fp);
        n_fallback += memcmp(U, V, sizeof U) == 0;
        CHECK(fabs(det3(V) - 1) <= 1e-14, "collinear ring: det U_horn - 1 = %g", det3(V) - 1);
        double Vt[9], VtV[9], Vd[3], Qd[3];
        transpose(V, Vt);
        matmul(Vt, V, VtV);
        for (int i = 0; i < 9; i++) e_lorth = maxd(e_lorth, fabs(VtV[i] - (i % 4 == 0 ? 1.0 : 0.0)));
        for (int c = 0; c < 3; c++) {
            Vd[c] = V[3 * c] * dir[0] + V[3 * c + 1] * dir[1] + V[3 * c + 2] * dir[2];
            Qd[c] = Q[3 * c] * dir[0] + Q[3 * c + 1] * dir[1] + Q[3 * c + 2] * dir[2];
        }
        e_line = maxd(e_line, sqrt((Vd[0] - Qd[0]) * (Vd[0] - Qd[0]) + (Vd[1] - Qd[1]) * (Vd[1] - Qd[1]) +
                                   (Vd[2] - Qd[2]) * (Vd[2] - Qd[2])));
    }
    CHECK(e_line <= 1e-7, "collinear ring: the line maps %g off the motion's", e_line);
    CHECK(e_lorth <= 1e-14, "collinear ring: U_horn^T U_horn - I = %g", e_lorth);
    CHECK(n_fallback >= 40, "collinear ring: %ld of 400 take polar's U", n_fallback);
    /* H = 0 and non-finite H: polar's identity and flag */
    const double Z[9] = {0};
    double Nn[9], Ni[9];
    memcpy(Nn, I3, sizeof Nn);
    memcpy(Ni, I3, sizeof Ni);
    Nn[4] = NAN, Ni[2] = -INFINITY;
    for (int i = 0; i < 9; i++) V[i] = 7.0;
    CHECK(sac__rotation_horn(Z, 1.0, V) == SAC_POLAR_SINGULAR && memcmp(V, I3, sizeof I3) == 0, "horn H = 0");
    for (int i = 0; i < 9; i++) V[i] = 7.0;
    CHECK(sac__rotation_horn(Nn, 1.0, V) == SAC_POLAR_NONFINITE && memcmp(V, I3, sizeof I3) == 0, "horn H with NaN");
    for (int i = 0; i < 9; i++) V[i] = 7.0;
    CHECK(sac__rotation_horn(Ni, 1.0, V) == SAC_POLAR_NONFINITE && memcmp(V, I3, sizeof I3) == 0, "horn H with -inf");
    /* a non-finite point: no fit; coincident points (H = 0): the identity */
    double pc[3], qc[3], J[9];
    for (int i = 0; i < 3 * N; i++) p[i] = gauss(r), q[i] = gauss(r);
    for (int i = 0; i < N; i++) w[i] = 1.0;
    q[4] = NAN;
    CHECK(!sac__local_fit(SAC_FIT_ARITH_HORN, N, p, q, w, 0.0, pc, qc, J), "horn fit of a NaN point");
    for (int i = 0; i < 3 * N; i++) p[i] = 1.0, q[i] = 2.0;
    CHECK(sac__local_fit(SAC_FIT_ARITH_HORN, N, p, q, w, 0.03, pc, qc, J) && memcmp(J, I3, sizeof I3) == 0,
          "horn fit of coincident points is not the identity");
    /* reflections: diag(1, 1, -1) (U = I, a double eigenvalue) and -I (det -1, U a half turn) */
    const double D[9] = {1, 0, 0, 0, 1, 0, 0, 0, -1}, M[9] = {-1, 0, 0, 0, -1, 0, 0, 0, -1};
    double P[9];
    sac__polar3(D, U, P), sac__rotation_horn(D, 0.0, V);
    CHECK(diff_fro(U, V) <= 1e-15, "horn diag(1, 1, -1): %g from polar's", diff_fro(U, V));
    sac__rotation_horn(M, 0.0, V);
    CHECK(fabs(det3(V) - 1) <= 1e-15 && fabs(V[0] + V[4] + V[8] + 1) <= 1e-15, "horn -I: det %g, trace %g", det3(V),
          V[0] + V[4] + V[8]);
    printf("horn special cases: 400 exact rigid rings (1/4 flat): |U - Q| %.2e, |J_fit - Q| %.2e, max / horn_tolerance %.3f; "
           "400 collinear rings: %ld take polar's U bit for bit, line off by %.2e, |U^TU - I| %.2e; 0, NaN, -inf: "
           "identity with polar's flag; diag(1,1,-1), -I\n",
           e_rigid, e_fit, c_rigid, n_fallback, e_line, e_lorth);
}

/* sac__local_fit HORN against POLAR on random rings (3 to 16 points; 1/3 flat; a rotation and
 * a stretch with noise) for each ridge of predict.c's fit_ridge {0, 0.003, 0.03, 0.3}: the same
 * return value, pc and qc bit for bit (one centroid arithmetic; H and P too), and
 * |J_horn - J_polar|_F <= (horn_tolerance(kappa) + 8 eps cond(P + lambda I)) max(1, |J_polar|_F),
 * kappa that of the ring's H (ring_condition): the ridge carries the rotations' difference
 * into J (damped: lambda (P + lambda I)^-1 <= 1), and the two inverses round differently, by
 * up to the solve's condition number (ridge_condition). */
static void test_local_fit_arith(rng *r)
{
    enum { N = 16 };
    static const double ridges[4] = {0.0, 0.003, 0.03, 0.3};
    double p[3 * N], q[3 * N], w[N], Q[9], k[3], A[9], t[3], e_max[4] = {0, 0, 0, 0}, c_max = 0, k_max = 0;
    long fits = 0, same = 0;
    for (int trial = 0; trial < 3000; trial++) {
        const size_t n = 3 + (size_t)(next_u64(r) % (N - 2));
        random_axis(r, k);
        quat_rotation(k, M_PI * (2 * uniform(r) - 1), Q);
        for (int i = 0; i < 9; i++) A[i] = Q[i] + 0.2 * gauss(r);
        for (int c = 0; c < 3; c++) t[c] = gauss(r);
        for (size_t i = 0; i < n; i++) {
            w[i] = 0.1 + uniform(r);
            for (int c = 0; c < 3; c++) p[3 * i + c] = trial % 3 == 0 && c == 2 ? 0.5 : gauss(r);
        }
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++)
                q[3 * i + c] = t[c] + A[3 * c] * p[3 * i] + A[3 * c + 1] * p[3 * i + 1] + A[3 * c + 2] * p[3 * i + 2] +
                               0.05 * gauss(r);
        const double kappa = ring_condition(n, p, q, w);
        k_max = maxd(k_max, kappa);
        for (int f = 0; f < 4; f++) {
            double pc[3], qc[3], J[9], pc2[3], qc2[3], J2[9];
            const int a = sac__local_fit(SAC_FIT_ARITH_POLAR, n, p, q, w, ridges[f], pc, qc, J);
            const int b = sac__local_fit(SAC_FIT_ARITH_HORN, n, p, q, w, ridges[f], pc2, qc2, J2);
            CHECK(a && b, "ridge %g: polar fit %d, horn fit %d (n %zu)", ridges[f], a, b, n);
            if (!a || !b) continue;
            CHECK(memcmp(pc, pc2, sizeof pc) == 0 && memcmp(qc, qc2, sizeof qc) == 0, "ridge %g: centroids differ",
                  ridges[f]);
            const double e = diff_fro(J, J2) / maxd(1.0, fro(J));
            const double cond = ridge_condition(n, p, w, ridges[f]);
            const double tol = horn_tolerance(kappa) + 8.0 * DBL_EPSILON * cond;
            CHECK(e <= tol, "ridge %g: |J_horn - J_polar| = %g (kappa %g, cond %g, n %zu, trial %d)", ridges[f], e, kappa,
                  cond, n, trial);
            e_max[f] = maxd(e_max[f], e);
            c_max = maxd(c_max, e / tol);
            fits++;
            same += memcmp(J, J2, sizeof J) == 0;
        }
    }
    CHECK(same < fits / 10, "horn J is polar's bit for bit on %ld of %ld fits", same, fits);
    printf("local fit horn vs polar: %ld fits on 3000 rings (1/3 flat; kappa up to %.2g), max |J_horn - J_polar| / "
           "max(1, |J|): ridge 0 %.2e, 0.003 %.2e, 0.03 %.2e, 0.3 %.2e; max / tolerance %.3f; %ld bit-equal\n",
           fits, k_max, e_max[0], e_max[1], e_max[2], e_max[3], c_max, same);
}

/* The mix weights (geometry/mix.c) against the same problem posed another way: minimize
 * beta^T G beta + mu sum_{j>=1} (beta_j - prior_j)^2 subject to sum beta = 1, by the KKT system
 * [2 (G + mu D), 1; 1^T, 0] [beta; lambda] = [2 mu D prior; 1] (D = diag(0, 1, ..., 1)),
 * solved by Gaussian elimination with partial pivoting. */
static int kkt_reference(size_t k, const double *G, const double *prior, double mu, double *beta)
{
    const size_t n = k + 1;
    double M[(SAC_MIX_MAX + 1) * (SAC_MIX_MAX + 2)];
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j <= n; j++) M[i * (n + 1) + j] = 0;
    for (size_t i = 0; i < k; i++) {
        for (size_t j = 0; j < k; j++) M[i * (n + 1) + j] = 2 * G[i * k + j] + (i == j && i > 0 ? 2 * mu : 0);
        M[i * (n + 1) + k] = 1;
        M[i * (n + 1) + n] = i > 0 ? 2 * mu * prior[i] : 0;
        M[k * (n + 1) + i] = 1;
    }
    M[k * (n + 1) + n] = 1;
    for (size_t c = 0; c < n; c++) {
        size_t piv = c;
        for (size_t i = c + 1; i < n; i++)
            if (fabs(M[i * (n + 1) + c]) > fabs(M[piv * (n + 1) + c])) piv = i;
        if (fabs(M[piv * (n + 1) + c]) < 1e-300) return 0;
        for (size_t j = 0; j <= n; j++) {
            double x = M[c * (n + 1) + j];
            M[c * (n + 1) + j] = M[piv * (n + 1) + j];
            M[piv * (n + 1) + j] = x;
        }
        for (size_t i = 0; i < n; i++) {
            if (i == c) continue;
            double f = M[i * (n + 1) + c] / M[c * (n + 1) + c];
            for (size_t j = c; j <= n; j++) M[i * (n + 1) + j] -= f * M[c * (n + 1) + j];
        }
    }
    for (size_t i = 0; i < k; i++) beta[i] = M[i * (n + 1) + n] / M[i * (n + 1) + i];
    return 1;
}

static void test_mix_weights(rng *r)
{
    double worst = 0;
    int solved = 0;
    for (int trial = 0; trial < 300; trial++) {
        const size_t k = 2 + (size_t)(trial % (SAC_MIX_MAX - 1)), m = 3 + (size_t)(trial % 40);
        double E[SAC_MIX_MAX][48], G[SAC_MIX_MAX * SAC_MIX_MAX], prior[SAC_MIX_MAX], beta[SAC_MIX_MAX], ref[SAC_MIX_MAX];
        for (size_t j = 0; j < k; j++) /* residual vectors, some nearly alike (references that agree) */
            for (size_t x = 0; x < m; x++) E[j][x] = gauss(r) + (j > 0 && trial % 3 == 0 ? 3 * E[0][x] : 0);
        for (size_t i = 0; i < k; i++)
            for (size_t j = 0; j < k; j++) {
                double g = 0;
                for (size_t x = 0; x < m; x++) g += E[i][x] * E[j][x];
                G[i * k + j] = g;
            }
        for (size_t j = 0; j < k; j++) prior[j] = 0;
        if (trial % 2) prior[0] = 1; /* a P-frame */
        else prior[0] = 0.25, prior[1] = 0.75; /* a B-frame */
        const double rel_mu = trial % 4 == 0 ? 0.01 : 0.1;
        double trace = 0;
        for (size_t i = 0; i < k; i++) trace += G[i * k + i];
        const int ok = sac__mix_weights(k, G, prior, rel_mu, 1e9, beta);
        CHECK(ok, "mix: k=%zu m=%zu not solved", k, m);
        CHECK(kkt_reference(k, G, prior, rel_mu * trace / (double)k, ref), "mix: the reference is singular");
        double sum = 0;
        for (size_t j = 0; j < k; j++) {
            sum += beta[j];
            const double e = fabs(beta[j] - ref[j]) / (1 + fabs(ref[j]));
            if (e > worst) worst = e;
        }
        CHECK(fabs(sum - 1) < 1e-12, "mix: weights sum to %.17g", sum);
        solved += ok;
        /* a bound on the weights' absolute sum below theirs: the prior comes back */
        double abs_sum = 0;
        for (size_t j = 0; j < k; j++) abs_sum += fabs(ref[j]);
        if (abs_sum > 1.001) {
            CHECK(!sac__mix_weights(k, G, prior, rel_mu, abs_sum * 0.999, beta), "mix: the bound is ignored");
            for (size_t j = 0; j < k; j++) CHECK(beta[j] == prior[j], "mix: refused weights are not the prior");
        }
    }
    CHECK(worst < 1e-8, "mix: weights differ from the KKT reference by %.3g (relative)", worst);
    /* degenerate input: nothing to fit (all residuals 0), a non-finite Gram matrix */
    double G0[4] = {0, 0, 0, 0}, G1[4] = {NAN, 0, 0, 1}, pr[2] = {1, 0}, beta[2];
    CHECK(!sac__mix_weights(2, G0, pr, 0.1, 8, beta) && beta[0] == 1 && beta[1] == 0, "mix: zero residuals");
    CHECK(!sac__mix_weights(2, G1, pr, 0.1, 8, beta) && beta[0] == 1 && beta[1] == 0, "mix: NaN");
    CHECK(!sac__mix_weights(1, G0, pr, 0.1, 8, beta), "mix: one predictor");
    printf("mix weights: %d solved, against the KKT reference %.1e (relative)\n", solved, worst);
}

/* One reference ring of the lanes test: kind 0 a ring moved affinely with noise (a third of
 * them flat), 1 collinear (Horn's double root: the scalar fallback), 2 all at one point (H = 0),
 * 3 a collapsed ring (the ridge map's stretch check), 4 an infinity (non-finite H), 5 huge
 * (1e150) and 6 tiny (1e-150) coordinates. */
static void lanes_ring(rng *r, int kind, size_t n, const double *q, double *p)
{
    double Q[9], k[3], A[9], t[3], dir[3];
    random_axis(r, k);
    quat_rotation(k, M_PI * (2 * uniform(r) - 1), Q);
    for (int i = 0; i < 9; i++) A[i] = Q[i] + 0.2 * gauss(r);
    for (int c = 0; c < 3; c++) t[c] = gauss(r);
    random_axis(r, dir);
    const double scale = kind == 5 ? 1e150 : kind == 6 ? 1e-150 : 1.0;
    for (size_t i = 0; i < n; i++) {
        const double s = gauss(r);
        for (int c = 0; c < 3; c++) {
            double x = t[c] + A[3 * c] * q[3 * i] + A[3 * c + 1] * q[3 * i + 1] + A[3 * c + 2] * q[3 * i + 2] + 0.05 * gauss(r);
            if (kind == 1) x = 0.5 + s * dir[c];
            if (kind == 2) x = 0.25;
            if (kind == 3) x = t[c] + 1e-9 * gauss(r);
            p[3 * i + (size_t)c] = x * scale;
        }
    }
    if (kind == 4) p[3 * (n / 2) + 1] = INFINITY;
}

/* sac__local_fit_lanes and sac__rotation_horn_lanes against the scalar functions they must
 * reproduce bit for bit (tolerance 0: the decoder's closed loop drifts otherwise): 1 to
 * SAC_HORN_LANES lanes, every ridge of the format, both families, and lanes of every kind of
 * lanes_ring side by side, so that a lane leaving the common path (a fallback, a failed fit)
 * neither changes nor is changed by its neighbours. */
static void test_local_fit_lanes(rng *r)
{
    enum { N = 16, L = SAC_HORN_LANES };
    static const double ridges[4] = {0.0, 0.003, 0.03, 0.3};
    double q[3 * N], w[N], p[L][3 * N];
    long fits = 0, failed = 0, rotations = 0, flagged = 0;
    for (int trial = 0; trial < 4000; trial++) {
        const size_t n = 3 + (size_t)(next_u64(r) % (N - 2)), lanes = 1 + (size_t)(next_u64(r) % L);
        for (size_t i = 0; i < n; i++) {
            w[i] = 0.1 + uniform(r);
            for (int c = 0; c < 3; c++) q[3 * i + (size_t)c] = trial % 3 == 0 && c == 2 ? 0.5 : gauss(r);
        }
        sac_fit_ring ring;
        sac__local_fit_prepare(n, q, w, &ring);
        const double *pp[L];
        for (size_t l = 0; l < lanes; l++) {
            const int kind = trial % 2 ? 0 : (int)(next_u64(r) % 7);
            lanes_ring(r, kind, n, q, p[l]);
            pp[l] = p[l];
        }
        for (int identity = 0; identity < 2; identity++)
            for (int f = 0; f < 4; f++) {
                double pc[L][3], J[L][9];
                int ok[L];
                sac__local_fit_lanes(&ring, lanes, pp, ridges[f], identity, pc, J, ok);
                for (size_t l = 0; l < lanes; l++) {
                    double pc1[3], qc1[3], J1[9];
                    const int ok1 = identity ? sac__local_fit_identity_from(&ring, p[l], ridges[f], pc1, qc1, J1)
                                             : sac__local_fit_from(SAC_FIT_ARITH_HORN, &ring, p[l], ridges[f], pc1, qc1, J1);
                    CHECK(ok[l] == ok1, "lane %zu of %zu (identity %d, ridge %g): ok %d, scalar %d", l, lanes, identity,
                          ridges[f], ok[l], ok1);
                    fits++;
                    failed += !ok1;
                    if (!ok1 || ok[l] != ok1) continue;
                    CHECK(memcmp(pc[l], pc1, sizeof pc1) == 0 && memcmp(J[l], J1, sizeof J1) == 0,
                          "lane %zu of %zu (identity %d, ridge %g, n %zu): the fit differs from the scalar one", l, lanes,
                          identity, ridges[f], n);
                }
            }
        /* the rotation alone, on H from the same kinds and a zero or loose bound */
        double H[9][L], bound[L], U[9][L];
        unsigned fl[L];
        for (int l = 0; l < L; l++) {
            const size_t src = (size_t)l < lanes ? (size_t)l : 0;
            for (int i = 0; i < 9; i++) H[i][l] = p[src][i] * (trial % 5 == 0 && i == 4 ? 0.0 : 1.0);
            bound[l] = trial % 3 == 0 ? 0.0 : 10.0 * fabs(gauss(r));
        }
        sac__rotation_horn_lanes(lanes, (const double(*)[L])H, bound, U, fl);
        for (size_t l = 0; l < lanes; l++) {
            double Hl[9], Ul[9];
            for (int i = 0; i < 9; i++) Hl[i] = H[i][l];
            const unsigned f1 = sac__rotation_horn(Hl, bound[l], Ul);
            int same = f1 == fl[l];
            for (int i = 0; i < 9; i++) same &= memcmp(&U[i][l], &Ul[i], sizeof Ul[i]) == 0;
            CHECK(same, "rotation lane %zu of %zu: flags %u against %u, or U differs", l, lanes, fl[l], f1);
            rotations++;
            flagged += f1 != 0;
        }
    }
    CHECK(failed > 0 && failed < fits / 2, "%ld of %ld lane fits failed: the kinds must reach both outcomes", failed, fits);
    CHECK(flagged > 0, "no rotation lane took a fallback");
    printf("local fit lanes: %ld fits (%ld failed), %ld rotations (%ld flagged), bit for bit the scalar ones\n", fits,
           failed, rotations, flagged);
}

int main(void)
{
    rng r = {0x5ac0ull};
    test_polar_closed_form(&r);
    test_polar_random(&r);
    test_polar_special(&r);
    test_rotation(&r);
    test_fields(&r);
    test_local_fit(&r);
    test_mix_weights(&r);
    test_rotation_horn_random(&r);
    test_rotation_horn_special(&r);
    test_local_fit_arith(&r);
    test_local_fit_lanes(&r);
    if (failures) {
        printf("test_geometry: %d FAILURES\n", failures);
        return 1;
    }
    printf("test_geometry: all passed\n");
    return 0;
}
