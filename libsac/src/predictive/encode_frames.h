/* encode_frames.h - one pass of the predictive encoder (encoder only): its state, shared by
 * encode_pass.c (the header, GRID, frame 0, the set-up) and encode_frames.c (every frame
 * after frame 0, in coding order, on the context's pool). */
#ifndef SAC_PREDICTIVE_ENCODE_FRAMES_H
#define SAC_PREDICTIVE_ENCODE_FRAMES_H

#include "predictive/encode_pass.h"
#include "predictive/gop.h"
#include "predictive/grid.h"
#include "predictive/postfilter.h"
#include "predictive/predictive.h"

/* One pass's state: the job, the options of this pass, the stream being written (w), the
 * predictor and post-filter, the frame plan (plan, plan_pos as from sac__gop_plan), every
 * frame's residual sizes (rabs, t x n: the contexts), how the pass chooses its fits, and
 * the post-filter's filtered anchors and one segment's frames. All of it is encode_pass.c's
 * (pass_setup, pass_free). */
typedef struct pass_state {
    pass_job *j;
    const sac_encode_options *o;
    sac_writer w;
    sac_pred_grid g;
    double intra_step;
    int choose; /* 0, SAC_CHOOSE_ALL or SAC_CHOOSE_NEAR (encode_pass.h) */
    sac_pred *p;
    sac_postfilter *pf;
    sac_gop_entry *plan;
    uint32_t *plan_pos, *rabs;
    double *alt; /* n x 3: a random-access frame coded from frame 0 */
    double *fanchor, *fseg;
    size_t anchors_done;
} pass_state;

/* Every frame after frame 0 (decoded in j->recon) in coding order, into ps->w, each
 * segment's FILTER section after its last frame, then the filtered anchors into j->recon;
 * the sections' sizes added to res. Inter-coded frames are predicted and quantized (phase 1,
 * encode_frame.h) several at once on j->pool, a frame's candidate fits side by side, and
 * range-coded (phase 2, choosing the smallest candidate) on the caller's thread in coding
 * order: the stream and j->recon are the same for every pool size. Allocates its own
 * scratch through j->a on the caller's thread only. Errors: a frame's (into j->msg), the
 * progress callback's SAC_ERROR_CANCELLED, SAC_ERROR_OUT_OF_MEMORY. */
sac_error sac__pass_frames(pass_state *ps, pass_result *res);

/* A frame's candidate of size bytes against the others (the smallest cost is coded): 100 per
 * byte, SAC_PRED_MIX_HANDICAP more where it mixes in further references. Those decode far
 * slower (a fit per further reference for every vertex), so the mix is only taken where it
 * saves more than that share of the frame's bytes; the rate hardly moves (bench/README.md,
 * "Fewer passes"). */
#define SAC_PRED_MIX_HANDICAP 3
uint64_t sac__candidate_cost(size_t size, int mixes);

/* The candidate fit bytes (a fit k below choices of each family in the mask families of
 * predictive/speed.h: k for SAC_FAMILY_ROTATION, SAC_PRED_FIT_IDENTITY + k for
 * SAC_FAMILY_IDENTITY; SAC_PRED_FIT_MIX where it mixes in the nmore further references) of a
 * frame that chooses its fits, given its recorded byte: for SAC_CHOOSE_ALL the rotation's fits
 * mixing (where nmore and that family is in the mask), then every fit without the mix, the
 * rotation's family before the identity's (the identity's mixes are left to NEAR, which
 * reaches them: a first pass with them costs the encode more than they save); for
 * SAC_CHOOSE_NEAR the recorded byte, it with the mix toggled (where nmore), its two
 * neighbouring fits in its family and (both families) its fit in the other family (the best
 * fit moves little with the step or the cap, and the mixing candidates are the costly ones),
 * or ALL's where the recorded fit is none of these or its family is not in the mask.
 * Returns how many were written to out (at least one where families is not 0). */
#define SAC_FIT_CANDIDATES_MAX (4 * SAC_PRED_FITS)
unsigned sac__fit_candidates(int choose, unsigned choices, unsigned families, unsigned nmore, uint8_t recorded,
                             uint8_t out[SAC_FIT_CANDIDATES_MAX]);

#endif
