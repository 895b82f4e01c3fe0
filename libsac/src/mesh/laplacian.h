/* laplacian.h - FEM cotangent stiffness and mass matrices of a triangle mesh (linear elements). */
#ifndef SAC_MESH_LAPLACIAN_H
#define SAC_MESH_LAPLACIAN_H

#include <stddef.h>
#include <stdint.h>
#include <suitesparse/cholmod.h>

#include "sac.h"
#include "common/error.h"

/* 1 if the triangle (p0, p1, p2) is treated as degenerate: sac__triangle_is_degenerate of
 * geometry/gradient.h (|e1 x e2| <= SAC_DEGENERATE_EPS (|e1|^2 + |e2|^2)). Degenerate
 * triangles contribute nothing to L and M (no inf/NaN from their cotangents), and the
 * spectral stage treats their vertices as not held by them. */
int sac__triangle_degenerate(const double *p0, const double *p1, const double *p2);

/* SAC_ERROR_BAD_MESH, naming the vertex or face, unless every coordinate of positions (nverts
 * x 3) is finite and every index of faces (ntris x 3) is below nverts. */
sac_error sac__mesh_check_input(size_t nverts, size_t ntris, const uint32_t *faces, const double *positions,
                                sac_message *msg);

/* Builds, on the vertices listed in vmap, the FEM stiffness L (positive semi-definite,
 * L = G^T A G: L_ij = -(cot alpha_ij + cot beta_ij)/2 for an edge, L_ii = -sum_j L_ij) and the
 * FEM mass M (consistent: area/6 on the diagonal and area/12 off the diagonal per triangle;
 * lumped when lumped != 0: area/3 on the diagonal).
 *
 * vmap (may be NULL: identity, nrows = nverts) maps a mesh vertex to its row, or to
 * UINT32_MAX for a vertex left out; every vertex of a non-degenerate triangle must have a
 * row. Both matrices are nrows x nrows, real, stored as the upper triangle (stype = 1),
 * sorted and packed, duplicates summed in triangle order (deterministic). Either output may
 * be NULL (not built). positions must be finite, faces < nverts (checked: SAC_ERROR_BAD_MESH).
 * Matrices are allocated by CHOLMOD (free with cholmod_free_sparse on the same common). */
sac_error sac__fem_matrices(size_t nverts, size_t ntris, const uint32_t *faces,
                            const double *positions, const uint32_t *vmap, size_t nrows,
                            int lumped, cholmod_sparse **out_L, cholmod_sparse **out_M,
                            cholmod_common *cc, sac_message *msg);

/* y = A x for A in the form sac__fem_matrices builds (upper triangle, stype = 1, packed):
 * plain C in a fixed order, so it is bit-reproducible. x and y have A->nrow entries and
 * must not overlap. */
void sac__sym_upper_matvec(const cholmod_sparse *A, const double *x, double *y);

#endif
