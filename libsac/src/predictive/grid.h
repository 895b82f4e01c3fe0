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
    unsigned gop;            /* frames per group, 1..SAC_GOP_MAX */
    unsigned fits;           /* 1: every inter-coded frame starts with its fit byte */
    unsigned intra_shift;    /* frame 0 and I-frames on step / 2^intra_shift */
    int conn;                /* sac_pred_conn: how MESH holds the faces */
    unsigned coder;          /* the residual coder */
    unsigned more;           /* further references a frame may mix in */
    unsigned plan;           /* SAC_PRED_PLAN_* */
    unsigned filter;         /* the post-filter's passes */
} sac_pred_grid;

/* Writes g as the current format's GRID payload (40 bytes). */
void sac__pred_grid_write(sac_writer *w, const sac_pred_grid *g);

/* Reads a GRID payload of a stream of version major.minor: in major 2 it has every field (40
 * bytes); in major 1 its length says which (doc/format-1.x.md), absent fields taking what
 * that minor meant. Refuses (SAC_ERROR_CORRUPT_STREAM, naming the field) an unknown length,
 * a field out of range or one its minor does not have. */
sac_error sac__pred_grid_read(sac_reader *r, unsigned major, unsigned minor, sac_message *msg, sac_pred_grid *g);

#endif
