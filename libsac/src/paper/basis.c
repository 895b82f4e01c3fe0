/* basis.c - the codec's use of the spectral stage: the basis of M'_0 (mhb.c), the stream's
 * BASIS section (cluster partition + fingerprint), and the dense operators (projection.c). */
#include "paper/basis.h"

#include <stdio.h>
#include <string.h>

#include <suitesparse/cholmod.h>

#include "common/alloc.h"
#include "spectral/fingerprint.h"
#include "spectral/mhb.h"
#include "spectral/projection.h"

typedef struct basis_impl {
    sac_mhb mhb;
    sac_projection proj;
} basis_impl;

void sac__codec_basis_free(const sac_allocator *a, sac_codec_basis *b)
{
    if (!b) return;
    basis_impl *impl = b->impl;
    if (impl) {
        sac__projection_free(a, &impl->proj);
        sac__mhb_free(a, &impl->mhb);
        sac__free(a, impl);
    }
    sac__free(a, b->cluster_sizes);
    sac__free(a, b->fp);
    memset(b, 0, sizeof *b);
}

sac_error sac__codec_basis_build(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double *pos, size_t requested, const uint16_t *clusters,
                                 size_t nclusters, sac_codec_basis *out)
{
    memset(out, 0, sizeof *out);
    basis_impl *impl = sac__calloc(a, 1, sizeof *impl);
    uint32_t *sizes = clusters ? sac__alloc(a, nclusters, sizeof *sizes) : NULL;
    if (!impl || (clusters && !sizes)) {
        sac__free(a, impl);
        sac__free(a, sizes);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    for (size_t i = 0; clusters && i < nclusters; i++) sizes[i] = clusters[i];
    out->impl = impl;
    out->nverts = nverts;
    out->ntris = ntris;
    cholmod_common cc;
    cholmod_start(&cc);
    cc.print = 0;
    sac_error err = sac__mhb_compute(a, &cc, nverts, ntris, faces, pos, requested, sizes, nclusters, NULL, &impl->mhb, msg);
    if (err == SAC_OK)
        err = sac__projection_create(a, &cc, nverts, ntris, faces, pos, &impl->mhb, SAC_PROJECTION_VERTEX, &impl->proj, msg);
    cholmod_finish(&cc);
    sac__free(a, sizes);
    if (err != SAC_OK) {
        sac__codec_basis_free(a, out);
        return err;
    }
    const sac_mhb *h = &impl->mhb;
    out->l = h->l;
    out->nclusters = h->nclusters;
    out->cluster_sizes = sac__alloc(a, h->nclusters, sizeof *out->cluster_sizes);
    out->fp = sac__alloc(a, SAC_FINGERPRINT_LEN(h->l), sizeof *out->fp);
    if (!out->cluster_sizes || !out->fp) {
        sac__codec_basis_free(a, out);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    for (size_t i = 0; i < h->nclusters; i++) {
        if (h->cluster_sizes[i] > UINT16_MAX) {
            sac__codec_basis_free(a, out);
            return sac__fail(msg, SAC_ERROR_INTERNAL, "eigenvalue cluster of %u bases", (unsigned)h->cluster_sizes[i]);
        }
        out->cluster_sizes[i] = (uint16_t)h->cluster_sizes[i];
    }
    memcpy(out->fp, h->fingerprint, SAC_FINGERPRINT_LEN(h->l) * sizeof *out->fp);
    return SAC_OK;
}

void sac__codec_project(const sac_codec_basis *b, const double *fields, double *desc)
{
    const basis_impl *impl = b->impl;
    sac__project(&impl->proj, fields, desc);
}

void sac__codec_reconstruct(const sac_codec_basis *b, const double *desc, double *fields)
{
    const basis_impl *impl = b->impl;
    sac__reconstruct(&impl->proj, desc, fields);
}

void sac__codec_basis_operators(const sac_codec_basis *b, const double **PmT, const double **Rt)
{
    const basis_impl *impl = b->impl;
    *PmT = impl->proj.PmT;
    *Rt = impl->proj.Rt;
}

void sac__codec_basis_write(const sac_codec_basis *b, sac_writer *w)
{
    sac__put_u16(w, (uint16_t)b->l);
    sac__put_u16(w, (uint16_t)b->nclusters);
    for (size_t i = 0; i < b->nclusters; i++) sac__put_u16(w, b->cluster_sizes[i]);
    for (size_t i = 0; i < SAC_FINGERPRINT_LEN(b->l); i++) sac__put_f32(w, b->fp[i]);
}

sac_error sac__codec_basis_read(sac_reader *r, sac_message *msg, size_t l, uint16_t *clusters, size_t *nclusters,
                                const uint8_t **fp_out)
{
    size_t stored_l = sac__get_u16(r), nc = sac__get_u16(r);
    if (sac__reader_failed(r) || stored_l != l || nc < 1 || nc > l)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "BASIS section: %zu bases in %zu clusters, the header says %zu bases",
                         stored_l, nc, l);
    size_t sum = 0;
    for (size_t i = 0; i < nc; i++) {
        clusters[i] = sac__get_u16(r);
        if (clusters[i] == 0) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "BASIS section: empty cluster %zu", i);
        sum += clusters[i];
    }
    if (sum != l) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "BASIS section: clusters hold %zu bases, not %zu", sum, l);
    *fp_out = sac__get_span(r, 4 * SAC_FINGERPRINT_LEN(l));
    if (!*fp_out || sac__reader_left(r) != 0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "BASIS section has the wrong length");
    *nclusters = nc;
    return SAC_OK;
}

sac_error sac__codec_basis_verify(const sac_codec_basis *b, sac_message *msg, const uint8_t *fp_bytes)
{
    const size_t len = SAC_FINGERPRINT_LEN(b->l);
    float expected[SAC_FINGERPRINT_LEN(4096)];
    sac_reader r;
    sac__reader_init(&r, fp_bytes, 4 * len);
    for (size_t i = 0; i < len; i++) expected[i] = sac__get_f32(&r);
    size_t k = 0;
    sac_error err = sac__mhb_fingerprint_compare(b->l, expected, b->l, b->fp, &k, msg);
    if (err != SAC_OK) {
        /* keep the fingerprint's own explanation, and say what it means for the user */
        char detail[1024];
        snprintf(detail, sizeof detail, "%.1000s", msg->text);
        return sac__fail(msg, SAC_ERROR_BASIS_MISMATCH,
                         "this decoder's spectral basis differs from the encoder's at basis %zu (%s); the stream cannot be "
                         "decoded here",
                         k, detail);
    }
    return SAC_OK;
}
