/* encode_pass.h - the predictive encoder's parts (encoder only): one pass at a fixed grid
 * step (encode_pass.c) and the rate control's search over passes (rate_control.c), which
 * sac__encode_predictive (encode.c) composes. */
#ifndef SAC_PREDICTIVE_ENCODE_PASS_H
#define SAC_PREDICTIVE_ENCODE_PASS_H

#include <stddef.h>
#include <stdint.h>

#include "sac.h"
#include "common/error.h"

/* The step, in mean edge lengths, of an encode without a target (and where a search starts). */
#define SAC_PRED_DEFAULT_STEP 0.02

/* A pass's stream (data: the pass's allocation, size bytes), its errors (measured by the rate
 * control) and its sections' sizes. */
typedef struct pass_result {
    uint8_t *data;
    size_t size;
    double kg, sted;
    size_t bytes_header, bytes_grid, bytes_mesh, bytes_pframes, bytes_iframes;
} pass_result;

/* What every pass of one encode shares: the context (its pool runs the passes' frames; ctx
 * NULL, pool NULL: one thread), the options and constants, the input as it is coded
 * (frames: t x n x 3 doubles; ids, trav: as for sac__encode_predictive, or NULL), and the
 * scratch: recon (t x n x 3) receives a pass's decoded frames, fits (t) each inter-coded
 * frame's fit choice; t_frame0 and t_code add up the passes' times. */
typedef struct pass_job {
    sac_context *ctx;
    struct sac_pool *pool;
    const sac_allocator *a;
    sac_message *msg;
    const sac_encode_options *o;
    const sac_tuning *tu;
    size_t n, m, t, ncomp;
    const uint32_t *faces, *ids, *trav;
    const double *frames;
    double unit, *recon;
    uint8_t *fits;
    double t_frame0, t_code;
    unsigned passes;              /* passes run, for sac_encode_stats.rate_iterations */
    double chosen_step;           /* the rate control's: whose fit choices later passes reuse */
    unsigned chosen_gop;
    int fits_chosen;              /* whether a pass has chosen the fits in j->fits */
} pass_job;

/* The group size of a pass at step s (mean edge lengths): o->gop, or the encoder's choice. */
unsigned sac__pass_gop(const sac_encode_options *o, double s);

/* How a pass picks each frame's fit (encode_frames.c): 0, the one recorded in j->fits; ALL,
 * the smallest of every candidate; NEAR, the smallest of those near the recorded one (for a
 * pass after one that chose: fewer of the costly mixing candidates). */
#define SAC_CHOOSE_ALL 1
#define SAC_CHOOSE_NEAR 2

/* One encode at absolute step with o overriding j->o's drift cap and vertex steps (o: j->o or
 * a variant of it), the fits chosen in this pass as choose says, recorded in j->fits.
 * SAC_ERROR_CANCELLED when the progress callback asks to stop. */
sac_error sac__encode_pass(pass_job *j, const sac_encode_options *o, double step, unsigned gop, int choose,
                           pass_result *res);

/* The rate control (rate_control.c): searches the step that meets o's targets (o: j->o or a
 * variant), keeping the best pass in best (best->data NULL if none met the target),
 * best_recon its reconstruction, *best_s its step. */
sac_error sac__rate_search(pass_job *j, const sac_encode_options *o, int warm, double *best_recon, pass_result *best,
                           double *best_s);
/* What a further search varies besides the step: the drift cap and the vertex steps. */
typedef struct rate_alt {
    double cap;
    int vertex_steps;
} rate_alt;
/* The search again with alt, from the step of best: the better pass ends in best, best_s,
 * best_alt and *best_recon (swapped with scratch, not copied). */
sac_error sac__rate_search_alt(pass_job *j, rate_alt alt, double **best_recon, pass_result *best, double *best_s,
                               rate_alt *best_alt);
/* Where a search without a guess (o->step 0) starts, in mean edge lengths: a typical step at
 * STED 0.02 and KG 0.5 % (0.04), scaled by the tightest error target against those (the errors
 * grow about like the step), so that the first pass's fit choices serve the search; for a rate
 * target SAC_PRED_DEFAULT_STEP. */
double sac__rate_first_step(const sac_encode_options *o);
/* 1 if KG binds in r (its share of its target is the larger of the two error targets). */
int sac__rate_kg_binds(const sac_encode_options *o, const pass_result *r);

#endif
