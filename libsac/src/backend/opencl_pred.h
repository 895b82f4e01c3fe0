/* opencl_pred.h - the predictive mode's decoder, pass 2, on an OpenCL device: the OpenCL
 * table's pred_create, pred_reconstruct and pred_destroy (backend.h), kernels/predict.cl. */
#ifndef SAC_BACKEND_OPENCL_PRED_H
#define SAC_BACKEND_OPENCL_PRED_H

#include "backend/backend.h"

#ifdef SAC_HAVE_OPENCL
/* SAC_ERROR_UNSUPPORTED on a device without cl_khr_fp64 (the C path is then the decoder's). */
sac_error sac__opencl_pred_create(sac_context *ctx, sac_message *msg, const sac_backend_pred_plan *plan, sac_backend_pred **out);
/* One work-group per frame; one thread at a time per state (the device queue is locked). */
sac_error sac__opencl_pred_reconstruct(sac_backend_pred *st, sac_message *msg, size_t count, sac_backend_pred_frame *frames);
void sac__opencl_pred_destroy(sac_backend_pred *st);
#endif

#endif
