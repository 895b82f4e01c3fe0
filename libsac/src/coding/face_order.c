/* face_order.c - the input's face order and rotation, given the faces (GRID connectivity 3).
 *
 * Meshes list their faces in an order that mostly follows the surface (strips, fans, quads
 * split in two, rows of a grid), so each face is coded through a vertex it shares with
 * faces coded shortly before:
 *   - the anchor, one of its corners: its rank in a move-to-front list of the vertices of
 *     recently coded faces that still have faces left (at most MTF_MAX; the encoder takes
 *     the corner with the lowest rank). When no corner is in the list the anchor is the
 *     face's first corner: "one more than the largest index so far", or a signed delta from
 *     the previous face's first corner;
 *   - which of the anchor's remaining faces: its index among them, in the order of the
 *     corner after the anchor (then of the face's index in known). A Fenwick tree over each
 *     vertex's faces finds and removes it in O(log valence), so even a hostile stream costs
 *     O(ntris log ntris);
 *   - the rotation: where the anchor stands in the coded face (nothing to code when the
 *     anchor is the first corner by construction), in a context of the previous face's
 *     rotation and of which of the face's corners the previous face holds.
 * On the four shared animations whose numbering does not follow the face order this costs 5
 * to 16 bits per vertex, where the triangle-list coder (mesh_connectivity.c) needs 10 to 22
 * more than the traversal coder and the numbering (bench/connectivity_order.py); sac_encode
 * keeps whichever is smaller.
 * Encoder and decoder run the same function (code_order). */
#include "face_order.h"

#include <stdlib.h>
#include <string.h>

#include "common/alloc.h"
#include "coding/rc_dual.h"
#include "coding/symbols.h"

#define MTF_MAX 256
#define RANK_CTX 5
#define IDX_CTX 7 /* remaining faces 2, 3, ..., 8 or more */
#define NONE UINT32_MAX

typedef struct order_models {
    sac_rc_bit in_mtf[2]; /* by whether the previous face's anchor was */
    sac_rc_bit is_next;
    sac_eg_model delta;
    sac_eg_model rank[RANK_CTX]; /* by the previous rank's Exp-Golomb class */
    sac_eg_model idx[IDX_CTX];
    sac_rc_bit rot[3 * 8][2]; /* previous rotation x which corners the previous face holds */
} order_models;

typedef struct slot {
    uint32_t v, next, face;
} slot;

typedef struct order {
    sac_rc_dual rc;
    sac_message *msg;
    size_t nverts, ntris;
    const uint32_t *known;
    order_models *m;
    uint32_t *off;     /* nverts + 1: vertex v's faces are inc[off[v] .. off[v + 1]) */
    uint32_t *inc;     /* 3 ntris: face indices, by (vertex, next corner, face) */
    uint32_t *nxt;     /* 3 ntris: the corner after the vertex in that face (encoder's lookup) */
    uint32_t *fen;     /* 3 ntris: a Fenwick tree of remaining faces per vertex segment */
    uint32_t *slotpos; /* 3 ntris: face g's corner k sits at inc[off[v] + slotpos[3 g + k]] */
    uint32_t *rem;     /* nverts: faces left per vertex */
    uint8_t *in_list;  /* nverts: 1 while in the move-to-front list */
    uint8_t *done;     /* ntris: the encoder's coded faces */
    uint32_t mtf[MTF_MAX];
    unsigned mtf_count;
} order;

/* ---- a Fenwick tree per segment [base, base + len), 1-based inside */
static uint32_t fen_prefix(const order *o, uint32_t base, uint32_t p) /* remaining among positions < p */
{
    uint32_t s = 0;
    for (uint32_t i = p; i > 0; i -= i & (0u - i)) s += o->fen[base + i - 1];
    return s;
}

static void fen_remove(order *o, uint32_t base, uint32_t len, uint32_t p)
{
    for (uint32_t i = p + 1; i <= len; i += i & (0u - i)) o->fen[base + i - 1]--;
}

static uint32_t fen_kth(const order *o, uint32_t base, uint32_t len, uint32_t k) /* position of the k-th (0-based) remaining */
{
    uint32_t pos = 0, step = 1;
    while (step <= len / 2) step <<= 1;
    for (; step; step >>= 1)
        if (pos + step <= len && o->fen[base + pos + step - 1] <= k) {
            pos += step;
            k -= o->fen[base + pos - 1];
        }
    return pos;
}

static int cmp_slot(const void *x, const void *y)
{
    const slot *a = x, *b = y;
    if (a->v != b->v) return a->v < b->v ? -1 : 1;
    if (a->next != b->next) return a->next < b->next ? -1 : 1;
    return a->face < b->face ? -1 : a->face > b->face;
}

static int build(order *o, const sac_allocator *a)
{
    const size_t n = o->nverts, m = o->ntris;
    slot *s = sac__alloc(a, 3 * m, sizeof *s);
    if (!s) return 0;
    for (size_t g = 0; g < m; g++)
        for (int k = 0; k < 3; k++) {
            s[3 * g + (size_t)k].v = o->known[3 * g + (size_t)k];
            s[3 * g + (size_t)k].next = o->known[3 * g + (size_t)(k + 1) % 3];
            s[3 * g + (size_t)k].face = (uint32_t)g;
        }
    qsort(s, 3 * m, sizeof *s, cmp_slot);
    memset(o->off, 0, (n + 1) * sizeof *o->off);
    for (size_t j = 0; j < 3 * m; j++) o->off[s[j].v + 1]++;
    for (size_t v = 0; v < n; v++) {
        o->rem[v] = o->off[v + 1];
        o->off[v + 1] += o->off[v];
    }
    for (size_t j = 0; j < 3 * m; j++) {
        const uint32_t g = s[j].face, base = o->off[s[j].v], p = (uint32_t)j - base;
        o->inc[j] = g;
        o->nxt[j] = s[j].next;
        o->fen[j] = (p + 1) & (0u - (p + 1)); /* all present: node i covers lowbit(i) slots */
        for (int k = 0; k < 3; k++) /* no face repeats a vertex: exactly one corner matches */
            if (o->known[3 * (size_t)g + (size_t)k] == s[j].v) o->slotpos[3 * (size_t)g + (size_t)k] = p;
    }
    sac__free(a, s);
    return 1;
}

/* The encoder's face: the first face left with the directed edge f[0] -> f[1] and third
 * corner f[2] (a duplicate face is any of its copies: they decode the same); NONE if none. */
static uint32_t find_face(const order *o, const uint32_t f[3])
{
    uint32_t lo = o->off[f[0]], hi = o->off[f[0] + 1];
    while (lo < hi) { /* the first slot whose next corner is >= f[1] */
        uint32_t mid = lo + (hi - lo) / 2;
        if (o->nxt[mid] < f[1]) lo = mid + 1;
        else hi = mid;
    }
    for (uint32_t j = lo; j < o->off[f[0] + 1] && o->nxt[j] == f[1]; j++) {
        uint32_t g = o->inc[j];
        if (!o->done[g]) {
            const uint32_t *k = o->known + 3 * (size_t)g;
            for (int r = 0; r < 3; r++)
                if (k[r] == f[0] && k[(r + 1) % 3] == f[1] && k[(r + 2) % 3] == f[2]) return g;
        }
    }
    return NONE;
}

static int mtf_rank(const order *o, uint32_t v)
{
    if (!o->in_list[v]) return -1;
    for (unsigned i = 0; i < o->mtf_count; i++)
        if (o->mtf[i] == v) return (int)i;
    return -1; /* unreachable: in_list mirrors the list */
}

static void mtf_front(order *o, uint32_t v)
{
    int r = mtf_rank(o, v);
    unsigned at = r >= 0 ? (unsigned)r : o->mtf_count < MTF_MAX ? o->mtf_count++ : MTF_MAX - 1;
    if (r < 0 && at == MTF_MAX - 1) o->in_list[o->mtf[at]] = 0; /* full: the oldest leaves */
    memmove(o->mtf + 1, o->mtf, at * sizeof *o->mtf);
    o->mtf[0] = v;
    o->in_list[v] = 1;
}

static void mtf_drop(order *o, uint32_t v)
{
    int r = mtf_rank(o, v);
    if (r < 0) return;
    memmove(o->mtf + r, o->mtf + r + 1, (o->mtf_count - (unsigned)r - 1) * sizeof *o->mtf);
    o->mtf_count--;
    o->in_list[v] = 0;
}

static unsigned eg_class(uint64_t x)
{
    unsigned c = 0; /* floor(log2(x + 1)) */
    while (c < 63 && ((x + 1) >> (c + 1))) c++;
    return c;
}

static sac_error corrupt(order *o, size_t i, const char *what)
{
    if (o->rc.d && sac__reader_failed(o->rc.d->in))
        return sac__fail(o->msg, SAC_ERROR_TRUNCATED_STREAM, "face order: the stream ends inside face %zu of %zu", i, o->ntris);
    return sac__fail(o->msg, SAC_ERROR_CORRUPT_STREAM, "face order: face %zu: %s", i, what);
}

static sac_error code_order(order *o, const uint32_t *in, uint32_t *out)
{
    order_models *m = o->m;
    uint32_t prev[3] = {NONE, NONE, NONE}, maxv = NONE /* none yet: next is 0 */;
    unsigned prev_in = 0, prev_cls = 0, prev_pos = 0;
    for (size_t i = 0; i < o->ntris; i++) {
        uint32_t v = 0, g = NONE, f[3] = {0, 0, 0};
        int best = -1, pos = 0;
        if (o->rc.e) {
            memcpy(f, in + 3 * i, sizeof f);
            g = find_face(o, f);
            if (g == NONE)
                return sac__fail(o->msg, SAC_ERROR_INTERNAL, "face order: face %zu is not among the known faces", i);
            for (int k = 0; k < 3; k++) {
                int r = mtf_rank(o, f[k]);
                if (r >= 0 && (best < 0 || r < best)) {
                    best = r;
                    pos = k;
                }
            }
            v = f[pos];
        }
        const unsigned in_mtf = sac__dual_bit(&o->rc, &m->in_mtf[prev_in], best >= 0);
        if (in_mtf) {
            uint64_t r = sac__dual_eg_unsigned(&o->rc, &m->rank[prev_cls < RANK_CTX ? prev_cls : RANK_CTX - 1], (uint64_t)best);
            if (r >= o->mtf_count) return corrupt(o, i, "move-to-front rank beyond the list");
            v = o->mtf[r];
            prev_cls = eg_class(r);
        } else {
            const uint32_t next = maxv == NONE ? 0 : maxv + 1;
            if (sac__dual_bit(&o->rc, &m->is_next, o->rc.e && f[0] == next)) {
                v = next;
            } else {
                const int64_t ref = i ? (int64_t)prev[0] : 0;
                int64_t dv = sac__dual_eg_signed(&o->rc, &m->delta, (int64_t)f[0] - ref);
                if (dv < -ref || dv >= (int64_t)o->nverts - ref) return corrupt(o, i, "first corner beyond the vertex count");
                v = (uint32_t)(ref + dv);
            }
            if (v >= o->nverts) return corrupt(o, i, "first corner beyond the vertex count");
        }
        const uint32_t left = o->rem[v], base = o->off[v], len = o->off[v + 1] - base;
        if (!left) return corrupt(o, i, "the anchor vertex has no face left");
        uint32_t idx = 0;
        if (o->rc.e) {
            for (int k = 0; k < 3; k++)
                if (o->known[3 * (size_t)g + (size_t)k] == v) idx = fen_prefix(o, base, o->slotpos[3 * (size_t)g + (size_t)k]);
        }
        if (left > 1) {
            uint64_t x = sac__dual_eg_unsigned(&o->rc, &m->idx[(left < IDX_CTX + 2 ? left : IDX_CTX + 1) - 2], idx);
            if (x >= left) return corrupt(o, i, "face index beyond the anchor's faces");
            idx = (uint32_t)x;
        }
        g = o->inc[base + fen_kth(o, base, len, idx)];
        const uint32_t *k3 = o->known + 3 * (size_t)g;
        const int kv = k3[0] == v ? 0 : k3[1] == v ? 1 : 2; /* v is a corner of g */
        if (in_mtf) {
            const uint32_t after = k3[(kv + 1) % 3], before = k3[(kv + 2) % 3];
            unsigned mask = 0;
            for (int k = 0; k < 3; k++)
                mask |= (prev[k] == v ? 1u : 0u) | (prev[k] == after ? 2u : 0u) | (prev[k] == before ? 4u : 0u);
            sac_rc_bit *ctx = m->rot[prev_pos * 8 + mask];
            const unsigned b0 = sac__dual_bit(&o->rc, &ctx[0], pos > 0);
            pos = b0 ? 1 + (int)sac__dual_bit(&o->rc, &ctx[1], pos == 2) : 0;
        } else {
            pos = 0;
        }
        for (int j = 0; j < 3; j++) f[(pos + j) % 3] = k3[(kv + j) % 3];
        if (o->rc.d) memcpy(out + 3 * i, f, sizeof f);
        else o->done[g] = 1;
        /* state update, the same on both sides */
        for (int k = 0; k < 3; k++) {
            fen_remove(o, o->off[k3[k]], o->off[k3[k] + 1] - o->off[k3[k]], o->slotpos[3 * (size_t)g + (size_t)k]);
            o->rem[k3[k]]--;
        }
        for (int k = 2; k >= 0; k--) {
            if (o->rem[f[k]]) mtf_front(o, f[k]);
            else mtf_drop(o, f[k]);
            if (maxv == NONE || f[k] > maxv) maxv = f[k];
        }
        memcpy(prev, f, sizeof f);
        prev_in = in_mtf;
        prev_pos = (unsigned)pos;
        if (o->rc.d && sac__reader_failed(o->rc.d->in))
            return sac__fail(o->msg, SAC_ERROR_TRUNCATED_STREAM, "face order: the stream ends inside face %zu of %zu", i, o->ntris);
    }
    return SAC_OK;
}

static sac_error run(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, sac_rc_decoder *d, size_t nverts,
                     size_t ntris, const uint32_t *known, const uint32_t *in, uint32_t *out)
{
    order o;
    memset(&o, 0, sizeof o);
    o.rc.e = e;
    o.rc.d = d;
    o.msg = msg;
    o.nverts = nverts;
    o.ntris = ntris;
    o.known = known;
    if (nverts >= NONE || ntris >= NONE / 3)
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "face order: %zu faces are beyond 32-bit indices", ntris);
    o.m = sac__alloc(a, 1, sizeof *o.m);
    o.off = sac__alloc(a, nverts + 1, sizeof *o.off);
    o.inc = sac__alloc(a, 3 * ntris, sizeof *o.inc);
    o.nxt = sac__alloc(a, 3 * ntris, sizeof *o.nxt);
    o.fen = sac__alloc(a, 3 * ntris, sizeof *o.fen);
    o.slotpos = sac__alloc(a, 3 * ntris, sizeof *o.slotpos);
    o.rem = sac__alloc(a, nverts, sizeof *o.rem);
    o.in_list = sac__calloc(a, nverts, 1);
    o.done = sac__calloc(a, ntris, 1);
    sac_error err;
    if (!o.m || !o.off || !o.inc || !o.nxt || !o.fen || !o.slotpos || !o.rem || !o.in_list || !o.done || !build(&o, a)) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "face order: out of memory (%zu faces)", ntris);
    } else {
        order_models *m = o.m;
        sac__rc_bits_init(m->in_mtf, 2);
        sac__rc_bits_init(&m->is_next, 1);
        sac__rc_bits_init(&m->rot[0][0], sizeof m->rot / sizeof(sac_rc_bit));
        sac__eg_model_init(&m->delta);
        for (int c = 0; c < RANK_CTX; c++) sac__eg_model_init(&m->rank[c]);
        for (int c = 0; c < IDX_CTX; c++) sac__eg_model_init(&m->idx[c]);
        err = code_order(&o, in, out);
    }
    sac__free(a, o.m);
    sac__free(a, o.off);
    sac__free(a, o.inc);
    sac__free(a, o.nxt);
    sac__free(a, o.fen);
    sac__free(a, o.slotpos);
    sac__free(a, o.rem);
    sac__free(a, o.in_list);
    sac__free(a, o.done);
    return err;
}

sac_error sac__face_order_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts,
                                 size_t ntris, const uint32_t *known, const uint32_t *faces)
{
    return run(a, msg, e, NULL, nverts, ntris, known, faces, NULL);
}

sac_error sac__face_order_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t nverts,
                                 size_t ntris, const uint32_t *known, uint32_t *faces)
{
    return run(a, msg, NULL, d, nverts, ntris, known, NULL, faces);
}
