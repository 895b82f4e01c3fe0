/* encode.c - sac_encode in the paper mode: the paper's outline (section 3.7) end to end.
 *
 * Step 1 codes M_0 and decodes it; everything after runs on M'_0. Step 2 builds the
 * basis on M'_0. Each later frame is coded against the reconstructed previous frame
 * (closed loop) and reconstructed exactly as the decoder will (session.c, pframe.c). */
#include "paper/encode.h"

#include <math.h>
#include <string.h>

#include "backend/context.h"
#include "coding/meshcoder.h"
#include "common/alloc.h"
#include "paper/session.h"

/* One paper-mode encode's state: the session built on M'_0, the stream and frame 0's mesh
 * payload being written, the target frame and the previous and current reconstructions
 * (3 x nverts each), and the caller's reconstruction until the encode succeeds. All owned
 * here, released by sac__encode_paper. */
typedef struct paper_encode {
    sac_session *s;
    sac_writer w, mesh;
    double *target, *prev, *cur;
    float *recon;
} paper_encode;

/* Steps 1 and 2: frame 0 coded and decoded (into pe->prev), the basis built on it (pe->s),
 * then the header, MESH and BASIS sections written to pe->w, frame 0's reconstruction and
 * its progress call. Errors: the mesh coder's and the session's, SAC_ERROR_BAD_MESH for a
 * frame 0 too small for the float32 fingerprint, out of memory, SAC_ERROR_CANCELLED. */
static sac_error encode_frame0(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t nverts,
                               size_t ntris, size_t nframes, const uint32_t *faces, const float *frames,
                               int want_recon, paper_encode *pe, sac_encode_stats *st)
{
    const sac_allocator *a = ctx->alloc;
    sac_error err;
    /* step 1: M_0 -> M'_0 */
    double t = sac__now();
    for (size_t i = 0; i < 3 * nverts; i++) pe->target[i] = frames[i];
    if ((err = sac__mesh_encode(a, msg, nverts, ntris, faces, pe->target, o->frame0_bits, &pe->mesh, pe->prev)) !=
        SAC_OK)
        return err;
    st->t_frame0 = sac__now() - t;

    /* step 2: the basis on M'_0 */
    t = sac__now();
    sac_header h;
    memset(&h, 0, sizeof h);
    h.nverts = (uint32_t)nverts;
    h.ntris = (uint32_t)ntris;
    h.nframes = (uint32_t)nframes;
    h.mode = (uint8_t)o->mode;
    h.flags = (uint8_t)((o->polar ? SAC_FLAG_POLAR : 0) | (o->entropy_coding ? SAC_FLAG_ENTROPY : 0));
    h.bits = (uint8_t)o->bits;
    h.frame0_bits = (uint8_t)o->frame0_bits;
    h.bases_requested = (uint16_t)o->bases;
    h.iframe_period = o->iframe_period;
    if ((err = sac__session_create(a, msg, &h, faces, pe->prev, NULL, 0, ctx, 1, &pe->s)) != SAC_OK) return err;
    sac_session *s = pe->s;
    /* The decoder checks its basis against the stream's float32 fingerprint; eigenvalues scale
     * as 1 / size^2 and overflow float32 below a size of about 1e-18: such a stream could not
     * be decoded, so refuse the mesh here. */
    for (size_t i = 0; i < 2 * s->basis.l; i++)
        if (!isfinite(s->basis.fp[i]))
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "frame 0 is too small for the paper mode: its eigenvalues overflow "
                             "the stream's float32 basis fingerprint (scale the animation up)");
    st->t_basis = sac__now() - t;

    sac_writer *w = &pe->w;
    sac__header_write(w, &h);
    st->bytes_header = w->size;
    size_t sec = sac__section_begin(w, SAC_SECTION_MESH);
    sac__put_bytes(w, pe->mesh.data, pe->mesh.size);
    sac__section_end(w, sec);
    st->bytes_mesh = w->size - sec;
    sec = sac__section_begin(w, SAC_SECTION_BASIS);
    sac__codec_basis_write(&s->basis, w);
    sac__section_end(w, sec);
    st->bytes_basis = w->size - sec;
    /* the reconstruction goes to the caller only when the encode succeeds */
    if (want_recon && !(pe->recon = sac__alloc(a, nframes * 3 * nverts, sizeof(float))))
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for the reconstruction");
    if (pe->recon)
        for (size_t i = 0; i < 3 * nverts; i++) pe->recon[i] = (float)pe->prev[i];
    if (o->progress && o->progress(o->progress_user, 1, nframes) != 0)
        return sac__fail(msg, SAC_ERROR_CANCELLED, "sac_encode: cancelled by the progress callback at frame 0");
    return SAC_OK;
}

/* Frames 1.. as P-frames against the previous reconstruction (I-frames on the period), each
 * one's error against its input measured; with o->error_iframes a P-frame over the bound is
 * coded again as an I-frame. Needs encode_frame0; appends the sections to pe->w. Errors: the
 * frame coders', the error measure's, SAC_ERROR_CANCELLED. */
static sac_error encode_frames(sac_message *msg, const sac_encode_options *o, size_t nverts, size_t nframes,
                               const float *frames, paper_encode *pe, sac_encode_stats *st)
{
    sac_session *s = pe->s;
    sac_writer *w = &pe->w;
    sac_error err;
    for (size_t f = 1; f < nframes; f++) {
        const float *src = frames + f * 3 * nverts;
        for (size_t i = 0; i < 3 * nverts; i++) pe->target[i] = src[i];
        int iframe = o->iframe_period && f % o->iframe_period == 0;
        double kg = 0;
        size_t sec = 0;
        for (int again = 0; again < 2; again++) {
            sec = sac__section_begin(w, iframe ? SAC_SECTION_IFRAME : SAC_SECTION_PFRAME);
            err = iframe ? sac__iframe_encode(s, msg, (uint32_t)f, pe->target, w, pe->cur)
                         : sac__pframe_encode(s, msg, (uint32_t)f, pe->prev, pe->target, w, pe->cur);
            if (err != SAC_OK) return err;
            sac__section_end(w, sec);
            /* the closed loop can diverge: each frame's error against its input is measured */
            if ((err = sac_kg_error(1, nverts, pe->target, pe->cur, &kg)) != SAC_OK) {
                sac__fail(msg, err, "frame %zu: its error could not be measured", f);
                return err;
            }
            if (iframe || !o->error_iframes || !(kg > o->error_bound)) break;
            w->size = sec; /* coded again as an I-frame, which resets the loop */
            iframe = 1;
            st->iframes_added++;
        }
        if (!(kg <= st->worst_frame_error)) st->worst_frame_error = kg, st->worst_frame = f;
        if (kg > o->error_bound) st->frames_over_bound++;
        if (iframe) st->bytes_iframes += w->size - sec;
        else st->bytes_pframes += w->size - sec;
        if (pe->recon)
            for (size_t i = 0; i < 3 * nverts; i++) pe->recon[f * 3 * nverts + i] = (float)pe->cur[i];
        double *tmp = pe->prev;
        pe->prev = pe->cur;
        pe->cur = tmp;
        if (o->progress && o->progress(o->progress_user, f + 1, nframes) != 0)
            return sac__fail(msg, SAC_ERROR_CANCELLED, "sac_encode: cancelled by the progress callback at frame %zu", f);
    }
    return SAC_OK;
}

sac_error sac__encode_paper(sac_context *ctx, sac_message *msg, const sac_encode_options *o, size_t nverts,
                            size_t ntris, size_t nframes, const uint32_t *faces, const float *frames,
                            void **out_data, size_t *out_size, float *reconstruction, sac_encode_stats *st)
{
    const sac_allocator *a = ctx->alloc;
    sac_error err = SAC_OK;
    paper_encode pe;
    memset(&pe, 0, sizeof pe);
    sac__writer_init(&pe.w, a);
    sac__writer_init(&pe.mesh, a);
    pe.target = sac__alloc(a, 3 * nverts, sizeof(double));
    pe.prev = sac__alloc(a, 3 * nverts, sizeof(double));
    pe.cur = sac__alloc(a, 3 * nverts, sizeof(double));
    if (!pe.target || !pe.prev || !pe.cur) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    err = encode_frame0(ctx, msg, o, nverts, ntris, nframes, faces, frames, reconstruction != NULL, &pe, st);
    if (err == SAC_OK) err = encode_frames(msg, o, nverts, nframes, frames, &pe, st);
    if (err != SAC_OK) goto done;
    size_t sec = sac__section_begin(&pe.w, SAC_SECTION_END);
    sac__put_u32(&pe.w, (uint32_t)nframes);
    sac__section_end(&pe.w, sec);
    if ((err = sac__writer_error(&pe.w)) != SAC_OK) {
        sac__fail(msg, err, "out of memory");
        goto done;
    }
    sac_session *s = pe.s;
    st->t_gradient = s->stats.t_gradient;
    st->t_polar = s->stats.t_polar;
    st->t_project = s->stats.t_project;
    st->t_code = s->t_code;
    st->t_restore = s->t_restore;
    st->t_solve = s->t_solve;
    st->bases = s->basis.l;
    st->flipped = s->stats.flipped;
    st->degenerate = s->stats.degenerate;
    *out_data = sac__writer_release(&pe.w, out_size);
    if (pe.recon) memcpy(reconstruction, pe.recon, nframes * 3 * nverts * sizeof(float));
done:
    sac__free(a, pe.recon);
    sac__session_destroy(pe.s);
    sac__writer_free(&pe.w);
    sac__writer_free(&pe.mesh);
    sac__free(a, pe.target);
    sac__free(a, pe.prev);
    sac__free(a, pe.cur);
    return err;
}
