/* decoder.c - sac_decoder: frame-at-a-time decoding, seeking to I-frames, whole-stream
 * decoding, and stream info.
 *
 * At creation the decoder checks the framing of the whole stream (lengths, crcs, order)
 * and records where each frame's section starts; a stream damaged after frame 0 still
 * opens, and decoding stops at the damage with its error. Frame 0 and the basis are
 * rebuilt at creation, and the basis is checked against the stream's fingerprint. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "codec/decoder_state.h"
#include "paper/decode.h"
#include "predictive/predictive.h"
#include "predictive/gop.h"
#include "predictive/grid.h"
#include "predictive/postfilter.h"
#include "mesh/topology.h"
#include "common/alloc.h"
#include "predictive/batch.h"

/* What the framing scan finds. */
typedef struct scan_result {
    sac_header h;
    size_t mesh_at, mesh_len, basis_at, basis_len; /* payload offsets and lengths (BASIS, or GRID) */
    size_t available;
    sac_error damage;
    sac_message damage_msg;
    size_t bytes[6];    /* header, mesh, basis (GRID in the predictive mode), pframes, iframes, total */
    sac_pred_grid grid; /* predictive mode: the GRID section */
    int v11;            /* predictive mode: GRID has its gop byte, so random-access frames may be RFRAMEs */
    size_t intact;      /* sections (in coding order, frame 0's included) that read correctly */
} scan_result;

/* Checks the header and every section's framing; records frame offsets if offset != NULL
 * (sized after the header is read: the caller passes a callback-free two-pass instead):
 * offset[f] frame f's section, offset[nframes + b] the FILTER section of the
 * segment that ends at anchor b. a: the
 * allocator for the predictive mode's coding plan (NULL: malloc). */
/* The header and the sections before the frames (GRID and MESH, or MESH and BASIS), from r
 * (over data, size bytes) into res. */
static sac_error scan_head(sac_reader *rp, const uint8_t *data, size_t size, sac_message *msg, scan_result *res)
{
    sac_reader r = *rp;
    sac_error err = sac__header_read(&r, msg, &res->h);
    if (err != SAC_OK) return err;
    res->bytes[0] = r.pos;
    const sac_header *h = &res->h;
    /* A frame section takes at least its framing and frame index: bounds nframes by size. */
    if ((size_t)h->nframes - 1 > size / (SAC_SECTION_OVERHEAD + 4))
        return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "header declares %u frames, more than %zu bytes can hold",
                         (unsigned)h->nframes, size);
    sac_reader payload;
    uint8_t type;
    size_t at = r.pos;
    const int predictive = h->mode == SAC_MODE_PREDICTIVE;
    if (predictive) { /* GRID, then MESH */
        if ((err = sac__section_read(&r, msg, &type, &payload)) != SAC_OK) return err;
        if (type != SAC_SECTION_GRID) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "expected the GRID section, found type %u", type);
        res->basis_at = (size_t)(payload.data - data);
        res->basis_len = payload.size;
        res->bytes[2] = r.pos - at;
        sac_pred_grid g;
        if ((err = sac__pred_grid_read(&payload, res->h.version_major, res->h.version_minor, msg, &g)) != SAC_OK) return err;
        res->grid = g;
        res->v11 = res->basis_len >= 33; /* the gop byte is there (doc/format-1.x.md) */
        at = r.pos;
    }
    if ((err = sac__section_read(&r, msg, &type, &payload)) != SAC_OK) return err;
    if (type != SAC_SECTION_MESH) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "expected the MESH section, found type %u", type);
    res->mesh_at = (size_t)(payload.data - data);
    res->mesh_len = payload.size;
    res->bytes[1] = r.pos - at;
    /* The mesh coder spends at least 3 binary decisions per vertex (a residual per axis) and
     * 4 per triangle, and an adaptive context never costs less than -log2(1 - 127/65536) =
     * 0.0028 bits (coding/rangecoder.c): at most ~953 elements per byte. The cap keeps a
     * small hostile stream from making the decoder allocate gigabytes. */
    if ((double)h->nverts + (double)h->ntris > 1024.0 * (double)payload.size + 4096.0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "header declares %u vertices and %u triangles, more than a %zu-byte mesh section can hold",
                         (unsigned)h->nverts, (unsigned)h->ntris, payload.size);
    if (!predictive) {
        at = r.pos;
        if ((err = sac__section_read(&r, msg, &type, &payload)) != SAC_OK) return err;
        if (type != SAC_SECTION_BASIS) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "expected the BASIS section, found type %u", type);
        res->basis_at = (size_t)(payload.data - data);
        res->basis_len = payload.size;
        res->bytes[2] = r.pos - at;
    }
    *rp = r;
    return SAC_OK;
}

/* The frames' sections after scan_head, in coding order, to the END section: the intact ones,
 * the first damage and, if offset != NULL, where each frame's section starts. */
static sac_error scan_frames(const sac_allocator *a, sac_reader *rp, size_t size, scan_result *res, size_t *offset,
                             size_t offset_count, sac_message *msg)
{
    sac_reader r = *rp;
    const sac_header *h = &res->h;
    const int predictive = h->mode == SAC_MODE_PREDICTIVE;
    sac_reader payload;
    uint8_t type;
    size_t at;
    sac_error err;
    /* Sections come in coding order (predictive/gop.h: in the paper mode and with G = 1 that is
     * frame order); frames 0 .. available-1 are those whose sections, and all they depend on,
     * come before the first damage. */
    res->available = 1;
    sac_gop_entry *plan = NULL;
    uint32_t *pos = NULL;
    if (predictive && h->nframes > 1) {
        plan = sac__alloc(a, h->nframes, sizeof *plan);
        pos = sac__alloc(a, h->nframes, sizeof *pos);
        if (!plan || !pos) {
            sac__free(a, plan);
            sac__free(a, pos);
            return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the plan of %u frames", (unsigned)h->nframes);
        }
        sac__gop_plan(h->nframes, res->grid.gop, h->iframe_period, plan, pos);
    }
    size_t intact = 1; /* sections in coding order that read correctly */
    for (size_t i = 1; i <= h->nframes; i++) {
        at = r.pos;
        const size_t f = i == h->nframes ? i : plan ? plan[i].frame : i;
        err = sac__section_read(&r, &res->damage_msg, &type, &payload);
        if (err == SAC_OK) {
            int want_end = i == h->nframes;
            int iframe = h->iframe_period && f % h->iframe_period == 0;
            uint8_t want = want_end ? SAC_SECTION_END : iframe ? SAC_SECTION_IFRAME
                           : plan && plan[i].kind == SAC_GOP_B ? SAC_SECTION_BFRAME : SAC_SECTION_PFRAME;
            /* a random-access frame may be predicted from frame 0 instead (an RFRAME) */
            if (iframe && !want_end && predictive && res->v11 && type == SAC_SECTION_RFRAME) want = SAC_SECTION_RFRAME;
            /* the paper mode's encoder may code any frame as an I-frame (error_iframes) */
            if (!predictive && !want_end && want == SAC_SECTION_PFRAME && type == SAC_SECTION_IFRAME) want = SAC_SECTION_IFRAME;
            if (type != want)
                err = sac__fail(&res->damage_msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: expected section type %u, found %u", f,
                                want, type);
            else if (want_end && (payload.size != 4 || sac__get_u32(&payload) != h->nframes))
                err = sac__fail(&res->damage_msg, SAC_ERROR_CORRUPT_STREAM, "the END section does not repeat the frame count");
        }
        if (err != SAC_OK) {
            res->damage = err;
            break;
        }
        if (i == h->nframes) break;
        if (offset && f < offset_count) offset[f] = at;
        res->bytes[type == SAC_SECTION_IFRAME || type == SAC_SECTION_RFRAME ? 4 : 3] += r.pos - at;
        /* with the filter on, the segment's last section is followed by its FILTER section; where that
         * is damaged, so is the whole segment (every frame's output needs it) */
        if (res->grid.filter && plan && (i + 1 == h->nframes || plan[i + 1].seg_b != plan[i].seg_b)) {
            const size_t sa = plan[i].seg_a, sb = plan[i].seg_b, fat = r.pos;
            err = sac__section_read(&r, &res->damage_msg, &type, &payload);
            if (err == SAC_OK && type != SAC_SECTION_FILTER)
                err = sac__fail(&res->damage_msg, SAC_ERROR_CORRUPT_STREAM, "frames %zu..%zu: expected their FILTER section (type %u), found type %u",
                                sa + 1, sb, SAC_SECTION_FILTER, type);
            if (err == SAC_OK && (payload.size != 4 + (size_t)res->grid.filter * (sb - sa) || sac__get_u32(&payload) != sb))
                err = sac__fail(&res->damage_msg, SAC_ERROR_CORRUPT_STREAM, "frames %zu..%zu: the FILTER section is not theirs", sa + 1, sb);
            if (err != SAC_OK) {
                res->damage = err;
                intact = pos[sb];
                break;
            }
            if (offset && h->nframes + sb < offset_count) offset[h->nframes + sb] = fat;
            res->bytes[3] += r.pos - fat;
        }
        intact = i + 1;
    }
    res->available = res->intact = intact;
    if (pos) /* the first frame, in frame order, whose section is not intact */
        for (size_t f = 0; f < h->nframes; f++)
            if (pos[f] >= intact) {
                res->available = f;
                break;
            }
    sac__free(a, plan);
    sac__free(a, pos);
    if (res->damage == SAC_OK && sac__reader_left(&r) != 0) {
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "%zu trailing bytes after the END section", sac__reader_left(&r));
    }
    res->bytes[5] = size;
    return SAC_OK;
}

static sac_error scan(const sac_allocator *a, const uint8_t *data, size_t size, sac_message *msg, scan_result *res,
                      size_t *offset, size_t offset_count)
{
    memset(res, 0, sizeof *res);
    sac_reader r;
    sac__reader_init(&r, data, size);
    sac_error err = scan_head(&r, data, size, msg, res);
    if (err != SAC_OK) return err;
    return scan_frames(a, &r, size, res, offset, offset_count, msg);
}

static void fill_info(const scan_result *res, sac_stream_info *info)
{
    size_t keep = info->struct_size;
    sac_stream_info i;
    memset(&i, 0, sizeof i);
    i.struct_size = keep;
    i.version_major = res->h.version_major;
    i.version_minor = res->h.version_minor; /* the stream's format version, not this decoder's */
    i.nverts = res->h.nverts;
    i.ntris = res->h.ntris;
    i.nframes = res->h.nframes;
    i.ncomponents = res->h.ncomponents;
    i.mode = (sac_mode)res->h.mode;
    i.bases = res->h.bases;
    i.bases_requested = res->h.bases_requested;
    i.bits = res->h.bits;
    i.frame0_bits = res->h.frame0_bits;
    i.iframe_period = res->h.iframe_period;
    i.polar = (res->h.flags & SAC_FLAG_POLAR) != 0;
    i.entropy_coding = (res->h.flags & SAC_FLAG_ENTROPY) != 0;
    i.bytes_header = res->bytes[0];
    i.bytes_mesh = res->bytes[1];
    i.bytes_basis = res->h.mode == SAC_MODE_PREDICTIVE ? 0 : res->bytes[2];
    i.bytes_grid = res->h.mode == SAC_MODE_PREDICTIVE ? res->bytes[2] : 0;
    i.bytes_pframes = res->bytes[3];
    i.bytes_iframes = res->bytes[4];
    i.bytes_total = res->bytes[5];
    i.grid_step = res->grid.step;
    i.gop = res->h.mode == SAC_MODE_PREDICTIVE ? res->grid.gop : 0;
    i.order_free = res->h.mode != SAC_MODE_PREDICTIVE ? 0 : res->grid.conn == SAC_PRED_CONN_TRAVERSAL ? 1 : res->grid.conn == SAC_PRED_CONN_TRAVERSAL_IDS ? 2 : 0;
    i.intra_shift = res->h.mode == SAC_MODE_PREDICTIVE ? (unsigned)res->grid.intra_shift : 0;
    i.residual_coder = res->h.mode == SAC_MODE_PREDICTIVE ? (unsigned)res->grid.coder : 0;
    i.connectivity = res->h.mode == SAC_MODE_PREDICTIVE ? (unsigned)res->grid.conn : 0;
    i.mixed_refs = res->h.mode == SAC_MODE_PREDICTIVE ? res->grid.more : 0;
    i.component_links = res->h.mode == SAC_MODE_PREDICTIVE && (res->grid.plan & SAC_PRED_PLAN_LINKS) ? 1 : 0;
    i.coding_order = res->h.mode == SAC_MODE_PREDICTIVE && (res->grid.plan & SAC_PRED_PLAN_ORDER) ? 1 : 0;
    i.near_weight = res->h.mode == SAC_MODE_PREDICTIVE && (res->grid.plan & SAC_PRED_PLAN_NEAR) ? 1 : 0;
    i.distance_weight = res->h.mode == SAC_MODE_PREDICTIVE && (res->grid.plan & SAC_PRED_PLAN_DIST) ? 1 : 0;
    i.temporal_filter = res->h.mode == SAC_MODE_PREDICTIVE ? (unsigned)res->grid.filter : 0;
    i.vertex_steps = res->h.mode == SAC_MODE_PREDICTIVE && (res->grid.plan & SAC_PRED_PLAN_VSTEP) ? 1u : 0u;
    memcpy(info, &i, keep);
}

static int info_ok(const sac_stream_info *info)
{
    return info && info->struct_size >= sizeof(size_t) && info->struct_size <= sizeof *info;
}

sac_error sac_stream_info_get(const void *data, size_t size, sac_stream_info *info, char *error_message,
                              size_t error_message_size)
{
    sac_message msg;
    msg.text[0] = 0;
    if (!data || !info_ok(info)) {
        sac__fail(&msg, SAC_ERROR_INVALID_ARGUMENT, "sac_stream_info_get: NULL data or info.struct_size not set");
        if (error_message && error_message_size) snprintf(error_message, error_message_size, "%s", msg.text);
        return SAC_ERROR_INVALID_ARGUMENT;
    }
    scan_result *res = malloc(sizeof *res);
    if (!res) return SAC_ERROR_OUT_OF_MEMORY;
    sac_error err = scan(NULL, data, size, &msg, res, NULL, 0);
    if (err == SAC_OK) fill_info(res, info);
    else if (error_message && error_message_size) snprintf(error_message, error_message_size, "%s", msg.text);
    free(res);
    return err;
}

const char *sac_decoder_backend(sac_decoder *d)
{
    if (!d) return "";
    if (d->h.mode != SAC_MODE_PREDICTIVE || d->dev.st) return d->ctx->backend;
    if (d->dev.fallback.text[0]) snprintf(d->backend, sizeof d->backend, "cpu (%s)", d->dev.fallback.text);
    else snprintf(d->backend, sizeof d->backend, "cpu");
    return d->backend;
}

void sac_decoder_destroy(sac_decoder *d)
{
    if (!d) return;
    const sac_allocator *a = d->a;
    sac__paper_close(d->s);
    sac__pred_device_close(&d->dev);
    sac__pred_destroy(d->pred);
    sac__postfilter_destroy(d->pf);
    sac__free(a, d->filt);
    sac__free(a, d->data);
    sac__free(a, d->faces);
    sac__free(a, d->ids);
    sac__free(a, d->pos0);
    sac__free(a, d->prev);
    sac__free(a, d->cur);
    sac__free(a, d->offset);
    sac__free(a, d->plan);
    sac__free(a, d->plan_pos);
    sac__free(a, d->slot);
    sac__free(a, d->hist);
    sac__free(a, d->hist_frame);
    sac__free(a, d->slot_rabs);
    sac__free(a, d->slot_done);
    sac__dec_pred_free(d);
    sac__free(a, d);
}

static sac_error open_paper(sac_decoder *d, const scan_result *res, sac_message *msg)
{
    sac_reader mr, br;
    sac__reader_init(&mr, d->data + res->mesh_at, res->mesh_len);
    sac__reader_init(&br, d->data + res->basis_at, res->basis_len);
    return sac__paper_open(d->a, msg, &d->h, d->ctx, &mr, &br, d->faces, d->pos0, &d->s);
}

/* Predictive mode: the grid from GRID, frame 0 (and the faces) from MESH, the plan. */
static sac_error open_predictive(sac_decoder *d, const scan_result *res, sac_message *msg)
{
    for (int k = 0; k < 3; k++) d->grid_origin[k] = res->grid.origin[k];
    d->grid_step = res->grid.step;
    d->gop = res->grid.gop;
    d->fits = (int)res->grid.fits;
    d->info.grid_step = d->grid_step;
    d->intra_step = ldexp(d->grid_step, -res->grid.intra_shift);
    if (!(d->intra_step > 0)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the intra grid step underflows");
    sac_reader mr;
    sac__reader_init(&mr, d->data + res->mesh_at, res->mesh_len);
    if (res->grid.conn == SAC_PRED_CONN_TRAVERSAL_IDS && !(d->ids = sac__alloc(d->a, (size_t)d->h.nverts + 1, sizeof *d->ids)))
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    /* connectivity 3 decodes to the input's faces: from here on a stream like connectivity 0 */
    sac_error err = sac__pred_intra_decode(d->a, msg, &mr, d->h.nverts, d->h.ntris, d->faces, d->grid_origin,
                                           d->intra_step, (sac_pred_conn)res->grid.conn, d->ids, d->pos0);
    if (err != SAC_OK) return err;
    if (sac__reader_left(&mr) != 0)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "%zu unexpected bytes at the end of the MESH section", sac__reader_left(&mr));
    if ((err = sac__mesh_check_faces(msg, d->h.nverts, d->h.ntris, d->faces)) != SAC_OK)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "decoded connectivity is invalid: %.400s", msg->text);
    if ((err = sac__dec_pred_alloc(d, msg)) != SAC_OK) return err;
    const size_t n = d->h.nverts, t = d->h.nframes, slots = d->slots;
    d->plan = sac__alloc(d->a, t, sizeof *d->plan);
    d->plan_pos = sac__alloc(d->a, t, sizeof *d->plan_pos);
    d->slot = sac__calloc(d->a, slots * 3 * n, sizeof(double)); /* defined even where a damaged frame stops early */
    d->more = res->grid.more;
    d->hist_cap = res->grid.more > 1 ? res->grid.more : 1;
    d->hist = sac__alloc(d->a, d->hist_cap * 3 * n, sizeof(double));
    d->hist_frame = sac__alloc(d->a, d->hist_cap, sizeof *d->hist_frame);
    d->slot_rabs = sac__alloc(d->a, slots * n, sizeof *d->slot_rabs);
    d->slot_done = sac__calloc(d->a, slots, 1);
    if (!d->plan || !d->plan_pos || !d->slot || !d->hist || !d->hist_frame || !d->slot_rabs || !d->slot_done)
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for %zu decoded frames of %zu vertices",
                         slots + d->hist_cap, n);
    sac__gop_plan(t, d->gop, d->h.iframe_period, d->plan, d->plan_pos);
    err = sac__pred_create(d->a, msg, d->h.nverts, d->h.ntris, d->faces, d->grid_origin, d->grid_step,
                           (unsigned)res->grid.plan, &d->pred);
    if (err == SAC_OK && (res->grid.plan & SAC_PRED_PLAN_LINKS)) err = sac__pred_link(d->pred, msg, d->pos0);
    if (err == SAC_OK && (res->grid.plan & SAC_PRED_PLAN_VSTEP)) err = sac__pred_scale(d->pred, msg, d->pos0);
    if (err == SAC_OK) {
        sac__pred_set_coder(d->pred, res->grid.coder);
        sac__pred_set_arith(d->pred, res->h.version_major);
    }
    if (err == SAC_OK && d->ctx->pred_on_device) /* a device that refuses leaves pass 2 on the C path, its reason kept */
        (void)sac__pred_device_open(&d->dev, d->pred, d->ctx, &d->dev.fallback);
    if (err == SAC_OK && res->grid.filter) {
        d->filter = (unsigned)res->grid.filter;
        err = sac__postfilter_create(d->a, msg, n, d->h.ntris, d->faces, d->gop, &d->pf);
        /* the context's threads; its table only where pass 2 takes its device: "auto" keeps the
         * whole predictive decoder on the C path (bench/README.md, "OpenCL") */
        if (err == SAC_OK)
            err = sac__postfilter_bind_table(d->pf, d->ctx, d->ctx->pred_on_device ? d->ctx->be : &sac__backend_cpu, msg);
        if (err == SAC_OK && !(d->filt = sac__alloc(d->a, (size_t)d->gop * 3 * n, sizeof(double))))
            err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the post-filter");
    }
    return err;
}

sac_error sac_decoder_create(sac_context *ctx, const void *data, size_t size, sac_decoder **out)
{
    if (!ctx) return SAC_ERROR_INVALID_ARGUMENT;
    if (!out || !data) return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_decoder_create: NULL data or out");
    *out = NULL;
    const sac_allocator *a = ctx->alloc;
    sac_message msg;
    msg.text[0] = 0;
    sac_decoder *d = sac__calloc(a, 1, sizeof *d);
    scan_result *res = sac__calloc(a, 1, sizeof *res);
    sac_error err = SAC_OK;
    if (!d || !res) {
        err = sac__fail(&msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto fail;
    }
    d->ctx = ctx;
    d->a = a;
    if ((err = scan(a, data, size, &msg, res, NULL, 0)) != SAC_OK) goto fail;
    d->h = res->h;
    const size_t n = d->h.nverts, m = d->h.ntris, t = d->h.nframes;
    d->data = sac__alloc(a, size, 1);
    d->offset = sac__calloc(a, 2 * (size_t)t, sizeof *d->offset);
    d->faces = sac__alloc(a, 3 * m, sizeof *d->faces);
    d->pos0 = sac__alloc(a, 3 * n, sizeof(double));
    d->prev = sac__alloc(a, 3 * n, sizeof(double));
    d->cur = sac__alloc(a, 3 * n, sizeof(double));
    if (!d->data || !d->offset || !d->faces || !d->pos0 || !d->prev || !d->cur) {
        err = sac__fail(&msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for a stream of %zu vertices, %zu triangles", n, m);
        goto fail;
    }
    memcpy(d->data, data, size);
    d->size = size;
    if ((err = scan(a, d->data, size, &msg, res, d->offset, 2 * (size_t)t)) != SAC_OK) goto fail;
    d->info.struct_size = sizeof d->info;
    fill_info(res, &d->info);
    d->available = res->available;
    d->intact = res->intact;
    d->damage = res->damage;
    snprintf(d->damage_text, sizeof d->damage_text, "%s", res->damage_msg.text);

    if (d->h.mode == SAC_MODE_PREDICTIVE) err = open_predictive(d, res, &msg);
    else err = open_paper(d, res, &msg);
    if (err != SAC_OK) goto fail;
    sac__free(a, res);
    *out = d;
    return SAC_OK;
fail:
    sac__free(a, res);
    sac_decoder_destroy(d);
    return sac__ctx_take(ctx, err, &msg);
}

sac_error sac_decoder_info(const sac_decoder *d, sac_stream_info *info)
{
    if (!d || !info_ok(info)) return SAC_ERROR_INVALID_ARGUMENT;
    size_t keep = info->struct_size;
    memcpy(info, &d->info, keep);
    info->struct_size = keep;
    return SAC_OK;
}

sac_error sac_decoder_faces(sac_decoder *d, uint32_t *faces, size_t capacity)
{
    if (!d || !faces) return SAC_ERROR_INVALID_ARGUMENT;
    if (capacity < 3 * (size_t)d->h.ntris)
        return sac__fail(&d->msg, SAC_ERROR_BUFFER_TOO_SMALL, "faces needs %zu entries, got %zu", 3 * (size_t)d->h.ntris, capacity);
    memcpy(faces, d->faces, 3 * (size_t)d->h.ntris * sizeof *faces);
    if (d->ids) /* the input's vertex numbering */
        for (size_t j = 0; j < 3 * (size_t)d->h.ntris; j++) faces[j] = d->ids[faces[j]];
    return SAC_OK;
}

static sac_error pred_filter(sac_decoder *d, size_t f, const double *src)
{
    const size_t n3 = 3 * (size_t)d->h.nverts, a = d->seg_a, b = d->seg_b, len = b - a;
    if (d->plan[d->plan_pos[f]].kind == SAC_GOP_INTRA) { /* coded on its own: as decoded (a seek decodes it alone) */
        memcpy(d->cur, src, n3 * sizeof(double));
        return SAC_OK;
    }
    if (!(d->filt_valid && d->filt_a == a && d->filt_b == b)) {
        sac_reader r, payload;
        uint8_t type;
        sac__reader_init(&r, d->data + d->offset[d->h.nframes + b], d->size - d->offset[d->h.nframes + b]);
        sac_error err = sac__section_read(&r, &d->msg, &type, &payload);
        if (err != SAC_OK) return err;
        if (type != SAC_SECTION_FILTER || payload.size != 4 + d->filter * len)
            return sac__fail(&d->msg, SAC_ERROR_INTERNAL, "frame %zu: its FILTER section moved", f);
        uint8_t kappa[SAC_POSTFILTER_PASSES_MAX * SAC_GOP_MAX];
        memcpy(kappa, payload.data + 4, d->filter * len);
        const int b_intra = sac__gop_is_intra(d->h.iframe_period, b);
        for (size_t i = 0; i < d->filter * len; i++) {
            const size_t g = a + 1 + i % len;
            if (kappa[i] > SAC_POSTFILTER_ONE)
                return sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: filter strength %u (0..%d)", g, kappa[i],
                                 SAC_POSTFILTER_ONE);
            if (g == b && b_intra && kappa[i] != 0)
                return sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu: a frame coded on its own is filtered", g);
        }
        const double *in[SAC_GOP_MAX + 1];
        double *out[SAC_GOP_MAX];
        for (size_t i = 0; i <= len; i++) in[i] = sac__dec_slot_pos(d, i);
        for (size_t i = 0; i < len; i++) out[i] = d->filt + i * n3;
        sac__postfilter_segment(d->pf, a, b, b_intra, d->filter, in, NULL, kappa, out);
        d->filt_a = a, d->filt_b = b, d->filt_valid = 1;
    }
    memcpy(d->cur, d->filt + (f - a - 1) * n3, n3 * sizeof(double));
    return SAC_OK;
}

/* Decodes frame d->next into d->prev. */
static sac_error decode_one(sac_decoder *d)
{
    size_t f = d->next;
    if (f >= d->h.nframes) {
        if (d->damage != SAC_OK) /* every frame is intact, but the stream does not end as it should */
            return sac__fail(&d->msg, d->damage, "after the last frame: %s", d->damage_text);
        return sac__fail(&d->msg, SAC_ERROR_END_OF_STREAM, "no frames after frame %zu", f - 1);
    }
    if (f >= d->available)
        return sac__fail(&d->msg, d->damage, "decoding stopped at frame %zu: %s", f, d->damage_text);
    const size_t n3 = 3 * (size_t)d->h.nverts;
    sac_error err = SAC_OK;
    if (f == 0) {
        memcpy(d->cur, d->pos0, n3 * sizeof(double));
        if (d->s) sac__paper_restart(d->s, d->pos0);
    } else if (!d->s) {
        const double *src = NULL;
        err = sac__dec_pred_frame(d, f, &src);
        if (err == SAC_OK && sac__dec_filtering(d)) err = pred_filter(d, f, src);
        else if (err == SAC_OK) memcpy(d->cur, src, n3 * sizeof(double));
        if (err != SAC_OK) { /* keep the frame number in the message */
            char tmp[600];
            snprintf(tmp, sizeof tmp, "%.590s", d->msg.text);
            if (!strstr(tmp, "frame")) sac__fail(&d->msg, err, "frame %zu: %s", f, tmp);
        }
    } else {
        sac_reader r, payload;
        uint8_t type;
        sac__reader_init(&r, d->data + d->offset[f], d->size - d->offset[f]);
        err = sac__section_read(&r, &d->msg, &type, &payload);
        if (err == SAC_OK && type != SAC_SECTION_IFRAME && d->decoded != f)
            err = sac__fail(&d->msg, SAC_ERROR_INTERNAL, "frame %zu decoded out of order", f);
        if (err == SAC_OK) err = sac__paper_frame(d->s, &d->msg, f, type, d->prev, &payload, d->cur);
    }
    if (err == SAC_ERROR_BAD_MESH) { /* e.g. a non-finite frame from damaged data: the stream is at fault */
        char why[600];
        snprintf(why, sizeof why, "%.590s", d->msg.text);
        err = sac__fail(&d->msg, SAC_ERROR_CORRUPT_STREAM, "frame %zu does not decode to a valid mesh: %s", f, why);
    }
    if (err != SAC_OK) {
        /* a damaged frame ends decoding here: later frames chain from it */
        d->available = f;
        d->damage = err;
        memcpy(d->damage_text, d->msg.text, sizeof d->damage_text);
        return err;
    }
    double *tmp = d->prev;
    d->prev = d->cur;
    d->cur = tmp;
    d->next = f + 1;
    d->decoded = f + 1;
    return SAC_OK;
}

sac_error sac_decoder_next_frame(sac_decoder *d, float *positions, size_t capacity)
{
    if (!d || !positions) return SAC_ERROR_INVALID_ARGUMENT;
    const size_t n3 = 3 * (size_t)d->h.nverts;
    if (capacity < n3) return sac__fail(&d->msg, SAC_ERROR_BUFFER_TOO_SMALL, "positions needs %zu floats, got %zu", n3, capacity);
    sac_error err = decode_one(d);
    if (err != SAC_OK) return err;
    if (d->ids) /* the input's vertex order */
        for (size_t i = 0; i < d->h.nverts; i++)
            for (int k = 0; k < 3; k++) positions[3 * (size_t)d->ids[i] + (size_t)k] = (float)d->prev[3 * i + (size_t)k];
    else
        for (size_t i = 0; i < n3; i++) positions[i] = (float)d->prev[i];
    return SAC_OK;
}

size_t sac_decoder_position(const sac_decoder *d) { return d ? d->next : 0; }

sac_error sac_decoder_set_postfilter(sac_decoder *d, int enabled)
{
    if (!d) return SAC_ERROR_INVALID_ARGUMENT;
    if (enabled != 0 && enabled != 1)
        return sac__fail(&d->msg, SAC_ERROR_INVALID_ARGUMENT, "sac_decoder_set_postfilter: enabled is %d (0 or 1)", enabled);
    /* the filter's output is never a reference, so nothing decoded needs redoing */
    d->filter_off = !enabled;
    return SAC_OK;
}

sac_error sac_decoder_seek(sac_decoder *d, size_t frame)
{
    if (!d) return SAC_ERROR_INVALID_ARGUMENT;
    if (frame >= d->h.nframes)
        return sac__fail(&d->msg, SAC_ERROR_INVALID_ARGUMENT, "frame %zu is past the last frame (%u)", frame, (unsigned)d->h.nframes - 1);
    if (frame == d->next) return SAC_OK;
    if (!d->s) { /* predictive mode: the next call decodes what the frame needs */
        if (frame >= d->available)
            return sac__fail(&d->msg, d->damage, "decoding stopped at frame %zu: %s", d->available, d->damage_text);
        d->next = frame;
        return SAC_OK;
    }
    size_t start = d->h.iframe_period ? frame / d->h.iframe_period * d->h.iframe_period : 0;
    /* continue from where we are when that is on the way */
    if (!(d->next <= frame && d->next > start)) d->next = start;
    while (d->next < frame) {
        sac_error err = decode_one(d);
        if (err != SAC_OK) return err;
    }
    return SAC_OK;
}

size_t sac_decoder_last_error(sac_decoder *d, char *buf, size_t size)
{
    if (!d) return 0;
    size_t len = strlen(d->msg.text);
    if (buf && size) snprintf(buf, size, "%s", d->msg.text);
    return len;
}

sac_error sac_decode(sac_context *ctx, const void *data, size_t size, float *frames, size_t capacity, uint32_t *faces,
                     size_t faces_capacity)
{
    if (!ctx) return SAC_ERROR_INVALID_ARGUMENT;
    if (!frames) return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_decode: frames is NULL");
    sac_decoder *d = NULL;
    sac_error err = sac_decoder_create(ctx, data, size, &d);
    if (err != SAC_OK) return err;
    const size_t n3 = 3 * (size_t)d->h.nverts, t = d->h.nframes;
    if (capacity / n3 < t) {
        sac_decoder_destroy(d);
        return sac__ctx_fail(ctx, SAC_ERROR_BUFFER_TOO_SMALL, "frames needs %zu floats, got %zu", t * n3, capacity);
    }
    if (faces) err = sac_decoder_faces(d, faces, faces_capacity);
    for (size_t f = 0; f < t && err == SAC_OK; f++) err = sac_decoder_next_frame(d, frames + f * n3, n3);
    if (err == SAC_OK && d->damage != SAC_OK) /* the frames are intact, the end of the stream is not */
        err = sac__fail(&d->msg, d->damage, "%s", d->damage_text);
    if (err != SAC_OK) sac__ctx_take(ctx, err, &d->msg);
    sac_decoder_destroy(d);
    return err;
}

sac_error sac_decoder_decode_range(sac_decoder *d, size_t first, size_t count, float *positions, size_t capacity)
{
    if (!d || !positions) return SAC_ERROR_INVALID_ARGUMENT;
    const size_t n3 = 3 * (size_t)d->h.nverts, t = d->h.nframes;
    if (count == 0 || first >= t || count > t - first)
        return sac__fail(&d->msg, SAC_ERROR_INVALID_ARGUMENT, "frames %zu .. %zu + %zu are not all among the %zu frames", first,
                         first, count, t);
    if (capacity / n3 < count)
        return sac__fail(&d->msg, SAC_ERROR_BUFFER_TOO_SMALL, "positions needs %zu floats, got %zu", count * n3, capacity);
    sac_error err = sac_decoder_seek(d, first);
    for (size_t i = 0; i < count && err == SAC_OK; i++) err = sac_decoder_next_frame(d, positions + i * n3, n3);
    return err;
}

/* What sac_decoder_create and decoding allocate (see sac.h), term by term: the stream's copy
 * and framing, the decoded frames the decoder holds, the predictor's plan, the post-filter,
 * the passes' arrays, and a bound on the temporaries of creation (the plan's construction,
 * frame 0's decoding) and on the fixed-size structs. */
size_t sac_decoder_estimate_memory(const sac_stream_info *info, unsigned threads)
{
    if (!info_ok(info) || info->struct_size < offsetof(sac_stream_info, temporal_filter) + sizeof info->temporal_filter ||
        info->mode != SAC_MODE_PREDICTIVE || info->nverts == 0)
        return 0;
    if (threads == 0) threads = sac__threads_online();
    if (threads > SAC_MAX_THREADS) threads = SAC_MAX_THREADS;
    const double n = (double)info->nverts, m = (double)info->ntris, t = (double)info->nframes;
    const double gop = info->gop ? info->gop : 1, slots = gop + (threads > 1 ? 2 : 1);
    const double hist = info->mixed_refs > 1 ? info->mixed_refs : 1, filter = info->temporal_filter ? 1 : 0;
    double bytes = (double)info->bytes_total + t * (2 * sizeof(size_t) + sizeof(sac_gop_entry) + sizeof(uint32_t));
    bytes += 24 * m;                                   /* the faces: the decoder's and the plan's */
    bytes += n * (3 * 24 + 4);                         /* frame 0, the output and its scratch, the ids */
    bytes += n * (slots * (24 + 4) + hist * 24 + 4 * hist / n); /* the slots and the history */
    bytes += (double)sac__pred_bytes(info->nverts, info->ntris);                     /* the plan */
    bytes += filter * n * (4 + 4 * SAC_POSTFILTER_RING + (gop + 1) * 24 + gop * 24 + 24 + gop * 24); /* the filter */
    /* its passes' scratch per thread (and the creation's own while bound to the context's) */
    bytes += filter * (double)(threads + 1) * (double)sac__postfilter_pass_scratch((size_t)gop + 1);
    bytes += (double)sac__dec_pred_alloc_bytes(info->nverts, (unsigned)gop, threads);
    /* pass 2 on a device (whatever the context): its schedule while it is made, then one
     * frame's reference normals and a batch's task table */
    bytes += 16 * n + 24 * n + (gop + 2) * (4 * (6 + SAC_BACKEND_PRED_MORE) + 16 + 8 * (3 + SAC_BACKEND_PRED_MORE));
    bytes += 96 * n + 16 * m + 32 * t + 160 * 1024;   /* temporaries and structs */
    return bytes >= (double)SIZE_MAX ? SIZE_MAX : (size_t)bytes;
}
