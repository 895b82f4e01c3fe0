/* order.h - the order in which the predictive mode codes the vertices of an inter-coded
 * frame (predictive/predict.c): each vertex is predicted from the vertices before it, so the
 * order decides how much of its neighbourhood is decoded when it is coded. */
#ifndef SAC_CODEC_PRED_ORDER_H
#define SAC_CODEC_PRED_ORDER_H

#include <stddef.h>
#include <stdint.h>
#include "common/alloc.h"
#include "common/error.h"

/* The vertex orders GRID's plan byte names (bit SAC_PRED_PLAN_ORDER). */
typedef enum sac_pred_order_rule {
    SAC_PRED_ORDER_BREADTH_FIRST = 0, /* the bit clear */
    SAC_PRED_ORDER_MOST_DECODED = 1   /* the bit set */
} sac_pred_order_rule;

/* Both rules go one connected component at a time, each started from its lowest-numbered
 * vertex, so every vertex but a component's first has a decoded neighbour when it is coded
 * and every component is contiguous in the order. vf_start, vf: the faces of each vertex in
 * face order (CSR over the nverts vertices of the ntris faces F). order (nverts) receives the
 * vertices in coding order, rank (nverts) each vertex's position in it.
 * Breadth-first: a vertex's undecoded neighbours join a queue as it is taken (in the order its
 * faces, then their corners, list them).
 * Most decoded first: the next vertex is the one with the most decoded neighbours (counted up
 * to SAC_PRED_ORDER_COUNT_MAX); among those, the one that reached that count first; where
 * several reached it at once, in the order the faces (then corners) of the vertex taken list
 * them. The coding front then stays smoother: more vertices are coded with three decoded
 * neighbours, fewer with two, which cost more bits. */
#define SAC_PRED_ORDER_COUNT_MAX 15
sac_error sac__pred_order(const sac_allocator *a, sac_message *msg, sac_pred_order_rule rule, size_t nverts,
                          size_t ntris, const uint32_t *F, const uint32_t *vf_start, const uint32_t *vf,
                          uint32_t *order, uint32_t *rank);

#endif
