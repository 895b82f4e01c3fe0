/* batch.h - several inter-coded frames of the predictive mode decoded at once: pass 1 (the
 * residuals, predictive.h) of each in coding order on the caller's thread, then pass 2 (the
 * positions) of the frames side by side on the context's pool, each frame once the frames
 * it is predicted from are built. The output is that of decoding them one by one. */
#ifndef SAC_PREDICTIVE_BATCH_H
#define SAC_PREDICTIVE_BATCH_H

#include <stddef.h>
#include "predictive/predictive.h"
#include "predictive/gop.h"
#include "common/pool.h"
#include "backend/backend.h"

/* the most tasks of a batch: a segment's frames and the next segment's anchor */
#define SAC_PRED_BATCH_MAX (SAC_GOP_MAX + 1)

typedef struct sac_pred_task {
    /* what the frame is predicted from: frames decoded before the batch, or the fr.pos (and
     * fr.rabs) of tasks before it in the batch */
    sac_pred_refs refs;
    sac_reader payload;   /* its residual block; pass 1 reads it to the end */
    sac_pred_frame fr;    /* its output and pass-1 arrays (the caller's memory) */
    void *models;         /* NULL, or sac__pred_models_bytes() bytes where the frame's model set
                           * is saved before its pass 1 (a frame decoded ahead, to undo it) */
    size_t built;         /* out: pass 2's vertices (sac__pred_frame_status) */
    unsigned level;       /* internal: 0 unless it is predicted from a task of the batch */
} sac_pred_task;

/* Pass 2 on a device: the table (the context's) and its state, NULL for the C path. */
typedef struct sac_pred_device {
    const sac_backend *be;
    sac_backend_pred *st;
    sac_message fallback; /* why a device that failed handed pass 2 back to the C path; empty if none did */
} sac_pred_device;

/* Opens pass 2 of p's frames on ctx's device where its table has one (dev->st NULL and
 * SAC_OK where it has none; the error, its message in msg, where the device refuses). */
sac_error sac__pred_device_open(sac_pred_device *dev, const sac_pred *p, sac_context *ctx, sac_message *msg);
void sac__pred_device_close(sac_pred_device *dev);

/* Decodes tasks t[0..count) (1 <= count <= SAC_PRED_BATCH_MAX, in coding order). Pass 1 stops after the first task
 * that fails (its residuals, its range decoder, or bytes left in its block): the tasks after
 * it are not run. Returns how many ran (both passes); the caller reads each one's status
 * with sac__pred_frame_status and sac__reader_left(&payload). normal: scratch of
 * sac__pool_threads(pool) x 3 n doubles. pool may be NULL (one thread). dev: NULL, or pass 2
 * on its device while it has a state (a device error hands it back to the C path for good,
 * keeping the message in dev->fallback: both give the same bits). */
size_t sac__pred_decode_batch(sac_pred *p, sac_pool *pool, sac_pred_device *dev, sac_pred_task *t, size_t count, size_t n,
                              double *normal);

/* The most bytes sac__pred_create (and sac__pred_scale) allocate for n vertices and m
 * triangles, its temporaries aside. */
size_t sac__pred_bytes(size_t n, size_t m);

#endif
