/* encode_frame.h - the encoder's side of an inter-coded frame in two phases (encode_frame.c;
 * encoder only). Phase 1 predicts and quantizes every vertex (nearly all of a frame's time);
 * it reads the plan and writes only the frame arrays of the predictor it is given, so that
 * copies of one predictor with frame arrays of their own ("views") may run at once. Phase 2
 * range-codes phase 1's residuals with the predictor's models, which carry from frame to
 * frame: it runs in coding order. The two give the bits and positions of the one pass
 * sac__pred_inter_encode (predictive.h), which is built on them. */
#ifndef SAC_PREDICTIVE_ENCODE_FRAME_H
#define SAC_PREDICTIVE_ENCODE_FRAME_H

#include "predictive/state.h"

/* Phase 1 of target predicted from refs, the dead zone scaled by dz_scale: view->cur receives
 * the decoded frame, view->rabs and view->qs its residual sizes, view->normal the reference's
 * normals (each the caller's n x 3 or n array), q (3 n, by order position) the residuals;
 * view's models may be reset (refs->fresh). Nothing else is written: view may be a struct
 * copy of the predictor with its own frame arrays. Errors (into msg): SAC_ERROR_NUMERICAL
 * where a prediction leaves the position grid, SAC_ERROR_CORRUPT_STREAM where a position is
 * not finite; the arrays are then partly written. */
sac_error sac__pred_inter_quantize(sac_pred *view, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                   double dz_scale, int64_t *q);

/* Phase 2: the residual block of the frame whose phase 1 gave q, rabs (n) and qs (3 n), coded
 * into w with p's models for refs' frame kind (started afresh where refs says so), which it
 * updates. SAC_ERROR_OUT_OF_MEMORY (into msg) where w failed. */
sac_error sac__pred_inter_code(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const uint32_t *rabs,
                               const int8_t *qs, const int64_t *q, sac_writer *w);

#endif
