/* intra.c - frame 0 and I-frames of the predictive mode: positions snapped to a grid and
 * coded spatially (mesh_positions.c), with frame 0's faces ahead of them in one of the
 * connectivity codings (intra.h). */
#include "coding/intra.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coding/face_order.h"
#include "coding/mesh_connectivity.h"
#include "coding/mesh_positions.h"
#include "coding/mesh_traversal.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"
#include "common/alloc.h"

/* Grid coordinates beyond 2^40 steps from the origin are damage, not data. */
#define Q_LIMIT ((int64_t)1 << 40)
/* the mesh coder's grid positions take up to 30 bits per coordinate */
#define SAC_MESH_MAX_GRID_BITS 30

/* The traversal coder rebuilds the faces in its own order: the encoder's must be in it
 * already (sac_encode puts them there), which one more traversal checks. */
static sac_error traversal_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts,
                                  size_t ntris, const uint32_t *faces)
{
    uint32_t *f2 = sac__alloc(a, 3 * ntris + 1, sizeof *f2), *newid = sac__alloc(a, nverts + 1, sizeof *newid);
    sac_error err = SAC_OK;
    if (!f2 || !newid) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__traversal_encode(a, msg, e, nverts, ntris, faces, f2, newid);
    if (err == SAC_OK && memcmp(f2, faces, 3 * ntris * sizeof *f2) != 0)
        err = sac__fail(msg, SAC_ERROR_INTERNAL, "the faces are not in the traversal coder's order");
    sac__free(a, f2);
    sac__free(a, newid);
    return err;
}

/* Connectivity 2: each coded vertex's input index, as the signed difference from the one
 * before (the input's numbering follows the surface in most meshes, so the differences are
 * small: bench/permutation_cost.py), adaptive Exp-Golomb. */
static void ids_encode(sac_rc_encoder *e, size_t n, const uint32_t *ids)
{
    sac_eg_model m;
    sac__eg_model_init(&m);
    int64_t prev = 0;
    for (size_t i = 0; i < n; i++) {
        sac__eg_encode_signed(e, &m, (int64_t)ids[i] - prev);
        prev = ids[i];
    }
}

static sac_error ids_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t n, uint32_t *ids)
{
    unsigned char *seen = sac__calloc(a, n + 1, 1);
    if (!seen) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_eg_model m;
    sac__eg_model_init(&m);
    int64_t prev = 0;
    sac_error err = SAC_OK;
    for (size_t i = 0; i < n && err == SAC_OK; i++) {
        int64_t delta = sac__eg_decode_signed(d, &m);
        /* |delta| < 2^40 keeps the sum in range; the index must be new and below n */
        if (delta > Q_LIMIT || delta < -Q_LIMIT || prev + delta < 0 || prev + delta >= (int64_t)n || seen[prev + delta]) {
            err = sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the vertex numbering is not a permutation (vertex %zu)", i);
            break;
        }
        prev += delta;
        seen[prev] = 1;
        ids[i] = (uint32_t)prev;
    }
    sac__free(a, seen);
    return err;
}

/* Connectivity 3: the known faces (the traversal coder's, renumbered by ids)
 * against which face_order.c codes the input's. */
static uint32_t *known_faces(const sac_allocator *a, size_t ntris, const uint32_t *trav, const uint32_t *ids)
{
    uint32_t *k = sac__alloc(a, 3 * ntris + 1, sizeof *k);
    if (k)
        for (size_t j = 0; j < 3 * ntris; j++) k[j] = ids[trav[j]];
    return k;
}

/* The faces, ahead of the positions: the triangle list (connectivity 0), the traversal
 * (1 and 2), or (3) the traversal of trav, the numbering and the face order of faces. */
static sac_error conn_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts, size_t ntris,
                             const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav)
{
    if (conn == SAC_PRED_CONN_LIST) return sac__connectivity_encode(a, msg, e, nverts, ntris, faces);
    if (conn == SAC_PRED_CONN_NONE) return SAC_OK;
    if (conn != SAC_PRED_CONN_TRAVERSAL_ORDER) return traversal_encode(a, msg, e, nverts, ntris, faces);
    sac_error err = traversal_encode(a, msg, e, nverts, ntris, trav);
    if (err != SAC_OK) return err;
    ids_encode(e, nverts, ids);
    uint32_t *k = known_faces(a, ntris, trav, ids);
    if (!k) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    err = sac__face_order_encode(a, msg, e, nverts, ntris, k, faces);
    sac__free(a, k);
    return err;
}

static sac_error conn_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t nverts, size_t ntris,
                             uint32_t *faces, sac_pred_conn conn)
{
    if (conn == SAC_PRED_CONN_LIST) return sac__connectivity_decode(a, msg, d, nverts, ntris, faces);
    if (conn == SAC_PRED_CONN_NONE) return SAC_OK;
    if (conn != SAC_PRED_CONN_TRAVERSAL_ORDER) return sac__traversal_decode(a, msg, d, nverts, ntris, faces);
    uint32_t *trav = sac__alloc(a, 3 * ntris + 1, sizeof *trav), *ids = sac__alloc(a, nverts + 1, sizeof *ids), *k = NULL;
    sac_error err = trav && ids ? SAC_OK : sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__traversal_decode(a, msg, d, nverts, ntris, trav);
    if (err == SAC_OK) err = ids_decode(a, msg, d, nverts, ids);
    if (err == SAC_OK && !(k = known_faces(a, ntris, trav, ids))) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__face_order_decode(a, msg, d, nverts, ntris, k, faces);
    sac__free(a, trav);
    sac__free(a, ids);
    sac__free(a, k);
    return err;
}

sac_error sac__pred_conn_bytes(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                               const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids,
                               const uint32_t *trav, size_t *bytes)
{
    sac_writer w;
    sac__writer_init(&w, a);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, &w);
    sac_error err = conn_encode(a, msg, &e, nverts, ntris, faces, conn, ids, trav);
    sac__rc_enc_finish(&e);
    if (err == SAC_OK && sac__writer_error(&w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    *bytes = w.size;
    sac__writer_free(&w);
    return err;
}

sac_error sac__pred_intra_encode(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double origin[3], double step, const double *pos,
                                 sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav, sac_writer *w,
                                 double *out)
{
    int64_t lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    for (size_t i = 0; i < nverts; i++)
        for (int k = 0; k < 3; k++) {
            double q = floor((pos[3 * i + (size_t)k] - origin[k]) / step + 0.5);
            if (!(q > -(double)Q_LIMIT && q < (double)Q_LIMIT))
                return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "vertex %zu is %g steps from the grid origin: the step is too small", i, q);
            if ((int64_t)q < lo[k]) lo[k] = (int64_t)q;
            if ((int64_t)q > hi[k]) hi[k] = (int64_t)q;
        }
    unsigned bits = 1;
    for (int k = 0; k < 3; k++)
        while (bits < 31 && (uint64_t)(hi[k] - lo[k]) >= ((uint64_t)1 << bits)) bits++;
    if (bits > SAC_MESH_MAX_GRID_BITS)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "the frame spans more than 2^%d grid steps: the step is too small",
                         SAC_MESH_MAX_GRID_BITS);
    uint32_t *q = sac__alloc(a, 3 * nverts, sizeof *q);
    if (!q) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    for (size_t i = 0; i < nverts; i++)
        for (int k = 0; k < 3; k++) {
            int64_t v = (int64_t)floor((pos[3 * i + (size_t)k] - origin[k]) / step + 0.5);
            q[3 * i + (size_t)k] = (uint32_t)(v - lo[k]);
            out[3 * i + (size_t)k] = origin[k] + (double)v * step;
        }
    sac__put_u8(w, (uint8_t)bits);
    for (int k = 0; k < 3; k++) sac__put_u64(w, (uint64_t)lo[k]);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, w);
    sac_error err = conn_encode(a, msg, &e, nverts, ntris, faces, conn, ids, trav);
    if (err == SAC_OK) err = sac__grid_positions_encode(a, msg, &e, nverts, ntris, faces, bits, q);
    if (err == SAC_OK && conn == SAC_PRED_CONN_TRAVERSAL_IDS) ids_encode(&e, nverts, ids); /* after the positions */
    sac__rc_enc_finish(&e);
    sac__free(a, q);
    if (err == SAC_OK && sac__writer_error(w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return err;
}

sac_error sac__pred_intra_decode(const sac_allocator *a, sac_message *msg, sac_reader *r, size_t nverts,
                                 size_t ntris, uint32_t *faces, const double origin[3], double step,
                                 sac_pred_conn conn, uint32_t *ids, double *out)
{
    unsigned bits = sac__get_u8(r);
    int64_t lo[3];
    for (int k = 0; k < 3; k++) lo[k] = (int64_t)sac__get_u64(r);
    if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "positions block truncated");
    if (bits < 1 || bits > SAC_MESH_MAX_GRID_BITS) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "positions block: %u grid bits", bits);
    for (int k = 0; k < 3; k++)
        if (lo[k] < -Q_LIMIT || lo[k] > Q_LIMIT) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "positions block: grid offset out of range");
    uint32_t *q = sac__alloc(a, 3 * nverts, sizeof *q);
    if (!q) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_rc_decoder d;
    sac__rc_dec_init(&d, r);
    sac_error err = conn_decode(a, msg, &d, nverts, ntris, faces, conn);
    if (err == SAC_OK) err = sac__grid_positions_decode(a, msg, &d, nverts, ntris, faces, bits, q);
    if (err == SAC_OK && conn == SAC_PRED_CONN_TRAVERSAL_IDS) err = ids_decode(a, msg, &d, nverts, ids);
    if (err == SAC_OK && (err = sac__rc_dec_status(&d)) != SAC_OK)
        sac__fail(msg, err, "positions block is %s", err == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    if (err == SAC_OK)
        for (size_t i = 0; i < nverts; i++)
            for (int k = 0; k < 3; k++) out[3 * i + (size_t)k] = origin[k] + (double)(lo[k] + (int64_t)q[3 * i + (size_t)k]) * step;
    sac__free(a, q);
    return err;
}
