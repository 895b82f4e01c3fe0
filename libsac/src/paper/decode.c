/* decode.c - the paper mode's side of sac_decoder (see decode.h). */
#include "paper/decode.h"

#include <stdio.h>

#include "coding/meshcoder.h"
#include "common/alloc.h"
#include "paper/basis.h"
#include "paper/session.h"

sac_error sac__paper_open(const sac_allocator *a, sac_message *msg, const sac_header *hdr, sac_context *ctx,
                          sac_reader *mesh, sac_reader *basis, uint32_t *faces, double *pos0, struct sac_session **out)
{
    *out = NULL;
    sac_error err = sac__mesh_decode(a, msg, mesh, hdr->nverts, hdr->ntris, faces, pos0);
    if (err != SAC_OK) return err;
    if (sac__reader_left(mesh) != 0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "%zu unexpected bytes at the end of the MESH section", sac__reader_left(mesh));
    uint16_t *clusters = sac__alloc(a, hdr->bases, sizeof *clusters);
    if (!clusters) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    size_t nclusters = 0;
    const uint8_t *fp = NULL;
    struct sac_session *s = NULL;
    err = sac__codec_basis_read(basis, msg, hdr->bases, clusters, &nclusters, &fp);
    if (err == SAC_OK) {
        sac_header h = *hdr;
        err = sac__session_create(a, msg, &h, faces, pos0, clusters, nclusters, ctx, 0, &s);
        if (err == SAC_ERROR_BAD_MESH) { /* no encoder writes a frame 0 it refuses: the stream is damaged */
            char why[600];
            snprintf(why, sizeof why, "%.590s", msg->text);
            err = sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the decoded frame 0 is not a valid mesh: %s", why);
        }
        if (err == SAC_OK && (h.bases != hdr->bases || h.ncomponents != hdr->ncomponents))
            err = sac__fail(msg, SAC_ERROR_BASIS_MISMATCH,
                            "the decoded mesh gives %u bases and %u components; the stream says %u and %u",
                            (unsigned)h.bases, (unsigned)h.ncomponents, (unsigned)hdr->bases, (unsigned)hdr->ncomponents);
    }
    sac__free(a, clusters);
    if (err == SAC_OK) err = sac__codec_basis_verify(&s->basis, msg, fp);
    if (err != SAC_OK) {
        sac__session_destroy(s);
        return err;
    }
    *out = s;
    return SAC_OK;
}

sac_error sac__paper_frame(struct sac_session *s, sac_message *msg, size_t f, uint8_t type, const double *prev,
                           sac_reader *payload, double *out)
{
    if (type == SAC_SECTION_IFRAME) return sac__iframe_decode(s, msg, (uint32_t)f, payload, out);
    return sac__pframe_decode(s, msg, (uint32_t)f, prev, payload, out);
}

void sac__paper_restart(struct sac_session *s, const double *pos0) { sac__session_reset_anchors(s, pos0); }

void sac__paper_close(struct sac_session *s) { sac__session_destroy(s); }
