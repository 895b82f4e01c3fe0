/* postfilter.h - the temporal post-filter (doc/format.md, "FILTER"): after a
 * segment (anchor a, exclusive, to anchor b) is decoded, each of its frames is pulled toward
 * an estimate made from the segment's other decoded frames, each carried onto it by the local
 * fit of the vertex's 1-ring. The residual coder leaves white, frame-to-frame independent
 * noise of the order of a step; a shape that moves smoothly does not change that way, so the
 * estimate from nearby frames holds less of it. The encoder, which knows the input, writes
 * how far each frame is pulled (kappa / 16, per frame: the least-squares choice). The filter
 * is out of the loop: predictions use the unfiltered frames, and only the output is filtered,
 * so the prediction's arithmetic is untouched. Its own arithmetic is part of the
 * format: the operation order here is fixed. */
#ifndef SAC_CODEC_POSTFILTER_H
#define SAC_CODEC_POSTFILTER_H

#include <stddef.h>
#include <stdint.h>
#include "backend/backend.h"
#include "common/alloc.h"
#include "common/error.h"

#define SAC_POSTFILTER_RING 16     /* a vertex's 1-ring: its first 16 neighbours, ascending */
#define SAC_POSTFILTER_WINDOW 6    /* frames f-1, f+1, f-2, f+2, f-4, f+4, those in [a, b] */
#define SAC_POSTFILTER_ONE 16      /* kappa's denominator: a FILTER byte is 0..16 */
#define SAC_POSTFILTER_RIDGE 0.3   /* the fit's pull toward carrying the normal (postfilter.c) */

typedef struct sac_postfilter sac_postfilter;

#define SAC_POSTFILTER_PASSES 2     /* what the encoder writes (GRID's filter byte) */
#define SAC_POSTFILTER_PASSES_MAX 3 /* what a decoder accepts */

/* The filter's mesh: each vertex's 1-ring from faces (m x 3, indices < n, checked; they must
 * outlive pf); its scratch holds segments of up to gop frames. */
sac_error sac__postfilter_create(const sac_allocator *a, sac_message *msg, size_t n, size_t m, const uint32_t *faces,
                                 unsigned gop, sac_postfilter **out);
void sac__postfilter_destroy(sac_postfilter *pf);

/* Runs the estimates on ctx's backend table (backend.h) from now on, with its threads; until
 * then pf runs the C reference inline. Every table gives the same bits. On failure (the
 * device's state could not be made: its error) pf is unchanged. ctx must outlive pf. */
sac_error sac__postfilter_bind(sac_postfilter *pf, sac_context *ctx, sac_message *msg);
/* The same with the table be (the C one, or ctx's own) on ctx's threads and allocator: the
 * encoder's estimates, many small ones per pass, run fastest on the C table and the pool
 * whatever ctx's table is. */
sac_error sac__postfilter_bind_table(sac_postfilter *pf, sac_context *ctx, const sac_backend *be, sac_message *msg);
/* The name of the table pf's estimates run on now (sac_backend.name: "cpu", "opencl"). */
const char *sac__postfilter_table_name(const sac_postfilter *pf);
/* Why the bound table's estimate failed and pf went back to the C reference (which computes
 * the same bits); "" if it never did. */
const char *sac__postfilter_fallback(const sac_postfilter *pf);

/* The C reference of one estimate, for vertices v0 <= v < v1 (each independent of the others):
 * frame cur (normals ncur) from the k frames refs (normals nrefs), all n x 3; est[3v + r] =
 * the mean over the refs whose fit exists of v carried by v's 1-ring fit; cur_v where none
 * does, or where the mean is not finite. The order of its operations is part of the format
 * (kernels/postfilter.cl repeats it). */
void sac__postfilter_estimate_range(const sac_backend_filter_mesh *mesh, size_t v0, size_t v1, const double *cur,
                                    const double *ncur, const double *const *refs, const double *const *nrefs,
                                    size_t k, double *est);

/* The C reference's decoder pass (backend.h) for vertices v0 <= v < v1: each vertex's fits
 * from every frame of the segment computed once for all the targets whose window holds it,
 * which gives exactly sac__postfilter_estimate_range's estimates, blended as the segment's
 * apply does. scratch: sac__postfilter_pass_scratch(mesh->frames) bytes of the caller's,
 * aligned for a double; pass->len < mesh->frames. */
void sac__postfilter_pass_range(const sac_backend_filter_mesh *mesh, size_t v0, size_t v1,
                                const sac_backend_filter_pass *pass, void *scratch);
/* The bytes of scratch one sac__postfilter_pass_range call at a time needs, for segments of up
 * to frames frames (the mesh's frames). */
size_t sac__postfilter_pass_scratch(size_t frames);
#if SAC_POSTFILTER_WINDOW != 6
#error "sac_backend_filter_pass holds windows of 6"
#endif

/* Segment (a, b] (b - a <= gop), passes times over: in[i] (i = 0 .. b - a) frame a + i as
 * decoded; out[i - 1] (i = 1 .. b - a) receives frame a + i's output. Each pass filters every
 * frame of the segment by one strength each, kappa[p (b - a) + i - 1], its estimate made from
 * the last pass's output of the frames in its window (frame a: as decoded; the first pass:
 * all as decoded). Decoder: kappa given (each <= SAC_POSTFILTER_ONE). Encoder: target != NULL
 * (target[i - 1] the input frame a + i): each strength chosen (least squares, rounded) and
 * written into kappa. b_intra: frame b is coded on its own and stays as decoded (strength 0). */
void sac__postfilter_segment(sac_postfilter *pf, size_t a, size_t b, int b_intra, unsigned passes,
                             const double *const *in, const double *const *target, uint8_t *kappa, double *const *out);

#endif
