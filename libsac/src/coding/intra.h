/* intra.h - frame 0 and I-frames of the predictive mode: every position snapped to a grid
 * and coded spatially, and frame 0's faces ahead of the positions. */
#ifndef SAC_CODING_INTRA_H
#define SAC_CODING_INTRA_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"

/* How frame 0's payload holds the faces (the GRID section's connectivity byte). */
typedef enum sac_pred_conn {
    SAC_PRED_CONN_NONE = -1,     /* I-frames: no faces (faces is input) */
    SAC_PRED_CONN_LIST = 0,      /* the triangle list in its order (coding/mesh_connectivity.c) */
    SAC_PRED_CONN_TRAVERSAL = 1, /* rebuilt in traversal order (coding/mesh_traversal.c): the
                                    encoder's faces must already be in that order */
    SAC_PRED_CONN_TRAVERSAL_IDS = 2, /* as 1, then each coded vertex's input index
                                       (the vertex order kept, the faces in the coder's) */
    SAC_PRED_CONN_TRAVERSAL_ORDER = 3 /* the triangle list as the traversal, the
                                         numbering, then the face order and rotation
                                         (coding/face_order.c): both orders kept */
} sac_pred_conn;

/* Frame 0 and I-frames: positions on the grid (origin, step: the intra step,
 * GRID step / 2^intra_shift), coded spatially with the mesh coder's predictor; with conn
 * other than SAC_PRED_CONN_NONE frame 0's payload also holds the faces (decoded into faces,
 * which must hold ntris x 3; else faces is input). out: decoded positions. */
/* ids (nverts; SAC_PRED_CONN_TRAVERSAL_IDS and _ORDER only, else NULL): the input index of
 * each coded vertex, a permutation: input to the encoder, output of the decoder (_IDS only),
 * which refuses one that is not a permutation. trav (SAC_PRED_CONN_TRAVERSAL_ORDER only, else
 * NULL): the traversal coder's faces (coding/mesh_traversal.h), whose vertex i is faces'
 * vertex ids[i]; faces are the input's, and so are the positions' numbering and the decoder's
 * faces: connectivity 3 is another coding of the triangle list, nothing else changes. */
sac_error sac__pred_intra_encode(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double origin[3], double step, const double *pos,
                                 sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav, sac_writer *w,
                                 double *out);
sac_error sac__pred_intra_decode(const sac_allocator *a, sac_message *msg, sac_reader *r, size_t nverts,
                                 size_t ntris, uint32_t *faces, const double origin[3], double step,
                                 sac_pred_conn conn, uint32_t *ids, double *out);
/* The bytes frame 0's payload spends on the faces (and the numbering and face order) under
 * conn, arguments as for sac__pred_intra_encode: how sac_encode picks the connectivity of a
 * stream that keeps both orders. */
sac_error sac__pred_conn_bytes(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                               const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids,
                               const uint32_t *trav, size_t *bytes);

#endif
