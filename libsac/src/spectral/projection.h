/* projection.h - the dense per-frame operators between per-triangle scalar fields and
 * spectral descriptors (the paper's eqs 6, 8, 9 and 10, 11), precomputed once per animation. */
#ifndef SAC_SPECTRAL_PROJECTION_H
#define SAC_SPECTRAL_PROJECTION_H

#include <stddef.h>
#include <stdint.h>
#include <suitesparse/cholmod.h>

#include "sac.h"
#include "common/error.h"
#include "spectral/mhb.h"

/* The nine per-triangle fields of a frame: a1 a2 a3 (log U, eq 7), a b c d e f (P, eq 4). */
#define SAC_NFIELDS 9

/* Relative weight of the regularizer of C^T C (see SAC_PROJECTION_VERTEX). */
#define SAC_PROJECTION_REG 1e-10

typedef enum sac_projection_kind {
    /* The paper: f_v = (C^T C)^-1 C^T f_t (eq 6), descriptor_k = <H_k, f_v>_M (eqs 8, 9),
     * i.e. Pm = H^T M (C^T C)^-1 C^T, computed as the transpose of C Y with
     * (C^T C + eps U) Y = M H (l solves, one CHOLMOD factorization). C^T C is singular where a
     * component is 3-colourable (a field +1/-1/0 on the three colour classes averages to 0 on
     * every triangle: a regular grid, some pieces of real meshes) and on vertices in no
     * triangle. U is the graph Laplacian of the triangle edges (edge weights = number of
     * triangles holding the edge) plus 1 on the diagonal of a vertex in no triangle, and
     * eps = SAC_PROJECTION_REG: it damps exactly those oscillating null fields, and changes
     * smooth fields by about eps * lambda h^2 (relative), and leaves Pm R = I to within 1e-8
     * (tests/c/test_spectral.c). */
    SAC_PROJECTION_VERTEX = 0,
    /* Least squares in the span of C H: descriptors d = argmin ||C H d - f_t||_2, i.e.
     * Pm = (R^T R)^-1 R^T with R = C H (the alternative of the method notes). */
    SAC_PROJECTION_LSQ = 1
} sac_projection_kind;

typedef struct sac_projection {
    size_t ntris;  /* m */
    size_t l;
    int kind;      /* sac_projection_kind */
    /* Pm stored column-major, i.e. PmT m x l row-major: descriptor_k = sum_j PmT[j*l + k] f[j] */
    double *PmT;
    /* R = C H stored column-major, i.e. Rt l x m row-major: f[j] = sum_k Rt[k*m + j] d[k] */
    double *Rt;
} sac_projection;

/* Builds both operators for the mesh the basis was computed on (same nverts, faces and
 * positions; the mass matrix is rebuilt with basis->lumped_mass). cc: an initialized
 * cholmod_common (settings changed during the call and restored). Identities (tested):
 * Pm R = I to rounding for SAC_PROJECTION_LSQ; for SAC_PROJECTION_VERTEX, Pm R = H^T M H = I
 * up to the regularization (1e-10 to 1e-9 on the test meshes), so project(reconstruct(d)) = d.
 * Errors: SAC_ERROR_INVALID_ARGUMENT, SAC_ERROR_NUMERICAL, SAC_ERROR_OUT_OF_MEMORY. */
sac_error sac__projection_create(const sac_allocator *a, cholmod_common *cc, size_t nverts,
                                 size_t ntris, const uint32_t *faces, const double *positions,
                                 const sac_mhb *basis, int kind, sac_projection *out,
                                 sac_message *msg);

void sac__projection_free(const sac_allocator *a, sac_projection *p);

/* desc[f*l + k] = sum_j Pm[k][j] fields[f*m + j] for f < nfields (fields SoA, nfields x m;
 * descriptors field-major, nfields x l). The sum over j runs in ascending order for every
 * (f, k): the result is bit-reproducible. */
void sac__project_n(const sac_projection *p, size_t nfields, const double *fields, double *desc);

/* fields[f*m + j] = sum_k R[j][k] desc[f*l + k], the sum over k in ascending order. */
void sac__reconstruct_n(const sac_projection *p, size_t nfields, const double *desc,
                        double *fields);

/* The nine fields of a frame at once (SAC_NFIELDS). */
void sac__project(const sac_projection *p, const double *fields, double *desc);
void sac__reconstruct(const sac_projection *p, const double *desc, double *fields);

#endif
