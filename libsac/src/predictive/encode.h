/* encode.h - sac_encode's predictive-mode path (called by encoder.c). */
#ifndef SAC_CODEC_ENCODE_PREDICTIVE_H
#define SAC_CODEC_ENCODE_PREDICTIVE_H

#include "sac.h"
#include "common/error.h"

/* Inputs already validated by sac_encode. On success *out_data is allocated with the
 * context's allocator. st is always filled (zeros where a field does not apply). newid
 * (reorder 2, else NULL): the coded index of each input vertex, the mesh already in that
 * order; the stream then carries the input's numbering (GRID connectivity 2) and
 * reconstruction is in the input's vertex order. trav (with newid, else NULL): the mesh and
 * frames are the input's, and the stream codes the faces as trav, the traversal coder's faces
 * in the numbering newid, then the numbering and the face order (GRID connectivity 3). */
sac_error sac__encode_predictive(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t n, size_t m,
                                 size_t t, const uint32_t *faces, const float *frames, const uint32_t *newid,
                                 const uint32_t *trav,
                                 void **out_data, size_t *out_size, float *reconstruction, sac_encode_stats *st);

#endif
