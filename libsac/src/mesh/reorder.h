/* reorder.h - a traversal order of a mesh for an order-free stream (sac_encode_options.reorder):
 * faces depth-first over the most recently opened edge, each rotated to start at the edge it
 * was reached by, and vertices numbered by first use. The connectivity coder then finds most
 * triangles next to the last one and most vertices as "the next new one". */
#ifndef SAC_MESH_REORDER_H
#define SAC_MESH_REORDER_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"

/* faces (ntris x 3, valid) -> faces_out (ntris x 3: the faces in traversal order, rotated,
 * in the new numbering) and newid (nverts: the new index of each input vertex; vertices in no
 * face come last, in input order). Orientation is kept (rotations only). O(nverts + ntris). */
sac_error sac__mesh_traversal_order(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                    const uint32_t *faces, uint32_t *faces_out, uint32_t *newid);

#endif
