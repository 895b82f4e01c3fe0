/* face_order.h - lossless coding of the input's face order and corner rotation, given the
 * faces as the decoder already holds them (GRID connectivity 3: the traversal coder's
 * faces, renumbered to the input's vertex indices). With it a stream keeps the triangle list
 * exactly as given, for fewer bits than the triangle-list coder on meshes whose vertex
 * numbering does not follow the face order (see face_order.c; bench/README.md measures it). */
#ifndef SAC_CODING_FACE_ORDER_H
#define SAC_CODING_FACE_ORDER_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"
#include "coding/rangecoder.h"

/* known: ntris x 3, indices < nverts, no repeated vertex in a face. faces: the same faces,
 * permuted and each rotated cyclically (the orientation kept); SAC_ERROR_INTERNAL with a
 * message if it is not. Allocates O(nverts + ntris); O((nverts + ntris) log ntris) time. */
sac_error sac__face_order_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts,
                                 size_t ntris, const uint32_t *known, const uint32_t *faces);
/* Decodes faces (ntris x 3): known's faces in the coded order and rotation. Any stream
 * gives either that or SAC_ERROR_CORRUPT_STREAM / SAC_ERROR_TRUNCATED_STREAM with a message,
 * in O((nverts + ntris) log ntris) time. The caller still checks sac__rc_dec_status(d). */
sac_error sac__face_order_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t nverts,
                                 size_t ntris, const uint32_t *known, uint32_t *faces);

#endif
