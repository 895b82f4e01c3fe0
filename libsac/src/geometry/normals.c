/* normals.c - area-weighted vertex normals (see normals.h). */
#include "geometry/normals.h"

#include <string.h>

void sac__vertex_normals(size_t n, size_t m, const uint32_t *faces, const double *x, double *nrm)
{
    memset(nrm, 0, 3 * n * sizeof *nrm);
    for (size_t j = 0; j < m; j++) {
        const uint32_t *f = faces + 3 * j;
        const double *a = x + 3 * (size_t)f[0], *b = x + 3 * (size_t)f[1], *c = x + 3 * (size_t)f[2];
        const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const double cr[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        for (int k = 0; k < 3; k++)
            for (int r = 0; r < 3; r++) nrm[3 * (size_t)f[k] + (size_t)r] += cr[r];
    }
}
