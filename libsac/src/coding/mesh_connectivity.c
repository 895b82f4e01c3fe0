/* mesh_connectivity.c - triangle-list coder with an edge cache, known-neighbour
 * candidates and a vertex cache.
 *
 * Faces are coded in their order, corners in their order, so nothing is renumbered.
 * A triangle is either
 *   - an edge hit: one of the 16 most recent "open" edges (each coded triangle offers
 *     its edges reversed, as its neighbour across them sees them): the cache slot, the
 *     corner the edge starts at, then the third vertex; or
 *   - three vertices in corner order.
 * A vertex is coded, in order of preference, as
 *   - an index into the candidates: the known neighbours (from earlier triangles, most
 *     recent first) of the corners already coded in this triangle, the common neighbours
 *     of two corners first; on a manifold the corners of a triangle are neighbours, so
 *     once a region is known this costs a few bits whatever the face order;
 *   - "next": one more than the largest index so far (vertices numbered by first use);
 *   - a slot of the 16 most recent vertices;
 *   - a signed delta from a reference: the previous triangle's first corner for a first
 *     corner, else the corner before it.
 * Every decision has adaptive contexts per corner role. Encoder and decoder run the same
 * function (code_faces), so their state updates cannot drift apart.
 *
 * Neighbour lists are capped at NB_MAX per vertex and candidates at CAND_MAX, so a
 * hostile connectivity (huge valences) costs linear time and memory. */
#include "mesh_connectivity.h"

#include "common/alloc.h"
#include "coding/rc_dual.h"
#include "coding/symbols.h"

#define CACHE 16 /* power of two: slots are 4-bit symbols */
#define SLOT_BITS 4
#define NB_MAX 32
#define CAND_MAX 64
#define CAND_BITS 6 /* indices < CAND_MAX */
#define ROLES 4     /* third vertex of an edge hit; corners 0, 1, 2 of a plain triangle */
#define NONE UINT32_MAX

typedef struct conn_models {
    sac_rc_bit hit[2];           /* by whether the previous triangle was a hit */
    sac_rc_bit edge_slot[CACHE]; /* 4-bit tree */
    sac_rc_bit rot[2];           /* rotation 0, 1, 2 */
    sac_rc_bit in_cand[ROLES];
    sac_rc_bit cand[ROLES][CAND_BITS + 1][1u << CAND_BITS]; /* tree by index width */
    sac_rc_bit is_next[ROLES];
    sac_rc_bit is_cached[ROLES];
    sac_rc_bit vert_slot[CACHE];
    sac_eg_model delta[ROLES];
} conn_models;

typedef struct nb_entry {
    uint32_t v, next;
} nb_entry;

typedef struct conn {
    sac_rc_dual rc; /* exactly one of rc.e, rc.d */
    sac_message *msg;
    size_t nverts;
    conn_models *m;
    uint32_t edge[CACHE][2];
    unsigned edge_head, edge_count;
    uint32_t vert[CACHE];
    unsigned vert_head, vert_count;
    uint64_t next;    /* 1 + largest index so far */
    uint32_t prev_f0; /* first corner of the previous triangle */
    unsigned prev_hit;
    /* known neighbours: per vertex a list, most recent first, in a pool */
    uint32_t *nb_head; /* nverts, NONE if empty */
    uint8_t *nb_count; /* nverts */
    nb_entry *pool;
    size_t pool_used, pool_size;
    uint8_t *mark; /* nverts scratch flags, all zero between uses */
    uint32_t cand[CAND_MAX];
    unsigned ncand;
} conn;

/* ---- caches */
static unsigned edge_pos(const conn *c, unsigned slot) { return (c->edge_head - slot) & (CACHE - 1); }
static unsigned vert_pos(const conn *c, unsigned slot) { return (c->vert_head - slot) & (CACHE - 1); }

static int find_vert(const conn *c, uint32_t v)
{
    for (unsigned i = 0; i < c->vert_count; i++)
        if (c->vert[vert_pos(c, i)] == v) return (int)i;
    return -1;
}

static void add_neighbour(conn *c, uint32_t x, uint32_t y)
{
    if (x == y || c->nb_count[x] >= NB_MAX || c->pool_used >= c->pool_size) return;
    for (uint32_t i = c->nb_head[x]; i != NONE; i = c->pool[i].next)
        if (c->pool[i].v == y) return;
    c->pool[c->pool_used].v = y;
    c->pool[c->pool_used].next = c->nb_head[x];
    c->nb_head[x] = (uint32_t)c->pool_used++;
    c->nb_count[x]++;
}

/* The state update after a triangle, identical on both sides. */
static void update(conn *c, const uint32_t f[3], int hit_rot)
{
    for (int r = 0; r < 3; r++) {
        if (r == hit_rot) continue; /* that edge has both its triangles now */
        c->edge_head = (c->edge_head + 1) & (CACHE - 1);
        c->edge[c->edge_head][0] = f[(r + 1) % 3];
        c->edge[c->edge_head][1] = f[r];
        if (c->edge_count < CACHE) c->edge_count++;
    }
    for (int r = 0; r < 3; r++) {
        if (find_vert(c, f[r]) >= 0) continue;
        c->vert_head = (c->vert_head + 1) & (CACHE - 1);
        c->vert[c->vert_head] = f[r];
        if (c->vert_count < CACHE) c->vert_count++;
    }
    for (int r = 0; r < 3; r++) {
        add_neighbour(c, f[r], f[(r + 1) % 3]);
        add_neighbour(c, f[(r + 1) % 3], f[r]);
    }
    c->prev_hit = hit_rot >= 0;
    c->prev_f0 = f[0];
}

/* Candidates for a vertex next to anchors a (and b, or NONE): common neighbours first,
 * then the other neighbours of a, then of b; never a or b. Marks: 1 listed or excluded,
 * 2 neighbour of b. */
static void candidates(conn *c, uint32_t a, uint32_t b)
{
    c->ncand = 0;
    c->mark[a] |= 1;
    if (b != NONE) {
        c->mark[b] |= 1;
        for (uint32_t i = c->nb_head[b]; i != NONE; i = c->pool[i].next) c->mark[c->pool[i].v] |= 2;
        for (uint32_t i = c->nb_head[a]; i != NONE && c->ncand < CAND_MAX; i = c->pool[i].next) {
            uint32_t u = c->pool[i].v;
            if (c->mark[u] == 2) {
                c->mark[u] |= 1;
                c->cand[c->ncand++] = u;
            }
        }
    }
    for (int k = 0; k < 2; k++) {
        uint32_t s = k ? b : a;
        if (s == NONE) break;
        for (uint32_t i = c->nb_head[s]; i != NONE && c->ncand < CAND_MAX; i = c->pool[i].next) {
            uint32_t u = c->pool[i].v;
            if (c->mark[u] & 1) continue;
            c->mark[u] |= 1;
            c->cand[c->ncand++] = u;
        }
    }
    /* clear every mark set above */
    c->mark[a] = 0;
    if (b != NONE) {
        c->mark[b] = 0;
        for (uint32_t i = c->nb_head[b]; i != NONE; i = c->pool[i].next) c->mark[c->pool[i].v] = 0;
    }
    for (unsigned i = 0; i < c->ncand; i++) c->mark[c->cand[i]] = 0;
}

static unsigned width(unsigned n) /* bits for an index < n */
{
    unsigned w = 0;
    while (w < CAND_BITS && (1u << w) < n) w++;
    return w;
}

/* Codes (encoder) or decodes (decoder) *v. a, b: anchors (or NONE); ref: delta reference.
 * Returns 0 after filling the message if the decoded vertex is impossible. */
static int code_vertex(conn *c, unsigned role, uint32_t a, uint32_t b, uint32_t ref, uint32_t *v, size_t t)
{
    conn_models *m = c->m;
    uint64_t x = c->rc.e ? *v : 0;
    const char *bad = NULL;
    c->ncand = 0;
    if (a != NONE) candidates(c, a, b);
    int done = 0;
    if (c->ncand) {
        unsigned idx = 0;
        if (c->rc.e)
            while (idx < c->ncand && c->cand[idx] != *v) idx++;
        if (sac__dual_bit(&c->rc, &m->in_cand[role], idx < c->ncand)) {
            unsigned w = width(c->ncand);
            idx = sac__dual_tree(&c->rc, m->cand[role][w], w, idx);
            if (idx >= c->ncand) bad = "candidate index out of range";
            else x = c->cand[idx];
            done = 1;
        }
    }
    if (!done) {
        int slot = c->rc.e ? find_vert(c, *v) : -1;
        if (sac__dual_bit(&c->rc, &m->is_next[role], c->rc.e && x == c->next)) {
            x = c->next;
        } else if (sac__dual_bit(&c->rc, &m->is_cached[role], slot >= 0)) {
            unsigned s = sac__dual_tree(&c->rc, m->vert_slot, SLOT_BITS, (unsigned)slot);
            if (s >= c->vert_count) bad = "vertex cache slot out of range";
            else x = c->vert[vert_pos(c, s)];
        } else {
            int64_t delta = sac__dual_eg_signed(&c->rc, &m->delta[role], (int64_t)x - (int64_t)ref);
            /* range check before the sum, which could otherwise overflow */
            if (delta < -(int64_t)ref || delta >= (int64_t)c->nverts) bad = "vertex delta out of range";
            else x = (uint64_t)((int64_t)ref + delta);
        }
    }
    if (!bad && x >= (uint64_t)c->nverts) bad = "vertex index beyond the vertex count";
    if (bad) {
        sac__fail(c->msg, SAC_ERROR_CORRUPT_STREAM, "mesh connectivity: triangle %zu: %s", t, bad);
        return 0;
    }
    if (c->rc.d) *v = (uint32_t)x; /* the encoder never writes the caller's faces */
    if (x >= c->next) c->next = x + 1;
    return 1;
}

static sac_error code_faces(conn *c, size_t ntris, uint32_t *faces)
{
    conn_models *m = c->m;
    for (size_t t = 0; t < ntris; t++) {
        uint32_t *f = faces + 3 * t;
        int hit_slot = -1, hit_rot = -1, ok = 1;
        if (c->rc.e) {
            for (unsigned i = 0; i < c->edge_count && hit_slot < 0; i++) {
                const uint32_t *ed = c->edge[edge_pos(c, i)];
                for (int r = 0; r < 3; r++)
                    if (f[r] == ed[0] && f[(r + 1) % 3] == ed[1]) {
                        hit_slot = (int)i;
                        hit_rot = r;
                        break;
                    }
            }
        }
        if (sac__dual_bit(&c->rc, &m->hit[c->prev_hit], hit_slot >= 0)) {
            unsigned slot = sac__dual_tree(&c->rc, m->edge_slot, SLOT_BITS, (unsigned)hit_slot);
            if (slot >= c->edge_count) {
                sac__fail(c->msg, SAC_ERROR_CORRUPT_STREAM, "mesh connectivity: triangle %zu: edge cache slot %u of %u",
                          t, slot, c->edge_count);
                ok = 0;
            } else {
                /* in the decoder the values passed to bit() are ignored */
                int rot = sac__dual_bit(&c->rc, &m->rot[0], hit_rot > 0) ? 1 + (int)sac__dual_bit(&c->rc, &m->rot[1], hit_rot == 2) : 0;
                hit_rot = rot;
                const uint32_t *ed = c->edge[edge_pos(c, slot)];
                uint32_t x = ed[0], y = ed[1];
                if (c->rc.d) {
                    f[rot] = x;
                    f[(rot + 1) % 3] = y;
                }
                ok = code_vertex(c, 0, y, x, y, &f[(rot + 2) % 3], t);
            }
        } else {
            ok = code_vertex(c, 1, NONE, NONE, c->prev_f0, &f[0], t) &&
                 code_vertex(c, 2, f[0], NONE, f[0], &f[1], t) && code_vertex(c, 3, f[0], f[1], f[1], &f[2], t);
        }
        if (!ok) {
            /* zeros fed past the end decode as garbage: name the real cause */
            if (c->rc.d && sac__reader_failed(c->rc.d->in))
                return sac__fail(c->msg, SAC_ERROR_TRUNCATED_STREAM,
                                 "mesh connectivity: the stream ends inside triangle %zu of %zu", t, ntris);
            return SAC_ERROR_CORRUPT_STREAM;
        }
        update(c, f, hit_rot);
        /* a valid block is never read past its end: stop at once, not after ntris garbage
         * triangles (the count comes from the header) */
        if (c->rc.d && sac__reader_failed(c->rc.d->in))
            return sac__fail(c->msg, SAC_ERROR_TRUNCATED_STREAM,
                             "mesh connectivity: the stream ends inside triangle %zu of %zu", t, ntris);
    }
    return SAC_OK;
}

static sac_error run(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, sac_rc_decoder *d,
                     size_t nverts, size_t ntris, uint32_t *faces)
{
    conn c;
    c.rc.e = e;
    c.rc.d = d;
    c.msg = msg;
    c.nverts = nverts;
    c.edge_head = c.edge_count = c.vert_head = c.vert_count = 0;
    c.next = 0;
    c.prev_f0 = 0;
    c.prev_hit = 0;
    c.pool_used = 0;
    c.pool_size = ntris < (size_t)(NONE / 6) ? 6 * ntris : (size_t)NONE - 1; /* pool indices are uint32 */
    c.m = sac__alloc(a, 1, sizeof *c.m);
    c.nb_head = sac__alloc(a, nverts, sizeof *c.nb_head);
    c.nb_count = sac__calloc(a, nverts, 1);
    c.mark = sac__calloc(a, nverts, 1);
    c.pool = sac__alloc(a, c.pool_size, sizeof *c.pool);
    sac_error err;
    if (!c.m || !c.nb_head || !c.nb_count || !c.mark || !c.pool) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mesh connectivity: out of memory (%zu triangles)", ntris);
    } else {
        for (size_t v = 0; v < nverts; v++) c.nb_head[v] = NONE;
        conn_models *m = c.m;
        sac__rc_bits_init(m->hit, 2);
        sac__rc_bits_init(m->edge_slot, CACHE);
        sac__rc_bits_init(m->rot, 2);
        sac__rc_bits_init(m->in_cand, ROLES);
        sac__rc_bits_init(&m->cand[0][0][0], sizeof m->cand / sizeof(sac_rc_bit));
        sac__rc_bits_init(m->is_next, ROLES);
        sac__rc_bits_init(m->is_cached, ROLES);
        sac__rc_bits_init(m->vert_slot, CACHE);
        for (int r = 0; r < ROLES; r++) sac__eg_model_init(&m->delta[r]);
        err = code_faces(&c, ntris, faces);
    }
    sac__free(a, c.m);
    sac__free(a, c.nb_head);
    sac__free(a, c.nb_count);
    sac__free(a, c.mark);
    sac__free(a, c.pool);
    return err;
}

sac_error sac__connectivity_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e,
                                   size_t nverts, size_t ntris, const uint32_t *faces)
{
    /* code_faces writes faces in decode mode only */
    return run(a, msg, e, NULL, nverts, ntris, (uint32_t *)faces);
}

sac_error sac__connectivity_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d,
                                   size_t nverts, size_t ntris, uint32_t *faces)
{
    return run(a, msg, NULL, d, nverts, ntris, faces);
}
