/* postfilter.h - format 1.8's temporal post-filter (doc/format.md, "FILTER"): after a
 * segment (anchor a, exclusive, to anchor b) is decoded, each of its frames is pulled toward
 * an estimate made from the segment's other decoded frames, each carried onto it by the local
 * fit of the vertex's 1-ring. The residual coder leaves white, frame-to-frame independent
 * noise of the order of a step; a shape that moves smoothly does not change that way, so the
 * estimate from nearby frames holds less of it. The encoder, which knows the input, writes
 * how far each frame is pulled (kappa / 16, per frame: the least-squares choice). The filter
 * is out of the loop: predictions use the unfiltered frames, and only the output is filtered,
 * so the arithmetic of formats 1.0 to 1.7 is untouched. Its own arithmetic is part of the
 * format: the operation order here is fixed. */
#ifndef SAC_CODEC_POSTFILTER_H
#define SAC_CODEC_POSTFILTER_H

#include <stddef.h>
#include <stdint.h>
#include "common/alloc.h"
#include "common/error.h"

#define SAC_POSTFILTER_RING 16     /* a vertex's 1-ring: its first 16 neighbours, ascending */
#define SAC_POSTFILTER_WINDOW 6    /* frames f-1, f+1, f-2, f+2, f-4, f+4, those in [a, b] */
#define SAC_POSTFILTER_ONE 16      /* kappa's denominator: a FILTER byte is 0..16 */
#define SAC_POSTFILTER_RIDGE 0.3   /* the fit's pull toward carrying the normal (postfilter.c) */

typedef struct sac_postfilter sac_postfilter;

#define SAC_POSTFILTER_PASSES 2     /* what the encoder writes (GRID's filter byte) */
#define SAC_POSTFILTER_PASSES_MAX 3 /* what a decoder accepts */

/* The filter's mesh: each vertex's 1-ring from faces (m x 3, indices < n, checked); its
 * scratch holds segments of up to gop frames. */
sac_error sac__postfilter_create(const sac_allocator *a, sac_message *msg, size_t n, size_t m, const uint32_t *faces,
                                 unsigned gop, sac_postfilter **out);
void sac__postfilter_destroy(sac_postfilter *pf);

/* The frames frame f (a < f <= b) is estimated from: f + o for o = -1, 1, -2, 2, -4, 4 in that
 * order, those in [a, b]. Returns how many (at most SAC_POSTFILTER_WINDOW). */
size_t sac__postfilter_window(size_t a, size_t b, size_t f, size_t out[SAC_POSTFILTER_WINDOW]);

/* est (n x 3): frame cur estimated from the k (<= SAC_POSTFILTER_WINDOW) frames refs (each
 * n x 3): per vertex v, the mean over the refs whose fit exists of v carried by the affine fit
 * of its 1-ring from ref to cur (postfilter.c, ring_fit); cur_v where none does. pf's scratch
 * holds the frames' normals: one call at a time per pf. */
void sac__postfilter_estimate(sac_postfilter *pf, const double *cur, const double *const *refs, size_t k, double *est);

/* Segment (a, b] (b - a <= gop), passes times over: in[i] (i = 0 .. b - a) frame a + i as
 * decoded; out[i - 1] (i = 1 .. b - a) receives frame a + i's output. Each pass filters every
 * frame of the segment by one strength each, kappa[p (b - a) + i - 1], its estimate made from
 * the last pass's output of the frames in its window (frame a: as decoded; the first pass:
 * all as decoded). Decoder: kappa given (each <= SAC_POSTFILTER_ONE). Encoder: target != NULL
 * (target[i - 1] the input frame a + i): each strength chosen (sac__postfilter_kappa) and
 * written into kappa. b_intra: frame b is coded on its own and stays as decoded (strength 0). */
void sac__postfilter_segment(sac_postfilter *pf, size_t a, size_t b, int b_intra, unsigned passes,
                             const double *const *in, const double *const *target, uint8_t *kappa, double *const *out);

/* Encoder: the kappa in 0..SAC_POSTFILTER_ONE that brings cur + kappa/16 (est - cur) nearest
 * target in the least-squares sense (the continuous optimum, rounded and clamped). */
unsigned sac__postfilter_kappa(size_t n, const double *cur, const double *est, const double *target);

/* out = cur + kappa / 16 (est - cur), per coordinate (out may be cur or est). */
void sac__postfilter_apply(size_t n, const double *cur, const double *est, unsigned kappa, double *out);

#endif
