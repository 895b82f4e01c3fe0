/* laplacian.c - FEM cotangent stiffness L and mass M (linear elements on triangles).
 *
 * These are the matrices of the manifold harmonics eigenproblem L h = lambda M h (Vallet &
 * Levy 2008). Per triangle with twice-area 2A = |u x v|, the angle at vertex a has
 * cot a = (u . v) / 2A, and the edge opposite a gets -cot a / 2 (the Galerkin stiffness
 * G^T A G of the linear hat functions). The mass is the exact integral of hat products:
 * A/6 on the diagonal, A/12 off it (or the row sums A/3 when lumped). Assembled through a
 * CHOLMOD triplet so duplicates are summed in triangle order (bit-reproducible). */
#include "mesh/laplacian.h"
#include "geometry/gradient.h"
#include "geometry/vec3.h"

#include <math.h>

/* |(p1 - p0) x (p2 - p0)| */
static double twice_area(const double *p0, const double *p1, const double *p2)
{
    double u[3], v[3], c[3];
    for (int d = 0; d < 3; d++) {
        u[d] = p1[d] - p0[d];
        v[d] = p2[d] - p0[d];
    }
    c[0] = u[1] * v[2] - u[2] * v[1];
    c[1] = u[2] * v[0] - u[0] * v[2];
    c[2] = u[0] * v[1] - u[1] * v[0];
    return sqrt(sac__dot3(c, c));
}

int sac__triangle_degenerate(const double *p0, const double *p1, const double *p2)
{
    /* the one test of geometry/gradient.h, so that the basis, the gradients and the solve
     * agree on which triangles carry nothing */
    return sac__triangle_is_degenerate(p0, p1, p2);
}

sac_error sac__mesh_check_input(size_t nverts, size_t ntris, const uint32_t *faces, const double *positions,
                                sac_message *msg)
{
    for (size_t i = 0; i < 3 * nverts; i++)
        if (!isfinite(positions[i]))
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "vertex %zu has a non-finite coordinate",
                             i / 3);
    for (size_t t = 0; t < 3 * ntris; t++)
        if (faces[t] >= nverts)
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "face %zu: vertex index %u >= %zu", t / 3,
                             (unsigned)faces[t], nverts);
    return SAC_OK;
}

/* appends (min(i,j), max(i,j), x): the upper triangle, as stype = 1 wants */
static void put(cholmod_triplet *T, uint32_t i, uint32_t j, double x)
{
    int *ti = (int *)T->i, *tj = (int *)T->j;
    double *tx = (double *)T->x;
    size_t k = T->nnz++;
    ti[k] = (int)(i < j ? i : j);
    tj[k] = (int)(i < j ? j : i);
    tx[k] = x;
}

sac_error sac__fem_matrices(size_t nverts, size_t ntris, const uint32_t *faces,
                            const double *positions, const uint32_t *vmap, size_t nrows,
                            int lumped, cholmod_sparse **out_L, cholmod_sparse **out_M,
                            cholmod_common *cc, sac_message *msg)
{
    if (out_L) *out_L = NULL;
    if (out_M) *out_M = NULL;
    if (!cc || (ntris && (!faces || !positions)) || (!vmap && nrows != nverts))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "fem_matrices: bad arguments");
    if (nrows > (size_t)INT32_MAX || ntris > (size_t)INT32_MAX / 6)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "fem_matrices: mesh too large");
    sac_error checked = sac__mesh_check_input(nverts, ntris, faces, positions, msg);
    if (checked != SAC_OK) return checked;

    cholmod_triplet *TL = NULL, *TM = NULL;
    size_t cap = 6 * (ntris ? ntris : 1);
    if (out_L) TL = cholmod_allocate_triplet(nrows, nrows, cap, 1, CHOLMOD_REAL, cc);
    if (out_M) TM = cholmod_allocate_triplet(nrows, nrows, cap, 1, CHOLMOD_REAL, cc);
    if ((out_L && !TL) || (out_M && !TM)) {
        cholmod_free_triplet(&TL, cc);
        cholmod_free_triplet(&TM, cc);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "fem_matrices: out of memory");
    }

    for (size_t t = 0; t < ntris; t++) {
        const uint32_t *f = faces + 3 * t;
        const double *p[3] = {positions + 3 * (size_t)f[0], positions + 3 * (size_t)f[1],
                              positions + 3 * (size_t)f[2]};
        /* degenerate: contributes nothing (the shared test, so the basis, the gradients and
         * the solve agree on which triangles carry nothing) */
        if (sac__triangle_is_degenerate(p[0], p[1], p[2])) continue;
        double a2 = twice_area(p[0], p[1], p[2]);
        uint32_t r[3];
        for (int c = 0; c < 3; c++) {
            r[c] = vmap ? vmap[f[c]] : f[c];
            if (r[c] >= nrows) {
                cholmod_free_triplet(&TL, cc);
                cholmod_free_triplet(&TM, cc);
                return sac__fail(msg, SAC_ERROR_INTERNAL, "fem_matrices: vertex %u has no row",
                                 (unsigned)f[c]);
            }
        }
        if (TL) {
            double w[3]; /* cot(angle at c) / 2 */
            for (int c = 0; c < 3; c++) {
                int b = (c + 1) % 3, e = (c + 2) % 3;
                double u[3], v[3];
                for (int d = 0; d < 3; d++) {
                    u[d] = p[b][d] - p[c][d];
                    v[d] = p[e][d] - p[c][d];
                }
                w[c] = 0.5 * sac__dot3(u, v) / a2;
            }
            for (int c = 0; c < 3; c++) {
                int b = (c + 1) % 3, e = (c + 2) % 3;
                put(TL, r[b], r[e], -w[c]);           /* the edge opposite c */
                put(TL, r[c], r[c], w[b] + w[e]);     /* minus the two off-diagonals of row c */
            }
        }
        if (TM) {
            double area = 0.5 * a2;
            for (int c = 0; c < 3; c++) {
                if (lumped) {
                    put(TM, r[c], r[c], area / 3.0);
                } else {
                    put(TM, r[c], r[c], area / 6.0);
                    put(TM, r[c], r[(c + 1) % 3], area / 12.0);
                }
            }
        }
    }

    sac_error err = SAC_OK;
    if (TL) {
        *out_L = cholmod_triplet_to_sparse(TL, TL->nnz, cc);
        if (!*out_L) err = SAC_ERROR_OUT_OF_MEMORY;
    }
    if (TM && err == SAC_OK) {
        *out_M = cholmod_triplet_to_sparse(TM, TM->nnz, cc);
        if (!*out_M) err = SAC_ERROR_OUT_OF_MEMORY;
    }
    cholmod_free_triplet(&TL, cc);
    cholmod_free_triplet(&TM, cc);
    if (err != SAC_OK) {
        if (out_L) cholmod_free_sparse(out_L, cc);
        if (out_M) cholmod_free_sparse(out_M, cc);
        return sac__fail(msg, err, "fem_matrices: CHOLMOD assembly failed (status %d)", cc->status);
    }
    return SAC_OK;
}

void sac__sym_upper_matvec(const cholmod_sparse *A, const double *x, double *y)
{
    const int *Ap = (const int *)A->p, *Ai = (const int *)A->i;
    const double *Ax = (const double *)A->x;
    size_t n = A->nrow;
    for (size_t i = 0; i < n; i++) y[i] = 0.0;
    for (size_t j = 0; j < n; j++) {
        double xj = x[j], acc = 0.0;
        for (int p = Ap[j]; p < Ap[j + 1]; p++) {
            size_t i = (size_t)Ai[p];
            double a = Ax[p];
            if (i == j) {
                acc += a * xj;
            } else {
                y[i] += a * xj;
                acc += a * x[i];
            }
        }
        y[j] += acc;
    }
}
