/* format.c - the bitstream's framing. Every length is checked against the bytes left before
 * it is used, and every section's crc is checked before its payload is parsed. */
#include "codec/format.h"

#include <string.h>

#include "common/crc32.h"

const uint8_t sac__magic[8] = {0x89, 'S', 'A', 'C', '\r', '\n', 0x1a, '\n'};

void sac__header_write(sac_writer *w, const sac_header *h)
{
    size_t start = w->size;
    sac__put_bytes(w, sac__magic, 8);
    sac__put_u16(w, SAC_FORMAT_MAJOR);
    sac__put_u16(w, h->version_minor);
    sac__put_u32(w, h->nverts);
    sac__put_u32(w, h->ntris);
    sac__put_u32(w, h->nframes);
    sac__put_u8(w, h->mode);
    sac__put_u8(w, h->flags);
    sac__put_u8(w, h->bits);
    sac__put_u8(w, h->frame0_bits);
    sac__put_u16(w, h->bases_requested);
    sac__put_u16(w, h->bases);
    sac__put_u32(w, h->iframe_period);
    sac__put_u32(w, h->ncomponents);
    for (int i = 0; i < 20; i++) sac__put_u8(w, 0);
    if (!w->failed) sac__put_u32(w, sac__crc32(w->data + start, w->size - start));
}

sac_error sac__header_read(sac_reader *r, sac_message *msg, sac_header *h)
{
    memset(h, 0, sizeof *h);
    const uint8_t *pre = sac__get_span(r, SAC_PREAMBLE_SIZE);
    if (!pre) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "stream of %zu bytes is shorter than the preamble", r->size);
    if (memcmp(pre, sac__magic, 8) != 0)
        return sac__fail(msg, SAC_ERROR_UNSUPPORTED_VERSION, "not a libsac stream (bad magic number)");
    unsigned major = pre[8] | (unsigned)pre[9] << 8, minor = pre[10] | (unsigned)pre[11] << 8;
    if (!(major == 1 && minor <= SAC_FORMAT_1_MINOR_MAX) && !(major == SAC_FORMAT_MAJOR && minor <= SAC_FORMAT_MINOR))
        return sac__fail(msg, SAC_ERROR_UNSUPPORTED_VERSION, "stream format %u.%u; this decoder reads 1.0 to 1.%d and %d.0%s%.0d",
                         major, minor, SAC_FORMAT_1_MINOR_MAX, SAC_FORMAT_MAJOR, SAC_FORMAT_MINOR ? " to 2." : "",
                         SAC_FORMAT_MINOR);
    h->version_major = (uint16_t)major;
    h->version_minor = (uint16_t)minor;
    const uint8_t *body = sac__get_span(r, SAC_HEADER_SIZE + 4);
    if (!body) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "stream ends inside the header");
    uint32_t crc = sac__crc32_update(sac__crc32(pre, SAC_PREAMBLE_SIZE), body, SAC_HEADER_SIZE);
    sac_reader hr;
    sac__reader_init(&hr, body, SAC_HEADER_SIZE + 4);
    h->nverts = sac__get_u32(&hr);
    h->ntris = sac__get_u32(&hr);
    h->nframes = sac__get_u32(&hr);
    h->mode = sac__get_u8(&hr);
    h->flags = sac__get_u8(&hr);
    h->bits = sac__get_u8(&hr);
    h->frame0_bits = sac__get_u8(&hr);
    h->bases_requested = sac__get_u16(&hr);
    h->bases = sac__get_u16(&hr);
    h->iframe_period = sac__get_u32(&hr);
    h->ncomponents = sac__get_u32(&hr);
    int reserved = 0;
    for (int i = 0; i < 20; i++) reserved |= sac__get_u8(&hr);
    uint32_t stored = sac__get_u32(&hr);
    if (stored != crc) return sac__fail(msg, SAC_ERROR_CHECKSUM_MISMATCH, "header checksum mismatch");
    if (reserved) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "reserved header bytes are not zero");
    if (h->mode == SAC_MODE_PREDICTIVE) {
        /* the paper's parameters have no meaning here and must be zero */
        if (h->flags || h->bits || h->frame0_bits || h->bases || h->bases_requested)
            return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "predictive-mode header with paper-mode parameters set");
        if (h->nverts < 3 || h->ntris < 1 || h->nframes < 1)
            return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "header counts out of range (%u vertices, %u triangles, %u frames)",
                             (unsigned)h->nverts, (unsigned)h->ntris, (unsigned)h->nframes);
        if (h->ncomponents < 1 || h->ncomponents > h->nverts)
            return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "component count %u out of range", (unsigned)h->ncomponents);
        return SAC_OK;
    }
    if (h->mode != SAC_MODE_PAPER) return sac__fail(msg, SAC_ERROR_UNSUPPORTED, "unknown coding mode %u", h->mode);
    if (h->flags & ~SAC_FLAG_KNOWN) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "reserved flag bits set (0x%x)", h->flags);
    if (h->nverts < 3 || h->ntris < 1 || h->nframes < 1)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "header counts out of range (%u vertices, %u triangles, %u frames)",
                         (unsigned)h->nverts, (unsigned)h->ntris, (unsigned)h->nframes);
    if (h->bits < 1 || h->bits > 24 || h->frame0_bits < 1 || h->frame0_bits > 30)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "quantization bits out of range (%u, %u)", h->bits, h->frame0_bits);
    /* l <= requested, except that the null-space cluster (one basis per connected component,
     * spectral/mhb.h) is kept whole, so l may exceed it; the basis rebuild checks the partition. */
    if (h->bases < 1 || h->bases > SAC_MAX_BASES || h->bases >= h->nverts || h->bases_requested < 1 ||
        h->bases_requested > SAC_MAX_BASES)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "number of bases out of range (%u of %u requested)", h->bases,
                         h->bases_requested);
    if (h->ncomponents < 1 || h->ncomponents > h->nverts)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "component count %u out of range", (unsigned)h->ncomponents);
    return SAC_OK;
}

size_t sac__section_begin(sac_writer *w, uint8_t type)
{
    size_t begin = w->size;
    sac__put_u8(w, type);
    sac__put_u8(w, 0);
    sac__put_u16(w, 0);
    sac__put_u32(w, 0);
    return begin;
}

void sac__section_end(sac_writer *w, size_t begin)
{
    if (w->failed) return;
    size_t len = w->size - begin - 8;
    sac__patch_u32(w, begin + 4, (uint32_t)len);
    sac__put_u32(w, sac__crc32(w->data + begin, w->size - begin));
}

sac_error sac__section_read(sac_reader *r, sac_message *msg, uint8_t *type, sac_reader *payload)
{
    size_t at = r->pos;
    const uint8_t *head = sac__get_span(r, 8);
    if (!head) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "stream ends inside a section header at byte %zu", at);
    uint32_t len = head[4] | (uint32_t)head[5] << 8 | (uint32_t)head[6] << 16 | (uint32_t)head[7] << 24;
    *type = head[0];
    if (head[1] | head[2] | head[3])
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "reserved bytes of the section at byte %zu are not zero", at);
    if ((size_t)len + 4 > sac__reader_left(r))
        return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM,
                         "section at byte %zu declares %u bytes but only %zu remain", at, (unsigned)len,
                         sac__reader_left(r) >= 4 ? sac__reader_left(r) - 4 : 0);
    const uint8_t *body = sac__get_span(r, len);
    uint32_t stored = sac__get_u32(r);
    uint32_t crc = sac__crc32_update(sac__crc32(head, 8), body, len);
    if (crc != stored)
        return sac__fail(msg, SAC_ERROR_CHECKSUM_MISMATCH, "checksum mismatch in section type %u at byte %zu", *type, at);
    sac__reader_init(payload, body, len);
    return SAC_OK;
}
