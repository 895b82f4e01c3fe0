/* gradient.c - deformation gradient per triangle, J = V~ V^-1.
 *
 * V = [p2-p1, p3-p1, n] with n = (e1 x e2) / sqrt(|e1 x e2|): the fourth vertex of
 * Sumner & Popovic, scaled so that the tetrahedron's third edge has the size of the
 * other two (the deformation of the normal direction then weighs like theirs).
 * det V = |e1 x e2|^(3/2), so V^-1 is written with the adjugate. */
#include "geometry/gradient.h"
#include "geometry/vec3.h"

#include <math.h>

/* Columns e1, e2, n of the edge matrix; returns |e1 x e2| and sets *degenerate. */
static double edge_frame(const double p1[3], const double p2[3], const double p3[3],
                         double e1[3], double e2[3], double n[3], int *degenerate)
{
    sac__sub3(e1, p2, p1);
    sac__sub3(e2, p3, p1);
    sac__cross3(n, e1, e2);
    double len = sqrt(sac__dot3(n, n));
    *degenerate = !(len > SAC_DEGENERATE_EPS * (sac__dot3(e1, e1) + sac__dot3(e2, e2)));
    if (len > 0) {
        double s = 1.0 / sqrt(len);
        n[0] *= s;
        n[1] *= s;
        n[2] *= s;
    }
    return len;
}

int sac__triangle_is_degenerate(const double p1[3], const double p2[3], const double p3[3])
{
    double a[3], b[3], c[3];
    int degenerate;
    edge_frame(p1, p2, p3, a, b, c, &degenerate);
    return degenerate;
}

int sac__gradient_one(const double p1[3], const double p2[3], const double p3[3],
                      const double q1[3], const double q2[3], const double q3[3], double J[9])
{
    double a[3], b[3], c[3], d[3], e[3], f[3];
    int degenerate, unused;
    edge_frame(p1, p2, p3, a, b, c, &degenerate);
    if (degenerate) {
        for (int k = 0; k < 9; k++) J[k] = (k % 4 == 0) ? 1.0 : 0.0;
        return 0;
    }
    edge_frame(q1, q2, q3, d, e, f, &unused);
    /* Rows of V^-1 are (b x c, c x a, a x b) / det V, with V = [a b c] as columns. */
    double r0[3], r1[3], r2[3];
    sac__cross3(r0, b, c);
    sac__cross3(r1, c, a);
    sac__cross3(r2, a, b);
    double inv_det = 1.0 / sac__dot3(a, r0);
    for (int i = 0; i < 3; i++) {
        /* row i of V~ = (d_i, e_i, f_i) */
        for (int k = 0; k < 3; k++)
            J[i * 3 + k] = (d[i] * r0[k] + e[i] * r1[k] + f[i] * r2[k]) * inv_det;
    }
    return 1;
}

size_t sac__gradients(size_t ntris, const uint32_t *faces, const double *src, const double *dst,
                      double *J)
{
    size_t degenerate = 0;
    for (size_t j = 0; j < ntris; j++) {
        const uint32_t *f = faces + 3 * j;
        degenerate += !sac__gradient_one(src + 3 * (size_t)f[0], src + 3 * (size_t)f[1],
                                         src + 3 * (size_t)f[2], dst + 3 * (size_t)f[0],
                                         dst + 3 * (size_t)f[1], dst + 3 * (size_t)f[2], J + 9 * j);
    }
    return degenerate;
}
