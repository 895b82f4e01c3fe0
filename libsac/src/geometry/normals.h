/* normals.h - area-weighted vertex normals of a triangle mesh. The predictive mode's local
 * frames (predictive/predict.c) and the post-filter (predictive/postfilter.c) use them, so the
 * arithmetic is part of the bitstream: its order is fixed. */
#ifndef SAC_GEOMETRY_NORMALS_H
#define SAC_GEOMETRY_NORMALS_H

#include <stddef.h>
#include <stdint.h>

/* nrm (n x 3) = for each vertex, the sum over the faces (m x 3, in their order) that hold it of
 * (x_1 - x_0) x (x_2 - x_0), the face's corners in its order (twice the face's area along its
 * normal); not normalized. */
void sac__vertex_normals(size_t n, size_t m, const uint32_t *faces, const double *x, double *nrm);

#endif
