/* encoder.c - sac_encode: the options and input checks, the mesh orders each mode codes,
 * and the dispatch to the mode's encoder (paper/encode.c, predictive/encode.c). */
#include <math.h>
#include <string.h>

#include "backend/context.h"
#include "common/abi.h"
#include "predictive/encode.h"
#include "predictive/predictive.h"
#include "paper/encode.h"
#include "coding/mesh_traversal.h"
#include "coding/rangecoder.h"
#include "mesh/reorder.h"
#include "mesh/topology.h"
#include "common/alloc.h"

static void defaults(sac_encode_options *o)
{
    memset(o, 0, sizeof *o);
    o->struct_size = sizeof *o;
    o->mode = SAC_MODE_PREDICTIVE;
    o->fits = SAC_PRED_FITS;
    o->drift_max = SAC_AUTO;
    o->mixed_refs = 8;
    o->component_links = 1;
    o->temporal_filter = 1;
    o->vertex_steps = SAC_AUTO;
    o->decode_speed = 1;
    o->bases = 100;
    o->bits = 18;
    o->frame0_bits = 16;
    o->polar = 1;
    o->entropy_coding = 1;
    o->error_bound = 10.0;
}

void sac_encode_options_init_sized(sac_encode_options *o, size_t size)
{
    sac_encode_options d;
    defaults(&d);
    sac__struct_init(o, size, &d, sizeof d);
}

/* An option of the other mode that differs from its default: the mode would ignore it, so it
 * is an error naming it. Returns the option's name, or NULL. */
static const char *foreign_option(const sac_encode_options *o)
{
    sac_encode_options d;
    sac_encode_options_init(&d);
    if (o->mode == SAC_MODE_PREDICTIVE) {
        if (o->bases != d.bases) return "bases";
        if (o->bits != d.bits) return "bits";
        if (o->frame0_bits != d.frame0_bits) return "frame0_bits";
        if (o->polar != d.polar) return "polar";
        if (o->entropy_coding != d.entropy_coding) return "entropy_coding";
        if (o->error_bound != d.error_bound) return "error_bound";
        if (o->error_iframes != d.error_iframes) return "error_iframes";
        return NULL;
    }
    if (o->step != d.step) return "step";
    if (o->target_kg != d.target_kg) return "target_kg";
    if (o->target_sted != d.target_sted) return "target_sted";
    if (o->target_bpvf != d.target_bpvf) return "target_bpvf";
    if (o->gop != d.gop) return "gop";
    if (o->fits != d.fits) return "fits";
    if (!(o->drift_max == d.drift_max)) return "drift_max";
    if (o->mixed_refs != d.mixed_refs) return "mixed_refs";
    if (o->component_links != d.component_links) return "component_links";
    if (o->temporal_filter != d.temporal_filter) return "temporal_filter";
    if (o->vertex_steps != d.vertex_steps) return "vertex_steps";
    if (o->decode_speed != d.decode_speed) return "decode_speed";
    if (o->tuning) return "tuning";
    return NULL;
}

static sac_error check_input(sac_context *ctx, const sac_encode_options *o, size_t nverts, size_t ntris,
                             size_t nframes, const uint32_t *faces, const float *frames)
{
    if (!faces || !frames) return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: faces or frames is NULL");
    if (nverts < 3 || ntris < 1 || nframes < 1)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT,
                             "sac_encode: need at least 3 vertices, 1 triangle and 1 frame (got %zu, %zu, %zu)", nverts,
                             ntris, nframes);
    if (nverts > UINT32_MAX / 4 || ntris > UINT32_MAX / 4 || nframes > UINT32_MAX / 4)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: counts too large for bitstream v1");
    if (o->mode != SAC_MODE_PAPER && o->mode != SAC_MODE_PREDICTIVE)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "unknown mode %d", (int)o->mode);
    const char *foreign = foreign_option(o);
    if (foreign)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: %s is a %s-mode option, and this encode is in the %s mode",
                             foreign, o->mode == SAC_MODE_PAPER ? "predictive" : "paper",
                             o->mode == SAC_MODE_PAPER ? "paper" : "predictive");
    const int paper = o->mode == SAC_MODE_PAPER;
    if (paper && (o->bases < 1 || o->bases > 4096 || o->bases >= nverts))
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "bases = %u: must be in 1..min(4096, nverts - 1 = %zu)",
                             o->bases, nverts - 1);
    if (paper && (o->bits < 1 || o->bits > 24)) return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "bits = %u: must be in 1..24", o->bits);
    if (paper && (o->frame0_bits < 1 || o->frame0_bits > 30))
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "frame0_bits = %u: must be in 1..30", o->frame0_bits);
    if (paper && (!(o->error_bound > 0) || !isfinite(o->error_bound)))
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "error_bound = %g: must be finite and > 0", o->error_bound);
    if (paper && o->error_iframes != 0 && o->error_iframes != 1)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "error_iframes = %d: must be 0 or 1", o->error_iframes);
    sac_message msg;
    sac_error err = sac__mesh_check_faces(&msg, nverts, ntris, faces);
    if (err != SAC_OK) return sac__ctx_take(ctx, err, &msg);
    for (size_t f = 0; f < nframes; f++)
        for (size_t i = 0; i < 3 * nverts; i++)
            if (!isfinite(frames[f * 3 * nverts + i]))
                return sac__ctx_fail(ctx, SAC_ERROR_BAD_MESH, "frame %zu, vertex %zu has a non-finite coordinate", f, i / 3);
    return SAC_OK;
}

static sac_error encode_checked(sac_context *ctx, const sac_encode_options *opt, size_t nverts, size_t ntris,
                                size_t nframes, const uint32_t *faces, const float *frames, const uint32_t *newid,
                                const uint32_t *trav, void **out_data, size_t *out_size, float *reconstruction,
                                sac_encode_stats *stats);

/* The order in which the predictive mode's traversal coder (coding/mesh_traversal.c) rebuilds
 * the mesh: it codes once into scratch, for the order alone. */
static sac_error traversal_coder_order(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                       const uint32_t *faces, uint32_t *faces_out, uint32_t *newid)
{
    sac_writer w;
    sac__writer_init(&w, a);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, &w);
    sac_error err = sac__traversal_encode(a, msg, &e, nverts, ntris, faces, faces_out, newid);
    sac__rc_enc_finish(&e);
    sac__writer_free(&w);
    return err;
}

/* Reorder 0, predictive mode: whether the triangle list coder (connectivity 0) keeps the
 * input's orders in fewer bytes than the traversal coder with the vertex numbering and the
 * face order (connectivity 3). Everything else in the stream is the same either way, so the
 * smaller connectivity is the smaller stream; the list wins where the vertex numbering
 * follows the face order. */
static sac_error keep_triangle_list(const sac_allocator *a, sac_message *msg, const sac_encode_options *o, size_t nverts,
                                    size_t ntris, const uint32_t *faces, const uint32_t *faces2, const uint32_t *newid, int *keep)
{
    *keep = 1;
    if (o->tuning && !o->tuning->keep_orders_traversal) return SAC_OK;
    uint32_t *ids = sac__alloc(a, nverts, sizeof *ids);
    if (!ids) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "sac_encode: out of memory");
    for (size_t j = 0; j < nverts; j++) ids[newid[j]] = (uint32_t)j;
    size_t list = 0, order = 0;
    sac_error err = sac__pred_conn_bytes(a, msg, nverts, ntris, faces, SAC_PRED_CONN_LIST, NULL, NULL, &list);
    if (err == SAC_OK)
        err = sac__pred_conn_bytes(a, msg, nverts, ntris, faces, SAC_PRED_CONN_TRAVERSAL_ORDER, ids, faces2, &order);
    sac__free(a, ids);
    if (err == SAC_OK) *keep = list <= order;
    return err;
}

sac_error sac_encode(sac_context *ctx, const sac_encode_options *options, size_t nverts, size_t ntris, size_t nframes,
                     const uint32_t *faces, const float *frames, void **out_data, size_t *out_size, float *reconstruction,
                     sac_encode_stats *stats)
{
    if (!ctx) return SAC_ERROR_INVALID_ARGUMENT;
    if (!out_data || !out_size) return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: out_data or out_size is NULL");
    *out_data = NULL;
    *out_size = 0;
    sac_encode_options o;
    sac_encode_options_init(&o);
    if (options) {
        if (options->struct_size < sizeof(size_t) || options->struct_size > sizeof o)
            return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT,
                                 "sac_encode: options.struct_size %zu is not set (sac_encode_options_init) or is from a newer "
                                 "sac.h than this library (%zu)", options->struct_size, sizeof o);
        memcpy(&o, options, options->struct_size);
    }
    if (stats && (stats->struct_size < sizeof(size_t) || stats->struct_size > sizeof *stats))
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: stats.struct_size is not set");
    sac_error err = check_input(ctx, &o, nverts, ntris, nframes, faces, frames);
    if (err != SAC_OK) return err;
    if (o.reorder < 0 || o.reorder > 2)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: reorder %d is not 0, 1 or 2", o.reorder);
    if (o.reorder == 2 && o.mode != SAC_MODE_PREDICTIVE)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "sac_encode: reorder 2 (the vertex order kept) is the predictive mode's");
    if (!o.reorder && o.mode != SAC_MODE_PREDICTIVE)
        return encode_checked(ctx, &o, nverts, ntris, nframes, faces, frames, NULL, NULL, out_data, out_size,
                              reconstruction, stats);
    /* the mesh in its traversal order (the predictive mode's traversal coder's, the paper
     * mode's mesh/reorder.c), the caller's arrays left as they are */
    const sac_allocator *a = ctx->alloc;
    uint32_t *faces2 = sac__alloc(a, 3 * ntris, sizeof *faces2), *newid = sac__alloc(a, nverts, sizeof *newid);
    float *frames2 = NULL;
    sac_message msg;
    msg.text[0] = 0;
    if (!faces2 || !newid) err = sac__fail(&msg, SAC_ERROR_OUT_OF_MEMORY, "sac_encode: out of memory for the reordered copy");
    else if (o.mode == SAC_MODE_PREDICTIVE) err = traversal_coder_order(a, &msg, nverts, ntris, faces, faces2, newid);
    else err = sac__mesh_traversal_order(a, &msg, nverts, ntris, faces, faces2, newid);
    if (err == SAC_OK && !o.reorder) {
        /* the predictive mode keeping both orders: the triangle list, or the
         * traversal's faces, the numbering and the face order, whichever is smaller; the
         * stream is otherwise the same */
        int keep_list = 1;
        err = keep_triangle_list(a, &msg, &o, nverts, ntris, faces, faces2, newid, &keep_list);
        if (err == SAC_OK)
            err = encode_checked(ctx, &o, nverts, ntris, nframes, faces, frames, keep_list ? NULL : newid,
                                 keep_list ? NULL : faces2, out_data, out_size, reconstruction, stats);
        else
            sac__ctx_take(ctx, err, &msg);
        sac__free(a, faces2);
        sac__free(a, newid);
        return err;
    }
    if (err == SAC_OK) {
        frames2 = nframes <= SIZE_MAX / (3 * nverts * sizeof(float)) ? sac__alloc(a, nframes * 3 * nverts, sizeof(float)) : NULL;
        if (!frames2) err = sac__fail(&msg, SAC_ERROR_OUT_OF_MEMORY, "sac_encode: out of memory for the reordered copy");
    }
    if (err == SAC_OK) {
        for (size_t f = 0; f < nframes; f++)
            for (size_t i = 0; i < nverts; i++)
                for (int k = 0; k < 3; k++)
                    frames2[(f * nverts + newid[i]) * 3 + (size_t)k] = frames[(f * nverts + i) * 3 + (size_t)k];
        /* reorder 2: the stream carries the numbering, and reconstruction comes in the input's order */
        err = encode_checked(ctx, &o, nverts, ntris, nframes, faces2, frames2, o.reorder == 2 ? newid : NULL, NULL,
                             out_data, out_size, reconstruction, stats);
        if (err == SAC_OK && o.vertex_map) {
            if (o.reorder == 2)
                for (size_t i = 0; i < nverts; i++) o.vertex_map[i] = (uint32_t)i;
            else
                memcpy(o.vertex_map, newid, nverts * sizeof *newid);
        }
    } else {
        sac__ctx_take(ctx, err, &msg);
    }
    sac__free(a, faces2);
    sac__free(a, newid);
    sac__free(a, frames2);
    return err;
}

/* sac_encode after its checks, on the faces and frames as they will be coded: the dispatch to
 * the mode's encoder, whose stats reach the caller only when the encode succeeds. newid and
 * trav are the predictive mode's (sac__encode_predictive); the paper mode gets NULLs. */
static sac_error encode_checked(sac_context *ctx, const sac_encode_options *opt, size_t nverts, size_t ntris,
                                size_t nframes, const uint32_t *faces, const float *frames, const uint32_t *newid,
                                const uint32_t *trav, void **out_data, size_t *out_size, float *reconstruction,
                                sac_encode_stats *stats)
{
    sac_encode_options o = *opt;
    sac_error err;
    sac_message msg;
    msg.text[0] = 0;
    sac_encode_stats st;
    memset(&st, 0, sizeof st);
    if (o.mode == SAC_MODE_PREDICTIVE)
        err = sac__encode_predictive(ctx, &msg, &o, nverts, ntris, nframes, faces, frames, newid, trav, out_data,
                                     out_size, reconstruction, &st);
    else
        err = sac__encode_paper(ctx, &msg, &o, nverts, ntris, nframes, faces, frames, out_data, out_size,
                                reconstruction, &st);
    if (err == SAC_OK && stats) {
        size_t keep = stats->struct_size;
        memcpy(stats, &st, keep);
        stats->struct_size = keep;
    }
    return sac__ctx_take(ctx, err, &msg);
}
