/* vec3.h - 3-vector arithmetic on double[3], written once: the exact operation order matters
 * where two stages must agree bit for bit (the gradient and the Poisson solve's degeneracy
 * tests). */
#ifndef SAC_GEOMETRY_VEC3_H
#define SAC_GEOMETRY_VEC3_H

/* r = a - b */
static inline void sac__sub3(double r[3], const double a[3], const double b[3])
{
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}

/* r = a x b (r must not alias a or b) */
static inline void sac__cross3(double r[3], const double a[3], const double b[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static inline double sac__dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

#endif
