/* grid.c - the GRID section (grid.h). */
#include "predictive/grid.h"

#include <math.h>
#include <string.h>

#include "coding/intra.h"
#include "predictive/gop.h"
#include "predictive/postfilter.h"
#include "predictive/predictive.h"

void sac__pred_grid_write(sac_writer *w, const sac_pred_grid *g)
{
    for (int k = 0; k < 3; k++) sac__put_f64(w, g->origin[k]);
    sac__put_f64(w, g->step);
    sac__put_u8(w, (uint8_t)g->gop);
    sac__put_u8(w, (uint8_t)g->fits);
    sac__put_u8(w, (uint8_t)g->intra_shift);
    sac__put_u8(w, (uint8_t)g->conn);
    sac__put_u8(w, (uint8_t)g->coder);
    sac__put_u8(w, (uint8_t)g->more);
    sac__put_u8(w, (uint8_t)g->plan);
    sac__put_u8(w, (uint8_t)g->filter);
}

/* A major-1 GRID payload is 32 to 40 bytes but never 35, each later minor appending fields
 * (doc/format-1.x.md); the minors that may have each length are checked below. */
static int length_ok(size_t len) { return len >= 32 && len <= 40 && len != 35; }

sac_error sac__pred_grid_read(sac_reader *r, unsigned major, unsigned minor, sac_message *msg, sac_pred_grid *g)
{
    memset(g, 0, sizeof *g);
    const size_t len = sac__reader_left(r);
    if (!length_ok(len) || (major >= 2 && len != 40))
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section has the wrong length (%zu bytes%s)", len,
                         major >= 2 ? "; 40 in format 2" : "");
    if (major >= 2) minor = 100; /* every field is there (the checks below are major 1's) */
    static const struct { size_t len; unsigned minor; } since[] = {{38, 6}, {39, 7}, {40, 8}};
    for (size_t i = 0; i < sizeof since / sizeof since[0]; i++)
        if (len >= since[i].len && minor < since[i].minor)
            return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "a %zu-byte GRID section in a format 1.%u stream (%zu bytes from 1.%u on)",
                             len, minor, since[i].len, since[i].minor);
    for (int k = 0; k < 3; k++) g->origin[k] = sac__get_f64(r);
    g->step = sac__get_f64(r);
    g->gop = len >= 33 ? sac__get_u8(r) : 1; /* no gop byte: P-frames only */
    g->fits = len >= 34 ? sac__get_u8(r) : 0;
    g->intra_shift = len >= 36 ? sac__get_u8(r) : 0;
    g->conn = len >= 36 ? sac__get_u8(r) : SAC_PRED_CONN_LIST;
    g->coder = len >= 37 ? sac__get_u8(r) : 0;
    g->more = len >= 38 ? sac__get_u8(r) : 0;
    g->plan = len >= 39 ? sac__get_u8(r) : 0;
    g->filter = len >= 40 ? sac__get_u8(r) : 0;
    if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section has the wrong length");
    if (g->filter > SAC_POSTFILTER_PASSES_MAX)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's filter byte is %u (0..%d)", g->filter,
                         SAC_POSTFILTER_PASSES_MAX);
    if ((g->plan & SAC_PRED_PLAN_VSTEP) && minor < 9)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM,
                         "the GRID section's plan byte 0x%02x asks for vertex steps (0x10) in a format 1.%u stream (from 1.9 on)",
                         g->plan, minor);
    if (g->plan & ~(unsigned)SAC_PRED_PLAN_ALL)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's plan byte 0x%02x sets reserved bits (0x%02x)", g->plan,
                         g->plan & ~(unsigned)SAC_PRED_PLAN_ALL);
    if (g->more > SAC_PRED_MORE_MAX)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's further references are %u (0..%d)", g->more,
                         SAC_PRED_MORE_MAX);
    if (g->fits > 1) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's fits byte is %u (0 or 1)", g->fits);
    if (g->intra_shift > SAC_PRED_INTRA_SHIFT_MAX)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's intra shift is %u (0..%d)", g->intra_shift,
                         SAC_PRED_INTRA_SHIFT_MAX);
    if (g->conn != SAC_PRED_CONN_LIST && g->conn != SAC_PRED_CONN_TRAVERSAL &&
        !(g->conn == SAC_PRED_CONN_TRAVERSAL_IDS && len >= 37) &&
        !(g->conn == SAC_PRED_CONN_TRAVERSAL_ORDER && len >= 37 && minor >= 5))
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM,
                         "the GRID section's connectivity byte is %d (0 or 1; 2 from format 1.4, 3 from 1.5)", g->conn);
    if (g->coder > SAC_PRED_CODER_MAX)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section's residual coder is %u (0..%d)", g->coder,
                         SAC_PRED_CODER_MAX);
    if (g->gop < 1 || g->gop > SAC_GOP_MAX)
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the GRID section declares %u frames per group (1..%d)", g->gop, SAC_GOP_MAX);
    for (int k = 0; k < 3; k++)
        if (!isfinite(g->origin[k])) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the grid origin is not finite");
    if (!(g->step > 0) || !isfinite(g->step))
        return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the grid step %g is not positive", g->step);
    return SAC_OK;
}
