/* opencl_stages.h - OpenCL launchers of the per-frame stages: polar decomposition, rotation
 * log and exp (the stage API), the dense MHB operators and the encoder's fused frame (the
 * paper mode).
 *
 * Every launcher takes and returns the C path's layouts (doubles; 3x3 matrices row-major per
 * triangle, fields as 9 planes field-major), so it can replace the C call one for one.
 * use_double: compute in double where the device has cl_khr_fp64, else in float (results are
 * then float values widened to double). Built without OpenCL, every function returns
 * SAC_ERROR_UNSUPPORTED. Thread-safe on a shared sac_opencl (each call holds its lock). */
#ifndef SAC_BACKEND_OPENCL_STAGES_H
#define SAC_BACKEND_OPENCL_STAGES_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/error.h"
#include "backend/opencl.h"

/* As sac__polar3_batch: count row-major 3x3 J -> U, P. flipped / singular / flags (each may be
 * NULL) receive the counts of SAC_POLAR_FLIPPED / SAC_POLAR_SINGULAR and the OR of all flags.
 * a: the allocator for host staging (may be NULL). */
sac_error sac__opencl_polar(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                            size_t count, const double *J, double *U, double *P, size_t *flipped,
                            size_t *singular, unsigned *flags);

/* As sac__rotation_log_batch (count x 9 -> count x 3) and sac__rotation_exp_batch. */
sac_error sac__opencl_rotation_log(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *U, double *out_a);
sac_error sac__opencl_rotation_exp(sac_opencl *cl, const sac_allocator *a, sac_message *msg, int use_double,
                                   size_t count, const double *in_a, double *U);

/* A dense operator resident on the device, uploaded once per animation, applied per frame to
 * the nine field planes, in the layouts of spectral/projection.h (sac_projection):
 *   projection:     PmT, m x l row-major (Pm column-major): desc[f*l + k] = sum_j PmT[j*l + k] fields[f*m + j];
 *   reconstruction: Rt,  l x m row-major (R column-major):  fields[f*m + j] = sum_k Rt[k*m + j] desc[f*l + k].
 * The operator is only read during create (projection: transposed to Pm row-major on the host,
 * for the coalesced reduction kernel; reconstruction: uploaded as it is). Summation orders are
 * fixed (kernels/projection.cl), so repeated applications give the same bits on one device.
 * The reconstruction sums k = 0..l-1 in order, as sac__reconstruct does: in double, on a
 * device that honours FP_CONTRACT OFF, the two give the same bits. The projection sums over j
 * in a fixed tree (64 lanes, chunks of 2048), so it differs from sac__project's ascending sum
 * at rounding level. The object keeps its device buffers and host staging between
 * applications: one thread at a time per object (the sac_opencl itself may be shared);
 * destroy it before cl. */
typedef struct sac_opencl_dense sac_opencl_dense;

sac_error sac__opencl_projection_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                        int use_double, size_t l, size_t m, const double *PmT,
                                        sac_opencl_dense **out);
sac_error sac__opencl_reconstruction_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg,
                                            int use_double, size_t l, size_t m, const double *Rt,
                                            sac_opencl_dense **out);
/* A projection operator is applied by sac__opencl_frame_descriptors. */
/* desc (9 x l) -> fields (9 x m) with a reconstruction operator. */
sac_error sac__opencl_reconstruct(sac_opencl_dense *op, sac_message *msg, const double *desc, double *fields);
void sac__opencl_dense_destroy(sac_opencl_dense *op);

/* The encoder's steps 3a-3c of one frame on the device, with J and the fields resident there:
 * positions in (prev, target: nverts x 3), descriptors out (9 x l), through the kernels of
 * gradient.cl, fields.cl (polar != 0; for the raw-J ablation the J planes are the fields) and
 * projection.cl. Same results as sac__gradients + sac__fields_from_gradients + sac__project
 * (to the tolerances of each). project must be a projection operator for this mesh's ntris;
 * the frame computes in its precision; it is not owned. The frame object
 * keeps its buffers between frames; faces are uploaded once. flipped / singular as in
 * sac__opencl_fields_from_gradients (0 for the ablation). The degenerate-triangle count of
 * sac__gradients is not produced (the gradient kernel does not report it). */
typedef struct sac_opencl_frame sac_opencl_frame;

sac_error sac__opencl_frame_create(sac_opencl *cl, const sac_allocator *a, sac_message *msg, size_t nverts,
                                   size_t ntris, const uint32_t *faces, sac_opencl_dense *project,
                                   sac_opencl_frame **out);
sac_error sac__opencl_frame_descriptors(sac_opencl_frame *fr, sac_message *msg, const double *prev,
                                        const double *target, int polar, double *desc, size_t *flipped,
                                        size_t *singular);
void sac__opencl_frame_destroy(sac_opencl_frame *fr);

#endif
