/* grid.h - the predictive mode's GRID section (doc/format.md, "GRID"): the position grid and
 * the stream's coding choices, read and written here only. */
#ifndef SAC_PREDICTIVE_GRID_H
#define SAC_PREDICTIVE_GRID_H

#include <stddef.h>
#include <stdint.h>
#include "common/bytes.h"
#include "common/error.h"

typedef struct sac_pred_grid {
    double origin[3], step;  /* the inter-coded frames' grid (absolute units) */
    unsigned gop;            /* frames per group, 1..SAC_GOP_MAX (format 1.0: 1) */
    unsigned fits;           /* 1: every inter-coded frame starts with its fit byte (format 1.2) */
    unsigned intra_shift;    /* frame 0 and I-frames on step / 2^intra_shift (format 1.3) */
    int conn;                /* sac_pred_conn: how MESH holds the faces (format 1.3) */
    unsigned coder;          /* the residual coder (format 1.4) */
    unsigned more;           /* further references a frame may mix in (format 1.6) */
    unsigned plan;           /* SAC_PRED_PLAN_* (format 1.7) */
    unsigned filter;         /* the post-filter's passes (format 1.8) */
} sac_pred_grid;

/* Writes g as the current format's GRID payload (40 bytes). */
void sac__pred_grid_write(sac_writer *w, const sac_pred_grid *g);

/* Reads a GRID payload of a format major.minor stream: in 2.x it has every field (40 bytes);
 * in 1.x its length says which (32 bytes: format 1.0; each later minor appends, see the
 * source), absent fields taking what their format meant. Refuses (SAC_ERROR_CORRUPT_STREAM, naming the field) an unknown length,
 * a field out of range or one its minor does not have. */
sac_error sac__pred_grid_read(sac_reader *r, unsigned major, unsigned minor, sac_message *msg, sac_pred_grid *g);

#endif
