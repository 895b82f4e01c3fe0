/* session.h - what encoder and decoder both build from the decoded frame 0 M'_0, and the
 * per-frame work they share. Built by one function on both sides, so that the encoder's
 * closed loop and the decoder compute bit-identical frames. */
#ifndef SAC_CODEC_SESSION_H
#define SAC_CODEC_SESSION_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"
#include "paper/basis.h"
#include "codec/format.h"
#include "mesh/topology.h"
#include "solve/poisson.h"
#include "backend/backend.h"

#define SAC_NFIELDS 9

typedef struct sac_session {
    const sac_allocator *a;
    sac_header h;
    uint32_t *faces;        /* ntris x 3 */
    sac_topology *topo;
    sac_codec_basis basis;
    sac_poisson *poisson;
    double grid_min[3];     /* the position grid of anchors and I-frames: M'_0's box ... */
    double grid_step;       /* ... and one step, (largest extent) / (2^frame0_bits - 1) */
    int64_t *anchor_q;      /* ncomponents x 3: the last frame's anchors on the grid */
    /* scratch, sized once */
    double *fields;         /* 9 x ntris */
    double *desc;           /* 9 x l */
    uint32_t *qk;           /* 9 x l quantized descriptors */
    double *J;              /* ntris x 9 */
    double *anchor_pos;     /* ncomponents x 3 */
    /* the context's backend table and its state for this session: steps 3a-3c and the
     * descriptor -> field reconstruction of 3e (exp, J = U P and the solve stay on C) */
    const sac_backend *be;
    sac_backend_paper *be_state;
    /* step timers and counts (encoder stats; the decoder fills them too) */
    sac_backend_paper_stats stats;
    double t_code, t_restore, t_solve;
} sac_session;

/* h must hold nverts, ntris, nframes, mode, flags, bits, frame0_bits, bases_requested,
 * iframe_period. pos0 is M'_0. clusters/nclusters: the BASIS partition read from a
 * stream, or NULL to let the basis rule decide (encoder). Fills h->bases and
 * h->ncomponents. ctx: the context whose backend table runs the per-frame stages (NULL: the C
 * reference). */
sac_error sac__session_create(const sac_allocator *a, sac_message *msg, sac_header *h, const uint32_t *faces,
                              const double *pos0, const uint16_t *clusters, size_t nclusters,
                              sac_context *ctx, int encoder, sac_session **out);
void sac__session_destroy(sac_session *s);

/* Anchors of the given positions to the grid and back; resets the anchor predictor. */
void sac__session_reset_anchors(sac_session *s, const double *pos);

/* P-frame: encode target (M_i) against prev (M'_{i-1}); out receives M'_i. */
sac_error sac__pframe_encode(sac_session *s, sac_message *msg, uint32_t frame, const double *prev,
                             const double *target, sac_writer *w, double *out);
sac_error sac__pframe_decode(sac_session *s, sac_message *msg, uint32_t frame, const double *prev,
                             sac_reader *r, double *out);

/* I-frame: positions on the grid (lossy by at most half a step per coordinate). */
sac_error sac__iframe_encode(sac_session *s, sac_message *msg, uint32_t frame, const double *target,
                             sac_writer *w, double *out);
sac_error sac__iframe_decode(sac_session *s, sac_message *msg, uint32_t frame, sac_reader *r, double *out);

/* Monotonic seconds, for the step timers. */
double sac__now(void);

#endif
