/* mesh_traversal.h - lossless coding of a triangle list up to renumbering: the decoder
 * rebuilds the mesh in a canonical traversal order (faces, their rotation and the vertex
 * numbering are the coder's), so the gate edge of most faces is implicit and a manifold
 * costs a few bits per vertex. See mesh_traversal.c for the scheme. */
#ifndef SAC_CODING_MESH_TRAVERSAL_H
#define SAC_CODING_MESH_TRAVERSAL_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"
#include "coding/rangecoder.h"

/* Encoder. faces: ntris x 3, any order, every index < nverts, no face with a repeated
 * vertex (the caller checks; any other triangle list is fine: non-manifold edges, mixed
 * orientation, several components, duplicate faces, unused vertices). Codes the
 * connectivity and writes the mesh as the decoder will rebuild it: faces_out (ntris x 3)
 * in decode order and rotation, in the new numbering; newid (nverts) gives the new index
 * of each input vertex (a permutation of 0..nverts-1; vertices in no face get the last
 * ids, in input order). faces_out holds each input face renumbered by newid and rotated
 * (cyclically: orientation kept). Allocates O(nverts + ntris) scratch; fails only with
 * SAC_ERROR_OUT_OF_MEMORY (also when nverts >= 2^32 - 1 or 3 * ntris >= 2^32 - 1: the
 * coder's indices are uint32). O((nverts + ntris) log ntris) time. */
sac_error sac__traversal_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e,
                                size_t nverts, size_t ntris, const uint32_t *faces,
                                uint32_t *faces_out, uint32_t *newid);

/* Decoder: ntris x 3 indices into faces, each < nverts, no repeated vertex in a face;
 * else SAC_ERROR_CORRUPT_STREAM (or SAC_ERROR_TRUNCATED_STREAM when the input ran out),
 * with a message (SAC_ERROR_OUT_OF_MEMORY as for the encoder). Linear time and memory in
 * nverts + ntris whatever the stream. The caller still checks sac__rc_dec_status(d)
 * afterwards, as for any range-coded block. */
sac_error sac__traversal_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d,
                                size_t nverts, size_t ntris, uint32_t *faces);

#endif
