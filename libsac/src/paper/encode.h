/* encode.h - sac_encode's paper-mode path (called by codec/encoder.c; not in the
 * decoder-only build). */
#ifndef SAC_PAPER_ENCODE_H
#define SAC_PAPER_ENCODE_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"

/* The paper's outline (section 3.7) end to end. Inputs already validated by sac_encode (the
 * paper mode's options included), the mesh in the order it is coded. On success *out_data is
 * allocated with the context's allocator and reconstruction (when not NULL, nframes x nverts
 * x 3) holds the decoder's frames; on failure neither is touched and msg says why
 * (SAC_ERROR_CANCELLED when o->progress asked to stop). st is filled where the encode gets to
 * (zeros where a field does not apply). */
sac_error sac__encode_paper(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t nverts,
                            size_t ntris, size_t nframes, const uint32_t *faces, const float *frames,
                            void **out_data, size_t *out_size, float *reconstruction, sac_encode_stats *st);

#endif
