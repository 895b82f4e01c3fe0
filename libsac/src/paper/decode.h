/* decode.h - the paper mode's side of sac_decoder (codec/decoder.c calls it; the decoder
 * owns the framing, the frames' order and the errors' frame numbers). In the decoder-only
 * build (paper/decode_refused.c) opening refuses the stream with SAC_ERROR_UNSUPPORTED. */
#ifndef SAC_PAPER_DECODE_H
#define SAC_PAPER_DECODE_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "codec/format.h"
#include "common/bytes.h"
#include "common/error.h"

struct sac_session;

/* Frame 0 from the MESH payload (into faces, ntris x 3, and pos0, nverts x 3), then the basis
 * rebuilt from it and checked against the BASIS payload. ctx: the context (its backend table
 * runs the per-frame stages).
 * On success *out is the session the frames decode with; on failure NULL and msg says why. */
sac_error sac__paper_open(const sac_allocator *a, sac_message *msg, const sac_header *h, sac_context *ctx,
                          sac_reader *mesh, sac_reader *basis, uint32_t *faces, double *pos0, struct sac_session **out);
/* Decodes frame f (>= 1) from its section's payload (type: SAC_SECTION_PFRAME or _IFRAME)
 * into out; prev is frame f - 1 as decoded. */
sac_error sac__paper_frame(struct sac_session *s, sac_message *msg, size_t f, uint8_t type, const double *prev,
                           sac_reader *payload, double *out);
/* Frame 0 comes again (a seek to the start): the session's anchors return to pos0. */
void sac__paper_restart(struct sac_session *s, const double *pos0);
void sac__paper_close(struct sac_session *s);

#endif
