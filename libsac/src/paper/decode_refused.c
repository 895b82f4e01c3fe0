/* decode_refused.c - the paper mode's decoder in the decoder-only build: absent (see decode.h). */
#include "paper/decode.h"

sac_error sac__paper_open(const sac_allocator *a, sac_message *msg, const sac_header *h, sac_context *ctx,
                          sac_reader *mesh, sac_reader *basis, uint32_t *faces, double *pos0, struct sac_session **out)
{
    (void)a, (void)h, (void)ctx, (void)mesh, (void)basis, (void)faces, (void)pos0;
    *out = NULL;
    return sac__fail(msg, SAC_ERROR_UNSUPPORTED,
                     "a paper-mode stream (mode 0): this libsac is a decoder-only build, which decodes the predictive mode only");
}

sac_error sac__paper_frame(struct sac_session *s, sac_message *msg, size_t f, uint8_t type, const double *prev,
                           sac_reader *payload, double *out)
{
    (void)s, (void)f, (void)type, (void)prev, (void)payload, (void)out;
    return sac__fail(msg, SAC_ERROR_INTERNAL, "no paper-mode decoder in this build");
}

void sac__paper_restart(struct sac_session *s, const double *pos0) { (void)s, (void)pos0; }
void sac__paper_close(struct sac_session *s) { (void)s; }
